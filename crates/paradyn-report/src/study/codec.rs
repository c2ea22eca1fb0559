//! The stored form of a checkpointed chunk (`studies/NAME.chunks/KEY.bin`): compact binary,
//! written and read back bit for bit (issue 12: the JSON of a Monte-Carlo sample took about
//! 9.5 k instructions and 750 bytes; this takes a few hundred instructions and about 200 bytes).
//!
//! Layout, all integers unsigned LEB128 unless said otherwise:
//!
//! | field | |
//! |---|---|
//! | magic | the 8 bytes `PDYNCHK` and the codec's version (1) |
//! | format version | [`super::FORMAT_VERSION`] |
//! | digest | text: byte length, then UTF-8 |
//! | start, end | the chunk's item range |
//! | names | their number, then each as text: the constraint rows' names, once per chunk |
//! | items | their number, then each item ([`Record`]) |
//! | check | 8 bytes, little-endian: [`check`] of everything before it |
//!
//! A number is its IEEE 754 bits (8 bytes, little-endian), so every value reads back exactly,
//! NaN payloads and the sign of zero included; an `Option<f64>` is a byte 0 or 1, then the
//! number when present; a text its byte length and its UTF-8 bytes; a constraint row the
//! index of its name in the chunk's names and a byte 0 or 1 (held). A file that is not
//! exactly one such chunk — truncated, extended, damaged (the check), of another codec or
//! format version — reads as no chunk ([`decode_chunk`] gives `None`) and its items are
//! computed again, as for a missing one.
use paradyn_design::Name;

use super::monte_carlo::Sample;
use super::sweep::Point;
use super::{Chunk, Flown, FORMAT_VERSION};

/// The first bytes of every stored chunk: `PDYNCHK` and this codec's version.
const MAGIC: [u8; 8] = *b"PDYNCHK\x01";

/// An item of a checkpointed chunk, written to and read from the binary form.
pub trait Record: Sized {
    /// Append this item to `w`.
    fn encode(&self, w: &mut Writer);
    /// The next item of `r`; `None` when the bytes are not one.
    fn decode(r: &mut Reader<'_>) -> Option<Self>;
}

/// The bytes of a chunk's items as they are written, and the names they use.
#[derive(Default)]
pub struct Writer {
    out: Vec<u8>,
    names: Vec<Name>,
}

impl Writer {
    /// Room for `bytes` bytes of items.
    fn with_capacity(bytes: usize) -> Self {
        Self {
            out: Vec::with_capacity(bytes),
            names: Vec::new(),
        }
    }

    /// An unsigned integer (LEB128).
    pub fn int(&mut self, mut x: u64) {
        while x >= 0x80 {
            self.out.push((x as u8) | 0x80);
            x >>= 7;
        }
        self.out.push(x as u8);
    }

    /// A number, as its bits.
    pub fn num(&mut self, x: f64) {
        self.out.extend_from_slice(&x.to_bits().to_le_bytes());
    }

    /// A flag.
    pub fn flag(&mut self, b: bool) {
        self.out.push(u8::from(b));
    }

    /// A number or none.
    pub fn opt(&mut self, x: Option<f64>) {
        self.flag(x.is_some());
        if let Some(x) = x {
            self.num(x);
        }
    }

    /// Numbers: their count, then each.
    pub fn nums(&mut self, xs: &[f64]) {
        self.int(xs.len() as u64);
        xs.iter().for_each(|&x| self.num(x));
    }

    /// A text.
    pub fn text(&mut self, s: &str) {
        self.int(s.len() as u64);
        self.out.extend_from_slice(s.as_bytes());
    }

    /// A constraint row's name, as its index in the chunk's names (added when new; the rows
    /// of a study's flights share a few names, usually the same [`Name`]s).
    pub fn name(&mut self, n: &Name) {
        let i = match self.names.iter().position(|m| m == n) {
            Some(i) => i,
            None => {
                self.names.push(n.clone());
                self.names.len() - 1
            }
        };
        self.int(i as u64);
    }
}

/// The bytes of a stored chunk being read, and its names.
pub struct Reader<'a> {
    bytes: &'a [u8],
    names: Vec<Name>,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if n > self.bytes.len() {
            return None;
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Some(head)
    }

