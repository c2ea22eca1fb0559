//! Dormand–Prince 8(5,3) (`DOP853`) with 7th-order dense output: the tableau and the step-size
//! control of Hairer's `dop853`, driven by [`crate::ode::Rk`] like [`crate::dopri5`] (the same
//! settings, statistics, errors and one-accepted-step-at-a-time interface; a flight picks it
//! with `solver.method = "dop853"`). Roots are found by [`crate::roots::brent`] on
//! [`Dense853::eval_component`], as for the default integrator.
//!
//! The method is Hairer's `dop853.f` (E. Hairer, S. P. Nørsett, G. Wanner, *Solving
//! Ordinary Differential Equations I*, 2nd ed., Springer 1993, §II.5 and §II.10; code
//! version of 1996): the 12-stage 8th-order formula of Dormand & Prince (Prince & Dormand
//! 1981), the combined 5th/3rd-order error estimator
//! `err = ‖e5‖² / sqrt(‖e5‖² + 0.01 ‖e3‖²)` (scaled by `|h|`), the step-size control of
//! `dop853` (safety 0.9, `fac1` 0.333, `fac2` 6, `beta` 0, exponent 1/8), the
//! starting-step heuristic `hinit` for order 8 and the 7th-order continuous extension
//! `contd8` (three extra stages k14–k16 per accepted step).
//!
//! Coefficients: copied digit for digit from SciPy's
//! `scipy/integrate/_ivp/dop853_coefficients.py` (itself transcribed from Hairer's
//! `dop853.f`), and checked against the `PARAMETER` block of the JPL MATH77 `SXRK8`
//! routine, which carries the same 30-digit values (`C2…C16`, `A21…A1615`, `B1…B12`,
//! `BHH1…BHH3`, `ER1…ER12`, `D41…D716`). The tableau's row sums are tested against `C`.
//!
//! Differences from `dop853.f` (the driver's, shared with Dormand–Prince 5(4)): the norms in
//! the starting-step heuristic are RMS norms (divided by `N`, as in the book, where the
//! Fortran uses plain sums); the step is stretched to `t_end` when within 1 %; a step-size
//! collapse is judged by `Settings::h_min_rel`; non-finite stages reject the step and shrink
//! it; the attempts of one step are bounded by `Settings::max_rejections`. There is no
//! stiffness detection.
//!
//! Cost: 11 right-hand-side evaluations per attempted step (stages 2–12, stage 1 is the
//! previous step's last), plus 1 (`f` at the new point, [`crate::ode::Rhs::eval_step_end`])
//! and 3 (dense output) per accepted step; every one is counted in [`Stats::rhs_evals`].
//! The evaluation at the new point comes before the three dense-output stages (at
//! `t0 + h/10`, `t0 + h/5`, `t0 + 7h/9`, through [`crate::ode::Rhs::eval`]).

// Index loops over the state components read like the tableau they implement.
#![allow(clippy::needless_range_loop)]

use crate::ode::{monopow, scale_max, AlignedStages, DenseOutput, Rk, StepControl, Tableau};
pub use crate::ode::{OdeError, Settings, Stats};

/// Number of stages of the 8th-order formula.
const STAGES: usize = 12;
/// Stages including the first-same-as-last evaluation and the three dense-output stages.
const STAGES_EXT: usize = 16;

/// The DOP853 tableau (SciPy's `dop853_coefficients.py` = Hairer's `dop853.f`).
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
mod tableau {
    use super::STAGES_EXT;

    /// Nodes `c_i`, stages 1–16 (stage 13 is `f` at the step end).
    pub const C: [f64; STAGES_EXT] = [
        0.0,
        0.526001519587677318785587544488e-01,
        0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];

