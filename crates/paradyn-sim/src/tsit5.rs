//! Tsitouras 5(4) with its 4th-order continuous extension, driven by [`crate::ode::Rk`] like
//! [`crate::dopri5`] (the same settings, step-size control, statistics and errors; a flight
//! picks it with `solver.method = "tsit5"`).
//!
//! The pair is Ch. Tsitouras, *Runge–Kutta pairs of order 5(4) satisfying only the first
//! column simplifying assumption*, Computers & Mathematics with Applications 62 (2011)
//! 770–775: seven stages, first same as last (the 5th-order weights are the last stage's row),
//! an embedded 4th-order solution, and a continuous extension of order 4 whose weights are
//! quartics in `θ`. The coefficients are the paper's, as carried (to 80 digits) by
//! OrdinaryDiffEq.jl's `Tsit5ConstantCache` and `Tsit5Interp`; they are rounded to `f64` by
//! the compiler. They are checked here against the order conditions themselves, computed from
//! the rooted trees (every tree to order 5 for the propagated solution, to order 4 for the
//! embedded one and for the continuous extension at any `θ`), not against a copied list.
//!
//! The continuous extension is written in the driver's row form (`y0`, `Δy`, the Hermite
//! rows from `f0` and `f1`, and one row `h Σ D_j k_j`): Tsitouras' weights satisfy
//! `b_i(1) = b_i` and `b_i'(0) = δ_i1`, `b_i'(1) = δ_i7` (checked in a test), so the quartic is
//! the cubic Hermite interpolant plus `θ²(1 − θ)²` times the `θ⁴` coefficient, `D = r_i4`.
//!
//! Cost: as Dormand–Prince 5(4), 6 right-hand-side evaluations per attempted step, none extra
//! for the dense output. The error estimate is the RMS norm of `h Σ (b_j − b̂_j) k_j` in the
//! norm of [`crate::dopri5`], and the step-size control is its PI control
//! ([`crate::dopri5::PiControl`]): both pairs are a [`Pair54`].

// Index loops over the state components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use crate::dopri5::Pair54;
use crate::ode::{DenseOutput, Rk};

/// The Tsitouras 5(4) tableau.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tsitouras54;

/// The Tsitouras 5(4) integrator.
pub type Tsit5<const N: usize> = Rk<Tsitouras54, N>;
/// Dense output of one Tsitouras 5(4) step: `y(t)` to 4th order.
pub type DenseTsit5<const N: usize> = DenseOutput<Tsitouras54, N>;