    /// An unsigned integer (LEB128, at most 10 bytes).
    pub fn int(&mut self) -> Option<u64> {
        let mut x = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self.take(1)?.first()?;
            x |= u64::from(b & 0x7f).checked_shl(shift)?;
            if b & 0x80 == 0 {
                return Some(x);
            }
        }
        None
    }

    /// A count of items that take at least one byte each (so a damaged count cannot ask for
    /// more memory than the file has bytes).
    fn count(&mut self) -> Option<usize> {
        let n = usize::try_from(self.int()?).ok()?;
        (n <= self.bytes.len()).then_some(n)
    }

    /// A number.
    pub fn num(&mut self) -> Option<f64> {
        let b: [u8; 8] = self.take(8)?.try_into().ok()?;
        Some(f64::from_bits(u64::from_le_bytes(b)))
    }

    /// A flag (a byte 0 or 1).
    pub fn flag(&mut self) -> Option<bool> {
        match self.take(1)?.first()? {
            0 => Some(false),
            1 => Some(true),
            _ => None,
        }
    }

    /// A number or none.
    pub fn opt(&mut self) -> Option<Option<f64>> {
        match self.flag()? {
            true => self.num().map(Some),
            false => Some(None),
        }
    }

    /// Numbers: their count, then each.
    pub fn nums(&mut self) -> Option<Vec<f64>> {
        let n = self.count()?;
        (0..n).map(|_| self.num()).collect()
    }

    /// A text.
    pub fn text(&mut self) -> Option<String> {
        let n = self.count()?;
        String::from_utf8(self.take(n)?.to_vec()).ok()
    }

    /// A constraint row's name (an index into the chunk's names).
    pub fn name(&mut self) -> Option<Name> {
        let i = usize::try_from(self.int()?).ok()?;
        self.names.get(i).cloned()
    }
}

/// The check of a stored chunk: 64-bit FNV-1a over its bytes taken eight at a time (the last
/// few, zero-padded, as one more word), then its length. It catches damage, not intent.
pub fn check(bytes: &[u8]) -> u64 {
    const PRIME: u64 = 0x0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let w: [u8; 8] = w.try_into().unwrap_or_default();
        h = (h ^ u64::from_le_bytes(w)).wrapping_mul(PRIME);
    }
    let rest = words.remainder();
    if !rest.is_empty() {
        let mut w = [0u8; 8];
        w[..rest.len()].copy_from_slice(rest);
        h = (h ^ u64::from_le_bytes(w)).wrapping_mul(PRIME);
    }
    (h ^ bytes.len() as u64).wrapping_mul(PRIME)
}

/// Bytes reserved per item (a Monte-Carlo sample of the review takes about 200).
const ITEM_BYTES: usize = 256;

/// The stored form of `chunk` (see the module doc).
pub fn encode_chunk<T: Record>(chunk: &Chunk<T>) -> Vec<u8> {
    let mut items = Writer::with_capacity(chunk.items.len() * ITEM_BYTES);
    items.int(chunk.items.len() as u64);
    chunk.items.iter().for_each(|it| it.encode(&mut items));
    let mut head = Writer::with_capacity(64 + chunk.digest.len());
    head.out.extend_from_slice(&MAGIC);
    head.int(u64::from(chunk.format_version));
    head.text(&chunk.digest);
    head.int(chunk.start);
    head.int(chunk.end);
    head.int(items.names.len() as u64);
    items.names.iter().for_each(|n| head.text(n));
    let mut out = head.out;
    out.reserve(items.out.len() + 8);
    out.extend_from_slice(&items.out);
    let h = check(&out);
    out.extend_from_slice(&h.to_le_bytes());
    out
}

/// The chunk stored as `bytes` by [`encode_chunk`], or `None` when the bytes are not exactly
/// one chunk of this codec and [`FORMAT_VERSION`].
pub fn decode_chunk<T: Record>(bytes: &[u8]) -> Option<Chunk<T>> {
    let (body, tail) = bytes.split_at_checked(bytes.len().checked_sub(8)?)?;
    if check(body).to_le_bytes() != *tail || !body.starts_with(&MAGIC) {
        return None;
    }
    let mut r = Reader {
        bytes: &body[MAGIC.len()..],
        names: Vec::new(),
    };
    let format_version = u32::try_from(r.int()?).ok()?;
    if format_version != FORMAT_VERSION {
        return None;
    }
    let digest = r.text()?;
    let (start, end) = (r.int()?, r.int()?);
    let names = r.count()?;
    r.names = (0..names)
        .map(|_| r.text().map(Name::from))
        .collect::<Option<_>>()?;
    let n = r.count()?;
    let items = (0..n).map(|_| T::decode(&mut r)).collect::<Option<Vec<T>>>()?;
    r.bytes.is_empty().then_some(Chunk {
        format_version,
        digest,
        start,
        end,
        items,
    })
}

