//! Writing one CSV record into a reused byte buffer, without a `String` per cell: the bytes
//! that `csv::Writer` (default configuration) writes for the cells' [`Cell::csv`] text.
//!
//! - [`push_f64`]: the text of `format!("{x}")` (Rust's `Display` of an `f64`: the shortest
//!   digits that read back to `x`, positional notation, no exponent, `-` on negative zero),
//!   made from the shortest digits of [`zmij`] (Schubfach; the same digits, shortest and
//!   closest, tested bit pattern by bit pattern against `format!` below) laid out as `Display`
//!   lays them out;
//! - [`push_text`]: a text field, quoted as `csv::Writer` quotes it (only when it holds a
//!   comma, a quote, `\r` or `\n`; quotes doubled).
//!
//! [`Cell::csv`]: crate::table::Cell::csv

/// Append `format!("{x}")` to `out`.
pub(super) fn push_f64(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        // Not reached by the samples table (its cells hold finite numbers only).
        out.extend_from_slice(format!("{x}").as_bytes());
        return;
    }
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(x).as_bytes();
    // zmij writes `ddd.ddd`, `0.000ddd`, `ddd000.0` (10^-5 ≤ |x| < 10^16) or `d.ddde±XX`.
    // The positional forms are `Display`'s but for the `.0` of integers and an exact tie
    // in the last digit, which needs `x = m·2^e` with `e = -(fraction digits) - 1`.
    if !s.contains(&b'e') {
        let body = s.strip_suffix(b".0").unwrap_or(s);
        let fraction = body
            .iter()
            .position(|&b| b == b'.')
            .map_or(0, |p| body.len() - p - 1);
        if fraction == 0 || lowest_bit(x) + 1 != -(fraction as i64) {
            out.extend_from_slice(body);
            return;
        }
    }
    relay(out, x, s);
}

/// `(m, e)` with `|x| = m·2^e` and `m` odd (`x` finite, not zero).
fn odd_significand(x: f64) -> (u64, i64) {
    let bits = x.abs().to_bits();
    let (biased, fraction) = (bits >> 52, bits & ((1 << 52) - 1));
    let (m, e) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1 << 52), biased as i64 - 1075)
    };
    let tz = m.trailing_zeros();
    (m >> tz, e + i64::from(tz))
}

/// `e` of [`odd_significand`]: the exponent of the lowest set bit of `x`.
fn lowest_bit(x: f64) -> i64 {
    odd_significand(x).1
}

/// Append `format!("{x}")` from zmij's text `s` of `x`: its digits laid out again.
fn relay(out: &mut Vec<u8>, x: f64, s: &[u8]) {
    let (neg, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, s),
    };
    // The significand and the power of ten it is scaled by.
    let (mantissa, exp10) = match s.iter().position(|&b| b == b'e') {
        Some(k) => (&s[..k], exponent(&s[k + 1..])),
        None => (s, 0),
    };
    // The digits without the point; `point` of them stand before it.
    let point = mantissa.iter().position(|&b| b == b'.').unwrap_or(mantissa.len());
    let mut digits = [0u8; 32];
    let mut n = 0;
    for &b in mantissa.iter().filter(|&&b| b != b'.') {
        digits[n] = b;
        n += 1;
    }
    // Without leading and trailing zeros: x ≈ 0.D × 10^k.
    let lead = digits[..n].iter().take_while(|&&b| b == b'0').count();
    let trail = digits[lead..n].iter().rev().take_while(|&&b| b == b'0').count();
    let (mut d, mut k) = (lead..n - trail, point as i64 - lead as i64 + exp10);
    if neg {
        out.push(b'-');
    }
    if d.is_empty() {
        out.push(b'0');
        return;
    }
    if is_lower_tie(x, &digits[d.clone()], k - d.len() as i64) {
        // `Display` rounds an exact tie up (in magnitude), zmij to the even digit below.
        k += round_up(&mut digits, &mut d);
    }
    let d = &digits[d];
    if k <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-k) as usize, b'0');
        out.extend_from_slice(d);
    } else if (k as usize) < d.len() {
        let (int, frac) = d.split_at(k as usize);
        out.extend_from_slice(int);
        out.push(b'.');
        out.extend_from_slice(frac);
    } else {
        out.extend_from_slice(d);
        out.resize(out.len() + (k as usize - d.len()), b'0');
    }
}

/// `|x|` is exactly `(D + 1/2)·10^q`, `D` the integer of zmij's decimal digits `d` (at most
/// 17): the two candidates `D` and `D + 1` are equally near, and zmij chose `D`. With
/// `|x| = m·2^e` (`m` odd, [`odd_significand`]) and `2D + 1` odd that is `e + 1 = q` and
/// `m = (2D + 1)·5^(-q)` for `q < 0`, so `5^(-q) ≤ 2D + 1 < 2·10^17` and `-q ≤ 24`. For `q ≥ 0` it cannot happen:
/// `x` would be a multiple of `2^(q-1)`, its rounding interval at most `±2^(q-2)` wide,
/// narrower than the distance `10^q/2` to `D`, which would then not read back as `x`.
fn is_lower_tie(x: f64, d: &[u8], q: i64) -> bool {
    if !(-27..0).contains(&q) {
        return false;
    }
    let (m, e) = odd_significand(x);
    if e + 1 != q {
        return false;
    }
    let dd = d.iter().fold(0u128, |a, &b| a * 10 + u128::from(b - b'0'));
    u128::from(m) * 5u128.pow((-q) as u32) == 2 * dd + 1
}