/// The coefficients (Tsitouras 2011, to the digits of OrdinaryDiffEq.jl's `BigFloat` table).
/// Each table is written once, as decimal literals, and [`with_text`] makes it both an `f64`
/// table (rounded by the compiler) and, for the tests, a table of the literals' text, whose
/// order conditions the tests evaluate in double-double arithmetic.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
mod tableau {
    /// `const $name: [&[f64]; n]` of the rows and, in tests, `const $text: [&[&str]; n]` of
    /// the same literals as written.
    macro_rules! with_text {
        ($(#[$doc:meta])* $name:ident, $text:ident, [$([$($x:literal),*]),* $(,)?]) => {
            $(#[$doc])*
            pub const $name: [&[f64]; with_text!(@count $([$($x),*])*)] = [$(&[$($x),*]),*];
            #[cfg(test)]
            pub const $text: [&[&str]; with_text!(@count $([$($x),*])*)] =
                [$(&[$(stringify!($x)),*]),*];
        };
        (@count) => { 0 };
        (@count $head:tt $($tail:tt)*) => { 1 + with_text!(@count $($tail)*) };
    }

    with_text!(
        /// Nodes, stages 1–7 (stage 7 is `f` at the new point), as one row.
        C_ROW,
        C_TEXT,
        [[
            0.0,
            0.161,
            0.327,
            0.9,
            0.9800255409045096857298102862870245954942137979563024768854764293221195950761080302604,
            1.0,
            1.0
        ]]
    );
    with_text!(
        /// Rows of the Runge–Kutta matrix; row 7 holds the 5th-order weights `b`.
        A,
        A_TEXT,
        [
            [],
            [0.161],
            [
                -0.8480655492356988544426874250230774675121177393430391537369234245294192976164141156943e-2,
                0.3354806554923569885444268742502307746751211773934303915373692342452941929761641411569
            ],
            [
                2.897153057105493432130432594192938764924887287701866490314866693455023795137503079289,
                -6.359448489975074843148159912383825625952700647415626703305928850207288721235210244366,
                4.362295432869581411017727318190886861027813359713760212991062156752264926097707165077
            ],
            [
                5.325864828439256604428877920840511317836476253097040101202360397727981648835607691791,
                -11.74888356406282787774717033978577296188744178259862899288666928009020615663593781589,
                7.495539342889836208304604784564358155658679161518186721010132816213648793440552049753,
                -0.9249506636175524925650207933207191611349983406029535244034750452930469056411389539635e-1
            ],
            [
                5.861455442946420028659251486982647890394337666164814434818157239052507339770711679748,
                -12.92096931784710929170611868178335939541780751955743459166312250439928519268343184452,
                8.159367898576158643180400794539253485181918321135053305748355423955009222648673734986,
                -0.7158497328140099722453054252582973869127213147363544882721139659546372402303777878835e-1,
                -0.2826905039406838290900305721271224146717633626879770007617876201276764571291579142206e-1
            ],
            [
                0.9646076681806522951816731316512876333711995238157997181903319145764851595234062815396e-1,
                0.01,
                0.4798896504144995747752495322905965199130404621990332488332634944254542060153074523509,
                1.379008574103741893192274821856872770756462643091360525934940067397245698027561293331,
                -3.290069515436080679901047585711363850115683290894936158531296799594813811049925401677,
                2.324710524099773982415355918398765796109060233222962411944060046314465391054716027841
            ],
        ]
    );
    with_text!(
        /// Error weights `b − b̂` on stages 1–7 (`b7 = 0`, `b̂7 = −1/66`), as one row.
        E_ROW,
        E_TEXT,
        [[
            -1.780011052225771443378550607539534775944678804333659557637450799792588061629796e-03,
            -8.164344596567469032236360633546862401862537590159047610940604670770447527463931e-04,
            7.880878010261996010314727672526304238628733777103128603258129604952959142646516e-03,
            -1.44711007173262907537165147972635116720922712343167677619514233896760819649515e-01,
            5.823571654525552250199376106520421794260781239567387797673045438803694038950012e-01,
            -4.580821059291869466616365188325542974428047279788398179474684434732070620889539e-01,
            0.0151515151515151515151515151515151515151515151515151515151515151515151515151515151515151515
        ]]
    );
    with_text!(
        /// The continuous weights `b_i(θ) = Σ_q r_iq θ^q` (`Tsit5Interp`), one row per power
        /// `q = 1..4`, on stages 1–7. The `θ⁴` row is the driver's one dense-output row; the
        /// others are what the driver rebuilds from its Hermite rows (the tests check that it
        /// is the same quartic).
        R,
        R_TEXT,
        [
            [
                0.999999999999999974283372471559910888475488471328,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0
            ],
            [
                -2.763706197274825911336735930481400260916070804192,
                0.13169999999999999727,
                3.93029623689475152850687446709813398,
                -12.411077166933676983734381540685453484102414134010752,
                37.50931341651103919496903965334519631242339792120440212,
                -27.896526289197287805948263144598643896,
                1.5
            ],
            [
                2.91325546182191274375068099306808,
                -0.22339999999999999818,
                -5.94103387213150473470249202589458001,
                30.3381886302823215981729903691836576,
                -88.1789048947664011014276693541209817,
                65.09189467479367152629021928716553658,
                -4.0
            ],
            [
                -1.0530884977290216,
                0.1017,
                2.490627285651252793,
                -16.54810288924490272,
                47.37952196281928122,
                -34.87065786149660974,
                2.5
            ],
        ]
    );
    /// The nodes.
    pub const C: &[f64] = C_ROW[0];
    /// The error weights.
    pub const E: &[f64] = E_ROW[0];
    /// The driver's dense-output row: the `θ⁴` coefficients.
    pub const D: [&[f64]; 1] = [R[3]];
}

use tableau::{A, C, D, E};

/// A seven-stage first-same-as-last 5(4) pair like Dormand–Prince's: the driver's
/// [`Tableau`](crate::ode::Tableau) comes with [`Pair54`] (the same error norm and PI control).
impl Pair54 for Tsitouras54 {
    const C: &'static [f64] = C;
    const A: &'static [&'static [f64]] = &A;
    const D: &'static [&'static [f64]] = &D;
    const E: &'static [f64] = E;
}

#[cfg(test)]
mod tests {
    use super::tableau::{A_TEXT, C_TEXT, E_TEXT, R, R_TEXT};
    use super::*;
    use crate::dopri5::DormandPrince54;
    use crate::ode::tests::{decay, observed_orders, osc, osc_to};
    use crate::ode::Tableau;