    /// Runge–Kutta matrix; row 12 (stage 13) holds the 8th-order weights `b_i`.
    pub const A: [[f64; STAGES_EXT]; STAGES_EXT] = {
        let mut a = [[0.0; STAGES_EXT]; STAGES_EXT];
        a[1][0] = 5.26001519587677318785587544488e-2;

        a[2][0] = 1.97250569845378994544595329183e-2;
        a[2][1] = 5.91751709536136983633785987549e-2;

        a[3][0] = 2.95875854768068491816892993775e-2;
        a[3][2] = 8.87627564304205475450678981324e-2;

        a[4][0] = 2.41365134159266685502369798665e-1;
        a[4][2] = -8.84549479328286085344864962717e-1;
        a[4][3] = 9.24834003261792003115737966543e-1;

        a[5][0] = 3.7037037037037037037037037037e-2;
        a[5][3] = 1.70828608729473871279604482173e-1;
        a[5][4] = 1.25467687566822425016691814123e-1;

        a[6][0] = 3.7109375e-2;
        a[6][3] = 1.70252211019544039314978060272e-1;
        a[6][4] = 6.02165389804559606850219397283e-2;
        a[6][5] = -1.7578125e-2;

        a[7][0] = 3.70920001185047927108779319836e-2;
        a[7][3] = 1.70383925712239993810214054705e-1;
        a[7][4] = 1.07262030446373284651809199168e-1;
        a[7][5] = -1.53194377486244017527936158236e-2;
        a[7][6] = 8.27378916381402288758473766002e-3;

        a[8][0] = 6.24110958716075717114429577812e-1;
        a[8][3] = -3.36089262944694129406857109825;
        a[8][4] = -8.68219346841726006818189891453e-1;
        a[8][5] = 2.75920996994467083049415600797e1;
        a[8][6] = 2.01540675504778934086186788979e1;
        a[8][7] = -4.34898841810699588477366255144e1;

        a[9][0] = 4.77662536438264365890433908527e-1;
        a[9][3] = -2.48811461997166764192642586468;
        a[9][4] = -5.90290826836842996371446475743e-1;
        a[9][5] = 2.12300514481811942347288949897e1;
        a[9][6] = 1.52792336328824235832596922938e1;
        a[9][7] = -3.32882109689848629194453265587e1;
        a[9][8] = -2.03312017085086261358222928593e-2;

        a[10][0] = -9.3714243008598732571704021658e-1;
        a[10][3] = 5.18637242884406370830023853209;
        a[10][4] = 1.09143734899672957818500254654;
        a[10][5] = -8.14978701074692612513997267357;
        a[10][6] = -1.85200656599969598641566180701e1;
        a[10][7] = 2.27394870993505042818970056734e1;
        a[10][8] = 2.49360555267965238987089396762;
        a[10][9] = -3.0467644718982195003823669022;

        a[11][0] = 2.27331014751653820792359768449;
        a[11][3] = -1.05344954667372501984066689879e1;
        a[11][4] = -2.00087205822486249909675718444;
        a[11][5] = -1.79589318631187989172765950534e1;
        a[11][6] = 2.79488845294199600508499808837e1;
        a[11][7] = -2.85899827713502369474065508674;
        a[11][8] = -8.87285693353062954433549289258;
        a[11][9] = 1.23605671757943030647266201528e1;
        a[11][10] = 6.43392746015763530355970484046e-1;

        a[12][0] = 5.42937341165687622380535766363e-2;
        a[12][5] = 4.45031289275240888144113950566;
        a[12][6] = 1.89151789931450038304281599044;
        a[12][7] = -5.8012039600105847814672114227;
        a[12][8] = 3.1116436695781989440891606237e-1;
        a[12][9] = -1.52160949662516078556178806805e-1;
        a[12][10] = 2.01365400804030348374776537501e-1;
        a[12][11] = 4.47106157277725905176885569043e-2;

        a[13][0] = 5.61675022830479523392909219681e-2;
        a[13][6] = 2.53500210216624811088794765333e-1;
        a[13][7] = -2.46239037470802489917441475441e-1;
        a[13][8] = -1.24191423263816360469010140626e-1;
        a[13][9] = 1.5329179827876569731206322685e-1;
        a[13][10] = 8.20105229563468988491666602057e-3;
        a[13][11] = 7.56789766054569976138603589584e-3;
        a[13][12] = -8.298e-3;

        a[14][0] = 3.18346481635021405060768473261e-2;
        a[14][5] = 2.83009096723667755288322961402e-2;
        a[14][6] = 5.35419883074385676223797384372e-2;
        a[14][7] = -5.49237485713909884646569340306e-2;
        a[14][10] = -1.08347328697249322858509316994e-4;
        a[14][11] = 3.82571090835658412954920192323e-4;
        a[14][12] = -3.40465008687404560802977114492e-4;
        a[14][13] = 1.41312443674632500278074618366e-1;

        a[15][0] = -4.28896301583791923408573538692e-1;
        a[15][5] = -4.69762141536116384314449447206;
        a[15][6] = 7.68342119606259904184240953878;
        a[15][7] = 4.06898981839711007970213554331;
        a[15][8] = 3.56727187455281109270669543021e-1;
        a[15][12] = -1.39902416515901462129418009734e-3;
        a[15][13] = 2.9475147891527723389556272149;
        a[15][14] = -9.15095847217987001081870187138;
        a
    };