/// Add one to the last of `digits[d]` and drop the trailing zeros that leaves; returns 1
/// when the carry ran out of the first digit (`99 + 1 = 1` at the next power of ten).
fn round_up(digits: &mut [u8], d: &mut std::ops::Range<usize>) -> i64 {
    for j in d.clone().rev() {
        if digits[j] == b'9' {
            digits[j] = b'0';
            d.end -= 1;
        } else {
            digits[j] += 1;
            return 0;
        }
    }
    digits[d.start] = b'1';
    d.end = d.start + 1;
    1
}

/// The exponent after zmij's `e`: an optional sign and decimal digits.
fn exponent(s: &[u8]) -> i64 {
    let (sign, digits) = match s.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, s),
    };
    sign * digits.iter().fold(0i64, |e, &b| e * 10 + i64::from(b - b'0'))
}

/// Append the text field `s`, quoted when it must be.
pub(super) fn push_text(out: &mut Vec<u8>, s: &str) {
    let special = |b: &u8| matches!(b, b',' | b'"' | b'\r' | b'\n');
    if !s.as_bytes().iter().any(special) {
        out.extend_from_slice(s.as_bytes());
        return;
    }
    out.push(b'"');
    for &b in s.as_bytes() {
        if b == b'"' {
            out.push(b'"');
        }
        out.push(b);
    }
    out.push(b'"');
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn text(x: f64) -> String {
        let mut v = Vec::new();
        push_f64(&mut v, x);
        String::from_utf8(v).expect("ASCII")
    }

    fn check(x: f64) {
        assert_eq!(text(x), format!("{x}"), "bits {:#018x}", x.to_bits());
    }

    /// Byte-identical to `format!("{x}")` for 2·10⁶ random bit patterns (every exponent,
    /// subnormals, both signs) and 10⁶ random short decimals (where the shortest digits are
    /// few and a formatter's choice among candidates shows).
    #[test]
    fn matches_display_on_random_bit_patterns() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(0x5eed);
        for _ in 0..2_000_000 {
            check(f64::from_bits(rng.random::<u64>()));
        }
        for _ in 0..1_000_000 {
            let m = rng.random_range(0..1_000_000u32);
            let e = rng.random_range(-30..30i32);
            check(f64::from(m) * 10f64.powi(e));
            check(format!("{m}e{e}").parse::<f64>().expect("a number"));
        }
    }

    /// The edges: zero of both signs, subnormals, integers and powers of two, the powers of
    /// ten where `Display` and zmij switch layouts (1e-7 … 1e22 and their neighbours), the
    /// extremes, NaN and the infinities.
    #[test]
    fn matches_display_on_edge_cases() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            f64::from_bits(1),
            f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-7,
            0.1,
            0.2,
            0.3,
            1.0 / 3.0,
            9007199254740992.0,
            9007199254740993.0,
            123456789012345680.0,
            5e-324,
            1.7976931348623157e308,
        ];
        for i in 0..=2000u32 {
            xs.push(f64::from(i));
        }
        for e in -1074..=1023 {
            xs.push(2f64.powi(e));
        }
        for e in -330..=310 {
            let p = format!("1e{e}").parse::<f64>().expect("a power of ten");
            // Its neighbours one ulp up and down (p is positive; 1e-330 is zero).
            let up = f64::from_bits(p.to_bits() + 1);
            let down = f64::from_bits(p.to_bits().saturating_sub(1));
            xs.extend([p, up, down, 9.0 * p, 9.5 * p]);
        }
        for s in 1..=1000u64 {
            xs.push(f64::from_bits(s));
            xs.push(f64::from_bits(0x0010_0000_0000_0000 - s));
            xs.push(f64::from_bits(0x0010_0000_0000_0000 + s));
        }
        for x in xs {
            check(x);
            check(-x);
        }
    }

    /// Exact ties between two candidates of the last digit (`x = (D + 1/2)·10^q`, `Display`
    /// rounds up, zmij to even): dense among `m·2^e` with `-80 ≤ e < 0`, where they occur.
    #[test]
    fn matches_display_on_ties() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(25);
        let mut ties = 0;
        for _ in 0..300_000 {
            let m = rng.random_range(1u64 << 52..1 << 53);
            let x = m as f64 * 2f64.powi(rng.random_range(-80..0));
            check(x);
            let s = format!("{x:e}");
            let (mantissa, e) = s.split_once('e').expect("an exponent");
            let digits = mantissa.replace('.', "");
            let q = e.parse::<i64>().expect("an exponent") + 1 - digits.len() as i64;
            // `Display`'s last digit rounded up from an exact tie: zmij's digits are one less.
            let below = (digits.parse::<u128>().expect("digits") - 1).to_string();
            ties += usize::from(is_lower_tie(x, below.as_bytes(), q));
        }
        assert!(ties > 100, "{ties} ties");
    }

    fn csv_of(fields: &[&str]) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(fields).expect("into a Vec");
        w.into_inner().expect("into a Vec")
    }

    /// Text fields are quoted exactly as `csv::Writer` quotes them.
    #[test]
    fn text_fields_are_quoted_as_the_csv_writer_quotes_them() {
        let cases = [
            "",
            "ok",
            "a,b",
            "say \"no\"",
            "\"",
            "line\nbreak",
            "cr\rhere",
            "tab\there",
            "sample 3: the flight failed: t = 1.5 s, \"x\"",
            "ünïcode, ok",
            "#comment",
            " spaced ",
        ];
        for a in cases {
            for b in cases {
                let mut v = Vec::new();
                push_text(&mut v, a);
                v.push(b',');
                push_text(&mut v, b);
                v.push(b'\n');
                assert_eq!(v, csv_of(&[a, b]), "{a:?}, {b:?}");
            }
        }
    }
}