    /// A double-double number `hi + lo` (about 32 significant digits): enough to evaluate
    /// order conditions far below the 1e-15 the `f64` tables are rounded to.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Dd(f64, f64);

    impl Dd {
        const ZERO: Dd = Dd(0.0, 0.0);
        const ONE: Dd = Dd(1.0, 0.0);

        fn quick(s: f64, e: f64) -> Dd {
            let hi = s + e;
            Dd(hi, e - (hi - s))
        }
        fn add(self, o: Dd) -> Dd {
            let s = self.0 + o.0;
            let bb = s - self.0;
            let e = (self.0 - (s - bb)) + (o.0 - bb);
            Dd::quick(s, e + self.1 + o.1)
        }
        fn neg(self) -> Dd {
            Dd(-self.0, -self.1)
        }
        fn sub(self, o: Dd) -> Dd {
            self.add(o.neg())
        }
        fn mul(self, o: Dd) -> Dd {
            let p = self.0 * o.0;
            let e = self.0.mul_add(o.0, -p);
            Dd::quick(p, e + self.0 * o.1 + self.1 * o.0)
        }
        fn div(self, o: Dd) -> Dd {
            let q1 = self.0 / o.0;
            let r = self.sub(o.mul(Dd(q1, 0.0)));
            let q2 = r.0 / o.0;
            let r = r.sub(o.mul(Dd(q2, 0.0)));
            Dd::quick(q1, q2).add(Dd(r.0 / o.0, 0.0))
        }
        fn abs(self) -> f64 {
            (self.0 + self.1).abs()
        }
        /// A decimal literal's text (`-0.84e-2`, `1.5`), digit by digit.
        fn parse(text: &str) -> Dd {
            let text: String = text.chars().filter(|c| !c.is_whitespace()).collect();
            let (neg, body) = match text.strip_prefix('-') {
                Some(rest) => (true, rest),
                None => (false, text.as_str()),
            };
            let (digits, exp) = match body.split_once(['e', 'E']) {
                Some((d, e)) => (d, e.parse::<i32>().unwrap()),
                None => (body, 0),
            };
            let mut acc = Dd::ZERO;
            let mut scale = exp;
            let mut after_point = false;
            for ch in digits.chars() {
                if ch == '.' {
                    after_point = true;
                    continue;
                }
                let d = f64::from(ch.to_digit(10).unwrap());
                acc = acc.mul(Dd(10.0, 0.0)).add(Dd(d, 0.0));
                if after_point {
                    scale -= 1;
                }
            }
            let mut p = Dd::ONE;
            for _ in 0..scale.unsigned_abs() {
                p = p.mul(Dd(10.0, 0.0));
            }
            let v = if scale >= 0 { acc.mul(p) } else { acc.div(p) };
            if neg {
                v.neg()
            } else {
                v
            }
        }
    }

    /// A tableau's rows as `Dd`, from `f64` values (exactly) or from literal text.
    fn rows_of(a: &[&[f64]]) -> Vec<Vec<Dd>> {
        a.iter()
            .map(|r| r.iter().map(|&x| Dd(x, 0.0)).collect())
            .collect()
    }
    fn rows_of_text(a: &[&[&str]]) -> Vec<Vec<Dd>> {
        a.iter()
            .map(|r| r.iter().map(|x| Dd::parse(x)).collect())
            .collect()
    }

    /// A rooted tree: its order and its subtrees (indices into the list it lives in).
    struct Tree {
        order: usize,
        children: Vec<usize>,
    }

    /// Every rooted tree of order `1..=max`, each once: a tree of order `n` is a root over a
    /// multiset of smaller trees whose orders sum to `n − 1`, listed in non-decreasing index
    /// order so that no multiset comes twice.
    fn trees(max: usize) -> Vec<Tree> {
        fn multisets(
            list: &[Tree],
            from: usize,
            left: usize,
            cur: &mut Vec<usize>,
            out: &mut Vec<Vec<usize>>,
        ) {
            if left == 0 {
                out.push(cur.clone());
                return;
            }
            for j in from..list.len() {
                if list[j].order <= left {
                    cur.push(j);
                    multisets(list, j, left - list[j].order, cur, out);
                    cur.pop();
                }
            }
        }
        let mut list = vec![Tree {
            order: 1,
            children: Vec::new(),
        }];
        for n in 2..=max {
            let mut found = Vec::new();
            multisets(&list, 0, n - 1, &mut Vec::new(), &mut found);
            for children in found {
                list.push(Tree { order: n, children });
            }
        }
        list
    }