    /// Weights of the embedded 3rd-order formula (`BHH1`, `BHH2`, `BHH3` of `dop853.f`,
    /// on stages 1, 9 and 12).
    pub const BHH1: f64 = 0.244094488188976377952755905512;
    /// `BHH2`, on stage 9.
    pub const BHH2: f64 = 0.733846688281611857341361741547;
    /// `BHH3`, on stage 12.
    pub const BHH3: f64 = 0.220588235294117647058823529412e-1;

    /// 5th-order error coefficients `ER1, ER6…ER12` on stages 1–12.
    pub const ER: [f64; 12] = [
        0.1312004499419488073250102996e-01,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.1225156446376204440720569753e+01,
        -0.4957589496572501915214079952,
        0.1664377182454986536961530415e+01,
        -0.3503288487499736816886487290,
        0.3341791187130174790297318841,
        0.8192320648511571246570742613e-01,
        -0.2235530786388629525884427845e-01,
    ];

    /// Dense-output coefficients `D4x…D7x` on stages 1–16 (`contd8` of `dop853.f`).
    pub const D: [[f64; STAGES_EXT]; 4] = {
        let mut d = [[0.0; STAGES_EXT]; 4];
        d[0][0] = -0.84289382761090128651353491142e1;
        d[0][5] = 0.56671495351937776962531783590;
        d[0][6] = -0.30689499459498916912797304727e1;
        d[0][7] = 0.23846676565120698287728149680e1;
        d[0][8] = 0.21170345824450282767155149946e1;
        d[0][9] = -0.87139158377797299206789907490;
        d[0][10] = 0.22404374302607882758541771650e1;
        d[0][11] = 0.63157877876946881815570249290;
        d[0][12] = -0.88990336451333310820698117400e-1;
        d[0][13] = 0.18148505520854727256656404962e2;
        d[0][14] = -0.91946323924783554000451984436e1;
        d[0][15] = -0.44360363875948939664310572000e1;

        d[1][0] = 0.10427508642579134603413151009e2;
        d[1][5] = 0.24228349177525818288430175319e3;
        d[1][6] = 0.16520045171727028198505394887e3;
        d[1][7] = -0.37454675472269020279518312152e3;
        d[1][8] = -0.22113666853125306036270938578e2;
        d[1][9] = 0.77334326684722638389603898808e1;
        d[1][10] = -0.30674084731089398182061213626e2;
        d[1][11] = -0.93321305264302278729567221706e1;
        d[1][12] = 0.15697238121770843886131091075e2;
        d[1][13] = -0.31139403219565177677282850411e2;
        d[1][14] = -0.93529243588444783865713862664e1;
        d[1][15] = 0.35816841486394083752465898540e2;

        d[2][0] = 0.19985053242002433820987653617e2;
        d[2][5] = -0.38703730874935176555105901742e3;
        d[2][6] = -0.18917813819516756882830838328e3;
        d[2][7] = 0.52780815920542364900561016686e3;
        d[2][8] = -0.11573902539959630126141871134e2;
        d[2][9] = 0.68812326946963000169666922661e1;
        d[2][10] = -0.10006050966910838403183860980e1;
        d[2][11] = 0.77771377980534432092869265740;
        d[2][12] = -0.27782057523535084065932004339e1;
        d[2][13] = -0.60196695231264120758267380846e2;
        d[2][14] = 0.84320405506677161018159903784e2;
        d[2][15] = 0.11992291136182789328035130030e2;

        d[3][0] = -0.25693933462703749003312586129e2;
        d[3][5] = -0.15418974869023643374053993627e3;
        d[3][6] = -0.23152937917604549567536039109e3;
        d[3][7] = 0.35763911791061412378285349910e3;
        d[3][8] = 0.93405324183624310003907691704e2;
        d[3][9] = -0.37458323136451633156875139351e2;
        d[3][10] = 0.10409964950896230045147246184e3;
        d[3][11] = 0.29840293426660503123344363579e2;
        d[3][12] = -0.43533456590011143754432175058e2;
        d[3][13] = 0.96324553959188282948394950600e2;
        d[3][14] = -0.39177261675615439165231486172e2;
        d[3][15] = -0.14972683625798562581422125276e3;
        d
    };
}