impl Record for Flown {
    fn encode(&self, w: &mut Writer) {
        for x in [
            self.impact_velocity,
            self.descent_rate,
            self.time_of_flight,
            self.range,
            self.downrange,
            self.crossrange,
            self.horizontal_velocity,
        ] {
            w.num(x);
        }
        w.int(self.peak_loads.len() as u64);
        self.peak_loads.iter().for_each(|&p| w.opt(p));
        w.num(self.peak_load_factor);
        w.flag(self.feasible);
        w.int(self.constraints.len() as u64);
        for (name, held) in &self.constraints {
            w.name(name);
            w.flag(*held);
        }
    }

    fn decode(r: &mut Reader<'_>) -> Option<Self> {
        let mut x = [0.0; 7];
        for v in &mut x {
            *v = r.num()?;
        }
        let [impact_velocity, descent_rate, time_of_flight, range, downrange, crossrange, horizontal_velocity] =
            x;
        let n = r.count()?;
        let peak_loads = (0..n).map(|_| r.opt()).collect::<Option<_>>()?;
        let peak_load_factor = r.num()?;
        let feasible = r.flag()?;
        let n = r.count()?;
        let constraints = (0..n)
            .map(|_| Some((r.name()?, r.flag()?)))
            .collect::<Option<_>>()?;
        Some(Flown {
            impact_velocity,
            descent_rate,
            time_of_flight,
            range,
            downrange,
            crossrange,
            horizontal_velocity,
            peak_loads,
            peak_load_factor,
            feasible,
            constraints,
        })
    }
}

/// A flight or why it failed: a byte 1 and the flight, or 0 and the message.
impl Record for Result<Flown, String> {
    fn encode(&self, w: &mut Writer) {
        match self {
            Ok(f) => {
                w.flag(true);
                f.encode(w);
            }
            Err(e) => {
                w.flag(false);
                w.text(e);
            }
        }
    }

    fn decode(r: &mut Reader<'_>) -> Option<Self> {
        match r.flag()? {
            true => Flown::decode(r).map(Ok),
            false => r.text().map(Err),
        }
    }
}

/// The drawn values, the flight, and the minimum height: a byte 0 (not asked), 1 and the
/// height, or 2 and why there is none.
impl Record for Sample {
    fn encode(&self, w: &mut Writer) {
        w.nums(&self.values);
        self.flight.encode(w);
        match &self.min_height {
            None => w.int(0),
            Some(Ok(h)) => {
                w.int(1);
                w.num(*h);
            }
            Some(Err(e)) => {
                w.int(2);
                w.text(e);
            }
        }
    }

    fn decode(r: &mut Reader<'_>) -> Option<Self> {
        let values = r.nums()?;
        let flight = Result::<Flown, String>::decode(r)?;
        let min_height = match r.int()? {
            0 => None,
            1 => Some(Ok(r.num()?)),
            2 => Some(Err(r.text()?)),
            _ => return None,
        };
        Some(Sample {
            values,
            flight,
            min_height,
        })
    }
}

/// A flag: whether a sample breaks a limit at a height (a minimum-height study's verification).
impl Record for bool {
    fn encode(&self, w: &mut Writer) {
        w.flag(*self);
    }

    fn decode(r: &mut Reader<'_>) -> Option<Self> {
        r.flag()
    }
}

/// The grid values and the flight.
impl Record for Point {
    fn encode(&self, w: &mut Writer) {
        w.nums(&self.values);
        self.outcome.encode(w);
    }