    /// Per tree, its density `γ` and the stage vector `g` of its elementary weight
    /// `Φ = Σ_i b_i g_i` (`g_i = Π_children Σ_j a_ij g_child,j`), over the stages of `a`.
    fn weights(list: &[Tree], a: &[Vec<Dd>]) -> Vec<(f64, Vec<Dd>)> {
        let s = a.len();
        let mut out: Vec<(f64, Vec<Dd>)> = Vec::new();
        for t in list {
            let mut g = vec![Dd::ONE; s];
            let mut gamma = t.order as f64;
            for &c in &t.children {
                let (gc, ref sub) = out[c];
                gamma *= gc;
                for i in 0..s {
                    let dot = a[i]
                        .iter()
                        .zip(sub)
                        .fold(Dd::ZERO, |acc, (x, y)| acc.add(x.mul(*y)));
                    g[i] = g[i].mul(dot);
                }
            }
            out.push((gamma, g));
        }
        out
    }

    /// The largest residual `|γ Σ_i w_i g_i − θ^order|` over the trees of order ≤ `p`
    /// (`θ = 1`: the step's end).
    fn residual(list: &[Tree], wg: &[(f64, Vec<Dd>)], w: &[Dd], p: usize, theta: f64) -> f64 {
        list.iter()
            .zip(wg)
            .filter(|(t, _)| t.order <= p)
            .map(|(t, (gamma, g))| {
                let phi = w.iter().zip(g).fold(Dd::ZERO, |acc, (x, y)| acc.add(x.mul(*y)));
                // θ is a multiple of 1/16, so θ^order (order ≤ 6) is exact.
                phi.mul(Dd(*gamma, 0.0))
                    .sub(Dd(theta.powi(t.order as i32), 0.0))
                    .abs()
            })
            .fold(0.0, f64::max)
    }

    /// The weights `b` (row 7 of the matrix) padded to the 7 stages.
    fn padded(row: &[Dd]) -> Vec<Dd> {
        let mut b = row.to_vec();
        b.resize(7, Dd::ZERO);
        b
    }

    /// The checker is the right one: 1, 1, 2, 4, 9 trees of orders 1–5, and Dormand–Prince
    /// 5(4), whose `f64` coefficients are its rationals rounded, passes to their rounding
    /// and fails at order 6.
    #[test]
    fn the_order_condition_checker_works() {
        let list = trees(6);
        let count: Vec<usize> = (1..=6)
            .map(|n| list.iter().filter(|t| t.order == n).count())
            .collect();
        assert_eq!(count, [1, 1, 2, 4, 9, 20]);
        let a = rows_of(<DormandPrince54 as Tableau<1>>::A);
        let wg = weights(&list, &a);
        let b = padded(&a[6]);
        assert!(residual(&list, &wg, &b, 5, 1.0) < 1e-14);
        assert!(residual(&list, &wg, &b, 6, 1.0) > 1e-4);
    }

    /// The literals satisfy every order condition to order 5 of the propagated solution and
    /// to order 4 of the embedded one (`b̂ = b − E`) to 1e-28 (they carry 80 digits), with the
    /// row sums equal to the nodes; neither solution is of the next order. The `f64` tables
    /// are those literals rounded: the same conditions, `γΦ − 1` with `γ` up to 120, then hold
    /// to 1e-13 only, the rounding of coefficients up to 13 in size (5.2e-14 here; `Φ − 1/γ`
    /// computed exactly in rationals is 1.05e-14), far below the truncation error of any step.
    #[test]
    fn order_conditions() {
        let a = rows_of_text(&A_TEXT);
        let c = rows_of_text(&C_TEXT).remove(0);
        let e = rows_of_text(&E_TEXT).remove(0);
        for (i, row) in a.iter().enumerate() {
            let sum = row.iter().fold(Dd::ZERO, |acc, x| acc.add(*x));
            assert!(sum.sub(c[i]).abs() < 1e-28, "row {i}: {sum:?} vs {:?}", c[i]);
        }
        let list = trees(6);
        let wg = weights(&list, &a);
        let b = padded(&a[6]);
        let r5 = residual(&list, &wg, &b, 5, 1.0);
        assert!(r5 < 1e-28, "order-5 residual {r5:e}");
        assert!(residual(&list, &wg, &b, 6, 1.0) > 1e-5, "not of order 6");
        let bhat: Vec<Dd> = b.iter().zip(&e).map(|(b, e)| b.sub(*e)).collect();
        let r4 = residual(&list, &wg, &bhat, 4, 1.0);
        assert!(r4 < 1e-28, "embedded order-4 residual {r4:e}");
        assert!(
            residual(&list, &wg, &bhat, 5, 1.0) > 1e-5,
            "embedded not of order 5"
        );
        // The f64 tables are the literals rounded to nearest.
        for (rows, text) in [
            (&A[..], &A_TEXT[..]),
            (&[C][..], &C_TEXT[..]),
            (&[E][..], &E_TEXT[..]),
        ] {
            for (r, t) in rows.iter().zip(text) {
                let parsed: Vec<f64> = t.iter().map(|x| x.replace(' ', "").parse().unwrap()).collect();
                assert_eq!(r.to_vec(), parsed);
            }
        }
        let af = rows_of(&A);
        let wgf = weights(&list, &af);
        let rf = residual(&list, &wgf, &padded(&af[6]), 5, 1.0);
        assert!(rf < 1e-13, "f64 order-5 residual {rf:e}");
    }