use tableau::{A, BHH1, BHH2, BHH3, C, D, ER};

/// The DOP853 tableau.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DormandPrince853;

/// The DOP853 integrator.
pub type Dop853<const N: usize> = Rk<DormandPrince853, N>;
/// Dense output of one DOP853 step: `y(t)` to 7th order (Hairer's `contd8`).
pub type Dense853<const N: usize> = DenseOutput<DormandPrince853, N>;

/// The rows of `A` as slices (the driver's form).
const A_ROWS: [&[f64]; STAGES_EXT] = [
    &A[0], &A[1], &A[2], &A[3], &A[4], &A[5], &A[6], &A[7], &A[8], &A[9], &A[10], &A[11], &A[12], &A[13],
    &A[14], &A[15],
];
const D_ROWS: [&[f64]; 4] = [&D[0], &D[1], &D[2], &D[3]];

impl<const N: usize> Tableau<N> for DormandPrince853 {
    const ORDER: i32 = 8;
    const STAGES: usize = STAGES;
    const FSAL_IN_ATTEMPT: bool = false;
    const C: &'static [f64] = &C;
    const A: &'static [&'static [f64]] = &A_ROWS;
    const D: &'static [&'static [f64]] = &D_ROWS;
    type Stages = AlignedStages<N, STAGES_EXT>;
    type Rows = [[f64; N]; 8];
    type Control = Dop853Control;

    #[inline]
    fn stages() -> Self::Stages {
        AlignedStages([[0.0; N]; STAGES_EXT])
    }

    #[inline]
    fn rows() -> Self::Rows {
        [[0.0; N]; 8]
    }

    /// The combined 5th/3rd-order estimate of `dop853.f`, scaled by
    /// `atol + rtol·max(|y|, |y_new|)`.
    #[inline]
    fn error(settings: &Settings, h: f64, y: &[f64; N], y_new: &[f64; N], k: &[[f64; N]]) -> f64 {
        let Settings { rtol, atol, .. } = *settings;
        // (y_new − y)/h = Σ b_j k_j; the 3rd-order estimate subtracts the BHH weights.
        let (mut bk, mut e5) = ([0.0; N], [0.0; N]);
        crate::ode::weighted(1.0, &A[STAGES][..STAGES], k, &mut bk);
        crate::ode::weighted(1.0, &ER, k, &mut e5);
        // The scaled squares component by component (vectorised), then summed in order.
        let (mut q3, mut q5) = ([0.0; N], [0.0; N]);
        for i in 0..N {
            let sk = atol + rtol * scale_max(y[i].abs(), y_new[i].abs());
            let e3 = bk[i] - BHH1 * k[0][i] - BHH2 * k[8][i] - BHH3 * k[11][i];
            let (r3, r5) = (e3 / sk, e5[i] / sk);
            q3[i] = r3 * r3;
            q5[i] = r5 * r5;
        }
        let err3 = q3.iter().fold(0.0, |a, b| a + b);
        let err5 = q5.iter().fold(0.0, |a, b| a + b);
        let mut deno = err5 + 0.01 * err3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * err5 * (1.0 / (N.max(1) as f64 * deno)).sqrt()
    }
}