    fn decode(r: &mut Reader<'_>) -> Option<Self> {
        Some(Point {
            values: r.nums()?,
            outcome: Result::<Flown, String>::decode(r)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Any bit pattern now and then, and the special values.
    fn number(rng: &mut impl rand::Rng) -> f64 {
        match rng.random_range(0..8) {
            0 => f64::NAN,
            1 => -0.0,
            2 => f64::NEG_INFINITY,
            _ => f64::from_bits(rng.random::<u64>()),
        }
    }

    fn text(rng: &mut impl rand::Rng) -> String {
        let words = ["", "the flight failed: t = 1.5 s", "ünïcode, \"quoted\"\n", "x"];
        words[rng.random_range(0..words.len())].repeat(rng.random_range(1..4))
    }

    fn flown(rng: &mut impl rand::Rng, names: &[Name]) -> Flown {
        Flown {
            impact_velocity: number(rng),
            descent_rate: number(rng),
            time_of_flight: number(rng),
            range: number(rng),
            downrange: number(rng),
            crossrange: number(rng),
            horizontal_velocity: number(rng),
            peak_loads: (0..rng.random_range(0..4))
                .map(|_| rng.random::<bool>().then(|| number(rng)))
                .collect(),
            peak_load_factor: number(rng),
            feasible: rng.random(),
            constraints: (0..rng.random_range(0..7))
                .map(|_| (names[rng.random_range(0..names.len())].clone(), rng.random()))
                .collect(),
        }
    }

    fn sample(rng: &mut impl rand::Rng, names: &[Name]) -> Sample {
        Sample {
            values: (0..rng.random_range(0..12)).map(|_| number(rng)).collect(),
            flight: if rng.random_range(0..4) == 0 {
                Err(text(rng))
            } else {
                Ok(flown(rng, names))
            },
            min_height: match rng.random_range(0..3) {
                0 => None,
                1 => Some(Ok(number(rng))),
                _ => Some(Err(text(rng))),
            },
        }
    }

    /// Bit patterns, as `PartialEq` on NaN cannot compare them.
    fn bits(c: &Chunk<Sample>) -> String {
        format!("{:?}", serde_json::to_string(&c.digest).unwrap())
            + &c.items
                .iter()
                .map(|s| {
                    let f = |x: f64| format!("{:016x}", x.to_bits());
                    let mut t: String = s.values.iter().map(|&x| f(x)).collect();
                    match &s.flight {
                        Ok(fl) => {
                            for x in [
                                fl.impact_velocity,
                                fl.descent_rate,
                                fl.time_of_flight,
                                fl.range,
                                fl.downrange,
                                fl.crossrange,
                                fl.horizontal_velocity,
                                fl.peak_load_factor,
                            ] {
                                t += &f(x);
                            }
                            for p in &fl.peak_loads {
                                t += &p.map_or("none".into(), f);
                            }
                            t += &format!("{}{:?}", fl.feasible, fl.constraints);
                        }
                        Err(e) => t += &format!("err {e:?}"),
                    }
                    t + &match &s.min_height {
                        None => "-".into(),
                        Some(Ok(h)) => f(*h),
                        Some(Err(e)) => format!("no height {e:?}"),
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
    }

    fn chunk(rng: &mut impl rand::Rng, n: usize) -> Chunk<Sample> {
        let names: Vec<Name> = [
            "impact velocity (ground-relative speed)",
            "opening load drag",
            "full open pilot",
        ]
        .map(Name::from)
        .to_vec();
        Chunk {
            format_version: FORMAT_VERSION,
            digest: "0123456789abcdef".into(),
            start: 1 << 40,
            end: (1 << 40) + n as u64,
            items: (0..n).map(|_| sample(rng, &names)).collect(),
        }
    }

    /// Every sample reads back bit for bit: numbers of every kind (NaN payloads, −0, the
    /// infinities), failed flights, minimum heights present, absent and failed, any names.
    #[test]
    fn chunks_read_back_bit_for_bit() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(8);
        for n in [0, 1, 2, 50, 1000] {
            let c = chunk(&mut rng, n);
            let back: Chunk<Sample> = decode_chunk(&encode_chunk(&c)).expect("a chunk");
            assert_eq!(bits(&back), bits(&c));
            assert_eq!(
                (back.start, back.end, back.format_version),
                (c.start, c.end, c.format_version)
            );
        }
    }

    /// A stored chunk that is cut short, extended, or has any one byte changed is no chunk;
    /// so is one of another format version.
    #[test]
    fn damaged_or_foreign_chunks_are_refused() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(9);
        let c = chunk(&mut rng, 20);
        let bytes = encode_chunk(&c);
        for len in 0..bytes.len() {
            assert!(decode_chunk::<Sample>(&bytes[..len]).is_none(), "cut to {len}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode_chunk::<Sample>(&longer).is_none());
        for i in 0..bytes.len() {
            for bit in [0x01, 0x80] {
                let mut d = bytes.clone();
                d[i] ^= bit;
                assert!(decode_chunk::<Sample>(&d).is_none(), "byte {i} bit {bit:#x}");
            }
        }
        let mut other = c.clone();
        other.format_version = FORMAT_VERSION + 1;
        assert!(decode_chunk::<Sample>(&encode_chunk(&other)).is_none());
        // A JSON chunk (the earlier form) is no chunk either.
        let json = serde_json::to_vec(&c).unwrap();
        assert!(decode_chunk::<Sample>(&json).is_none());
    }
}