    /// The continuous weights `b_i(θ)` as the driver evaluates them: `θ b_i` plus the Hermite
    /// rows from `f0` (`e_1`) and `f1` (`e_7`), then `θ²(1 − θ)² d_i`.
    fn driver_weights(b: &[Dd], d: &[Dd], theta: f64) -> Vec<Dd> {
        let (s, s1) = (Dd(theta, 0.0), Dd(1.0 - theta, 0.0));
        (0..7)
            .map(|i| {
                let e1 = Dd(if i == 0 { 1.0 } else { 0.0 }, 0.0);
                let e7 = Dd(if i == 6 { 1.0 } else { 0.0 }, 0.0);
                let r2 = e1.sub(b[i]);
                let r3 = b[i].sub(e7).sub(r2);
                s.mul(b[i].add(s1.mul(r2.add(s.mul(r3.add(s1.mul(d[i])))))))
            })
            .collect()
    }

    /// The driver's row form is Tsitouras' quartic `b_i(θ) = Σ_q r_iq θ^q` (the coefficients
    /// of `θ`, `θ²`, `θ³` it rebuilds from the Hermite rows agree with the paper's), and it
    /// satisfies every order condition to order 4 at each `θ` (`γ Σ b_i(θ) Φ_i = θ^order`) to
    /// 1e-15, the digits the paper's `θ⁴` coefficients are given to; not those of order 5.
    #[test]
    fn dense_output_conditions() {
        let a = rows_of_text(&A_TEXT);
        let r = rows_of_text(&R_TEXT);
        let b = padded(&a[6]);
        let list = trees(5);
        let wg = weights(&list, &a);
        for j in 0..=16 {
            let theta = f64::from(j) / 16.0;
            let w = driver_weights(&b, &r[3], theta);
            for i in 0..7 {
                let th = Dd(theta, 0.0);
                let paper = (0..4).rev().fold(Dd::ZERO, |acc, q| acc.add(r[q][i]).mul(th));
                assert!(
                    w[i].sub(paper).abs() < 1e-15,
                    "b_{i}({theta}): {:?} vs {paper:?}",
                    w[i]
                );
            }
            let r4 = residual(&list, &wg, &w, 4, theta);
            assert!(r4 < 1e-15, "θ = {theta}: order-4 residual {r4:e}");
            if j == 8 {
                assert!(residual(&list, &wg, &w, 5, theta) > 1e-6, "not of order 5");
            }
        }
        assert_eq!(D[0], R[3]);
    }

    /// Fixed steps on `y' = −y` and `y'' = −y` (closed forms `e^−t`, `(sin t, cos t)`):
    /// halving the step divides the global error by `2^5`.
    #[test]
    fn converges_at_order_five() {
        let t = 10.0f64;
        let p = observed_orders::<Tsitouras54, 1>(decay, [1.0], [(-t).exp()], 0.2);
        let q = observed_orders::<Tsitouras54, 2>(osc, [0.0, 1.0], [t.sin(), t.cos()], 0.2);
        for (what, p) in [("decay", p), ("oscillator", q)] {
            assert!((p[1] - 5.0).abs() < 0.5, "{what}: observed orders {p:?}");
            assert!((p[0] - 5.0).abs() < 1.0, "{what}: observed orders {p:?}");
        }
    }

    /// Two evaluations at the start (`f0` and the starting-step probe), 6 per attempt.
    #[test]
    fn cost_accounting() {
        for tol in [1e-6, 1e-8, 1e-10] {
            let st = osc_to::<Tsitouras54>(tol, 20.0).stats;
            assert_eq!(st.rhs_evals, 2 + 6 * (st.steps + st.rejected));
        }
    }
}