/// The step-size control of `dop853.f` with its default `beta = 0` (no Lund stabilisation):
/// `h_new = h / clamp(err^(1/8) / 0.9, 1/6, 1/0.333)`, at most `h` right after a rejection.
/// (`dop853.f` divides by `facold^beta` too: with `beta = 0` that is a division by
/// `powf(·, 0) = 1`, exact, so it is left out, with the `facold` it would need.)
/// `err^(1/8)` is `crate::ode::monopow::powf` (no libm call; monotone, relative error
/// below 1e-10; for an error below 2e-7 it is clamped to 1/6 either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dop853Control;

/// Safety factor.
const SAFE: f64 = 0.9;
/// Smallest step ratio `h_new / h`.
const FAC1: f64 = 0.333;
/// Largest step ratio `h_new / h`.
const FAC2: f64 = 6.0;
/// Exponent of the error in the step-size formula (`1/8 − 0.2 beta`, `beta = 0`).
const EXPO1: f64 = 1.0 / 8.0;

impl StepControl for Dop853Control {
    fn initial() -> Self {
        Self
    }

    #[inline]
    fn accepted(&mut self, h: f64, err: f64, after_reject: bool) -> f64 {
        let fac = (monopow::powf(err, EXPO1) / SAFE).clamp(1.0 / FAC2, 1.0 / FAC1);
        let h_new = h / fac;
        if after_reject {
            h_new.min(h)
        } else {
            h_new
        }
    }

    /// `h / min(1/fac1, err^expo1 / safe)`.
    #[inline]
    fn rejected(&self, h: f64, err: f64) -> f64 {
        h / (monopow::powf(err, EXPO1) / SAFE).min(1.0 / FAC1)
    }

    #[inline]
    fn failed(&self, h: f64) -> f64 {
        h * FAC1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dopri5::DormandPrince54;
    use crate::ode::tests::{osc_error, osc_to};

    /// What the driver's generic tableau test does not cover: the two error estimators.
    #[test]
    fn error_weights_are_consistent() {
        // Both embedded formulas are consistent: Σ er = 0, Σ bhh = 1.
        let er: f64 = ER.iter().sum();
        assert!(er.abs() < 1e-14, "sum er = {er}");
        assert!((BHH1 + BHH2 + BHH3 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn cost_accounting() {
        for &tol in &[1e-6, 1e-8, 1e-10, 1e-12] {
            let st = osc_to::<DormandPrince853>(tol, 20.0).stats;
            // 2 at start, 11 per attempt, 4 more per accepted step.
            assert_eq!(st.rhs_evals, 2 + 11 * (st.steps + st.rejected) + 4 * st.steps);
        }
    }

    #[test]
    fn fewer_rhs_evals_than_dopri5() {
        for &tol in &[1e-8, 1e-10] {
            let a = osc_to::<DormandPrince54>(tol, 20.0);
            let b = osc_to::<DormandPrince853>(tol, 20.0);
            let (n5, n8) = (a.stats.rhs_evals, b.stats.rhs_evals);
            assert!(n8 < n5, "tol {tol}: Dop853 {n8} vs Dopri5 {n5} rhs evals");
            let (e5, e8) = (osc_error(&a), osc_error(&b));
            assert!(e8 < 50.0 * tol && e5 < 50.0 * tol, "{e5} {e8}");
        }
    }
}
