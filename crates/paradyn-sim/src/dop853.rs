//! Dormand–Prince 8(5,3) (`DOP853`) with 7th-order dense output.
//!
//! A drop-in alternative to [`crate::ode::Dopri5`]: the same settings, statistics, errors
//! and one-accepted-step-at-a-time interface, so a caller switches integrators by changing
//! a `use` line (`Dop853` for `Dopri5`, `Dense853` for `Dense`). Root finding stays
//! [`crate::ode::brent`] on [`Dense853::eval_component`].
//!
//! The method is Hairer's `dop853.f` (E. Hairer, S. P. Nørsett, G. Wanner, *Solving
//! Ordinary Differential Equations I*, 2nd ed., Springer 1993, §II.5 and §II.10; code
//! version of 1996): the 12-stage 8th-order formula of Dormand & Prince (Prince & Dormand
//! 1981), the combined 5th/3rd-order error estimator
//! `err = ‖e5‖² / sqrt(‖e5‖² + 0.01 ‖e3‖²)` (scaled by `|h|`), the step-size control of
//! `dop853` (safety 0.9, `fac1` 0.333, `fac2` 6, `beta` 0, exponent 1/8 − 0.2 `beta`), the
//! starting-step heuristic `hinit` for order 8 and the 7th-order continuous extension
//! `contd8` (three extra stages k14–k16 per accepted step).
//!
//! Coefficients: copied digit for digit from SciPy's
//! `scipy/integrate/_ivp/dop853_coefficients.py` (itself transcribed from Hairer's
//! `dop853.f`), and checked against the `PARAMETER` block of the JPL MATH77 `SXRK8`
//! routine, which carries the same 30-digit values (`C2…C16`, `A21…A1615`, `B1…B12`,
//! `BHH1…BHH3`, `ER1…ER12`, `D41…D716`). The tableau's row sums are tested against `C`.
//!
//! Differences from `dop853.f`, all matching `ode.rs`: the norms in the starting-step
//! heuristic are RMS norms (divided by `N`, as in the book, where the Fortran uses plain
//! sums); the step is stretched to `t_end` when within 1 %; a step-size collapse is judged
//! by `Settings::h_min_rel`; non-finite stages reject the step and shrink it. There is no
//! stiffness detection.
//!
//! Cost: 11 right-hand-side evaluations per attempted step (stages 2–12, stage 1 is the
//! previous step's last), plus 1 (`f` at the new point) and 3 (dense output) per accepted
//! step; every one is counted in [`Stats::rhs_evals`].
//!
//! Note for event handling: the last right-hand-side call of an accepted step is the dense
//! stage at `t0 + 7/9 h`, not the step end (with `Dopri5` it is the step end); a
//! right-hand side with side effects must not rely on being called last at `t1()`.

// Index loops over the state components read like the tableau they implement.
#![allow(clippy::needless_range_loop)]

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
    pub const BHH2: f64 = 0.733846688281611857341361741547;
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

/// Dense output of one accepted step: `y(t)` for `t` in `[t0, t0 + h]` to 7th order
/// (Hairer's `contd8`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dense853<const N: usize> {
    pub t0: f64,
    pub h: f64,
    r: [[f64; N]; 8],
}

impl<const N: usize> Dense853<N> {
    /// End of the step.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// The interpolated state at `t` (extrapolates outside the step).
    #[inline]
    pub fn eval(&self, t: f64) -> [f64; N] {
        let mut y = [0.0; N];
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = self.eval_component(t, i);
        }
        y
    }

    /// One component of the interpolated state.
    #[inline]
    pub fn eval_component(&self, t: f64, i: usize) -> f64 {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let r = &self.r;
        let conpar = r[4][i] + s * (r[5][i] + s1 * (r[6][i] + s * r[7][i]));
        r[0][i] + s * (r[1][i] + s1 * (r[2][i] + s * (r[3][i] + s1 * conpar)))
    }
}

/// The integrator's state between steps.
#[derive(Debug, Clone)]
pub struct Dop853<const N: usize> {
    pub settings: Settings,
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: [f64; N],
    /// `f(t, y)` (first-same-as-last).
    pub f: [f64; N],
    /// Proposed next step.
    h: f64,
    /// `max(err, 1e-4)` of the previous accepted step (`FACOLD` of `dop853.f`).
    fac_old: f64,
    pub stats: Stats,
}

/// Safety factor.
const SAFE: f64 = 0.9;
/// Smallest step ratio `h_new / h`.
const FAC1: f64 = 0.333;
/// Largest step ratio `h_new / h`.
const FAC2: f64 = 6.0;
/// Lund stabilisation (`dop853.f` default 0).
const BETA: f64 = 0.0;
/// Exponent of the error in the step-size formula.
const EXPO1: f64 = 1.0 / 8.0 - BETA * 0.2;
/// Bound on attempts within one call of `step` (each rejection shrinks `h` by ≥ 10 %).
const MAX_ATTEMPTS: usize = 2000;

impl<const N: usize> Dop853<N> {
    /// Start at `(t, y)`; evaluates `f` once and picks an initial step.
    pub fn new<F>(settings: Settings, t: f64, y: [f64; N], rhs: &mut F) -> Result<Self, OdeError>
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N]),
    {
        let mut f0 = [0.0; N];
        rhs(t, &y, &mut f0);
        let mut s = Self::with_derivative(settings, t, y, f0, rhs)?;
        s.stats.rhs_evals += 1;
        Ok(s)
    }

    /// Start at `(t, y)` with `f0 = f(t, y)` already known (the caller evaluated it):
    /// only the starting-step heuristic's one evaluation is spent here.
    pub fn with_derivative<F>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut F,
    ) -> Result<Self, OdeError>
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N]),
    {
        if f0.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFinite { t });
        }
        let mut s = Self {
            settings,
            t,
            y,
            f: f0,
            h: 0.0,
            fac_old: 1e-4,
            stats: Stats::default(),
        };
        s.h = crate::ode::initial_step(8, &s.settings, t, &y, &f0, rhs, &mut s.stats)?;
        Ok(s)
    }

    /// Go back to an earlier accepted point `(t, y)` with `f = f(t, y)` (to redo a step
    /// up to an event found inside it); the step-size proposal is kept.
    pub fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        self.t = t;
        self.y = y;
        self.f = f;
    }

    /// Take one accepted step, never past `t_end`; the last step lands on `t_end` exactly.
    /// Returns the step's dense output. `self.t`, `self.y`, `self.f` move to the step's end.
    ///
    /// Calling it with `t_end <= self.t` is an error (`StepSizeTooSmall`), not a step of
    /// zero length.
    pub fn step<F>(&mut self, t_end: f64, rhs: &mut F) -> Result<Dense853<N>, OdeError>
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N]),
    {
        let Settings { h_max, h_min_rel, .. } = self.settings;
        let mut reject = false;
        for _ in 0..MAX_ATTEMPTS {
            let remaining = t_end - self.t;
            if remaining.is_nan() || remaining <= 0.0 {
                return Err(OdeError::StepSizeTooSmall {
                    t: self.t,
                    h: remaining,
                });
            }
            let mut h = self.h.min(h_max).min(remaining);
            // Avoid a sliver of a last step: stretch to the end when within 1 %.
            let last = h >= remaining * 0.99;
            if last {
                h = remaining;
            }
            // Collapse: below `h_min_rel` (relative to |t|, at least 1 s) or below what
            // `t + h` can resolve (Hairer's 0.1 |h| <= |t| · uround).
            let h_min = (h_min_rel * self.t.abs().max(1.0)).max(10.0 * f64::EPSILON * self.t.abs());
            if h.is_nan() || h <= 0.0 || (h < h_min && !last) {
                return Err(OdeError::StepSizeTooSmall { t: self.t, h });
            }
            let (y_new, mut k, err) = self.try_step(h, rhs);
            self.stats.rhs_evals += STAGES - 1;
            let mut finite = y_new.iter().all(|v| v.is_finite()) && err.is_finite();
            if finite && err <= 1.0 {
                // Accepted (unless the extra stages turn out non-finite).
                let t0 = self.t;
                let t1 = if last { t_end } else { t0 + h };
                rhs(t1, &y_new, &mut k[STAGES]);
                self.stats.rhs_evals += 1;
                finite = k[STAGES].iter().all(|v| v.is_finite());
                let r = if finite {
                    let r = self.dense(h, &y_new, &mut k, rhs);
                    self.stats.rhs_evals += 3;
                    finite = r.iter().flatten().all(|v| v.is_finite());
                    r
                } else {
                    [[0.0; N]; 8]
                };
                if finite {
                    let fac11 = err.powf(EXPO1);
                    // Lund stabilisation (a no-op for BETA = 0, the dop853 default).
                    let fac = fac11 / self.fac_old.powf(BETA);
                    let fac = (fac / SAFE).clamp(1.0 / FAC2, 1.0 / FAC1);
                    let mut h_new = h / fac;
                    if reject {
                        h_new = h_new.min(h);
                    }
                    if last {
                        // Keep the proposal from the error estimate, not the clipped step.
                        h_new = h_new.max(h);
                    }
                    self.fac_old = err.max(1e-4);
                    self.t = t1;
                    self.y = y_new;
                    self.f = k[STAGES];
                    self.h = h_new.min(h_max);
                    self.stats.steps += 1;
                    return Ok(Dense853 { t0, h, r });
                }
            }
            self.stats.rejected += 1;
            reject = true;
            if finite {
                // Error too large: h_new = h / min(1/fac1, err^expo1 / safe).
                let fac11 = err.powf(EXPO1);
                self.h = h / (fac11 / SAFE).min(1.0 / FAC1);
                if self.h < h_min {
                    return Err(OdeError::StepSizeTooSmall { t: self.t, h: self.h });
                }
            } else {
                // Treat as a failed step: shrink hard.
                self.h = h * FAC1;
                if self.h < h_min {
                    return Err(OdeError::NonFinite { t: self.t });
                }
            }
        }
        Err(OdeError::StepSizeTooSmall { t: self.t, h: self.h })
    }

    /// One DOP853 step of size `h` from the current point: the 8th-order new state, the
    /// stages (1–12 filled; 13–16 are left for the caller) and the combined 5th/3rd-order
    /// error norm of `dop853.f`.
    fn try_step<F>(&self, h: f64, rhs: &mut F) -> ([f64; N], [[f64; N]; STAGES_EXT], f64)
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N]),
    {
        let t = self.t;
        let y = &self.y;
        let mut k = [[0.0; N]; STAGES_EXT];
        k[0] = self.f;
        let mut yt = [0.0; N];
        for s in 1..STAGES {
            stage_state(y, h, &A[s], &k, s, &mut yt);
            rhs(t + C[s] * h, &yt, &mut k[s]);
        }
        // 8th-order solution: row 12 of A holds the weights.
        let mut y_new = [0.0; N];
        stage_state(y, h, &A[STAGES], &k, STAGES, &mut y_new);
        let Settings { rtol, atol, .. } = self.settings;
        let mut err5 = 0.0;
        let mut err3 = 0.0;
        for i in 0..N {
            let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
            // (y_new − y)/h = Σ b_j k_j; the 3rd-order estimate subtracts the BHH weights.
            let mut bk = 0.0;
            let mut e5 = 0.0;
            for j in 0..STAGES {
                bk += A[STAGES][j] * k[j][i];
                e5 += ER[j] * k[j][i];
            }
            let e3 = bk - BHH1 * k[0][i] - BHH2 * k[8][i] - BHH3 * k[11][i];
            err3 += (e3 / sk) * (e3 / sk);
            err5 += (e5 / sk) * (e5 / sk);
        }
        let mut deno = err5 + 0.01 * err3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        let err = h.abs() * err5 * (1.0 / (N.max(1) as f64 * deno)).sqrt();
        (y_new, k, err)
    }

    /// The `contd8` coefficients of an accepted step: evaluates stages 14–16 into `k`
    /// (`k[12]` must hold `f` at the new point).
    fn dense<F>(&self, h: f64, y_new: &[f64; N], k: &mut [[f64; N]; STAGES_EXT], rhs: &mut F) -> [[f64; N]; 8]
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N]),
    {
        let y = &self.y;
        let mut yt = [0.0; N];
        for s in STAGES + 1..STAGES_EXT {
            stage_state(y, h, &A[s], k, s, &mut yt);
            rhs(self.t + C[s] * h, &yt, &mut k[s]);
        }
        let mut r = [[0.0; N]; 8];
        for i in 0..N {
            let ydiff = y_new[i] - y[i];
            let bspl = h * k[0][i] - ydiff;
            r[0][i] = y[i];
            r[1][i] = ydiff;
            r[2][i] = bspl;
            r[3][i] = ydiff - h * k[STAGES][i] - bspl;
            for (m, dm) in D.iter().enumerate() {
                let mut acc = 0.0;
                for j in 0..STAGES_EXT {
                    acc += dm[j] * k[j][i];
                }
                r[4 + m][i] = h * acc;
            }
        }
        r
    }
}

/// `out = y + h Σ_{j<s} a_j k_j` (the state at which stage `s` is evaluated).
#[inline]
fn stage_state<const N: usize>(
    y: &[f64; N],
    h: f64,
    a: &[f64; STAGES_EXT],
    k: &[[f64; N]; STAGES_EXT],
    s: usize,
    out: &mut [f64; N],
) {
    for i in 0..N {
        let mut acc = 0.0;
        for j in 0..s {
            acc += a[j] * k[j][i];
        }
        out[i] = y[i] + h * acc;
    }
}

impl<const N: usize> crate::ode::Stepper<N> for Dop853<N> {
    type Dense = Dense853<N>;
    #[inline]
    fn start<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut F,
    ) -> Result<Self, OdeError> {
        Self::with_derivative(settings, t, y, f0, rhs)
    }
    #[inline]
    fn step<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        &mut self,
        t_end: f64,
        rhs: &mut F,
    ) -> Result<Dense853<N>, OdeError> {
        Dop853::step(self, t_end, rhs)
    }
    /// DOP853's last stage is a dense-output stage inside the step, so the marked call is an
    /// extra evaluation at the step's end (counted in the stats).
    #[inline]
    fn step_marked<F: FnMut(f64, &[f64; N], &mut [f64; N], bool)>(
        &mut self,
        t_end: f64,
        rhs: &mut F,
    ) -> Result<Dense853<N>, OdeError> {
        let d = Dop853::step(self, t_end, &mut |t, y: &[f64; N], dy: &mut [f64; N]| {
            rhs(t, y, dy, false)
        })?;
        let mut f = [0.0; N];
        rhs(self.t, &self.y, &mut f, true);
        self.stats.rhs_evals += 1;
        Ok(d)
    }
    #[inline]
    fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        Dop853::rewind(self, t, y, f);
    }
    #[inline]
    fn point(&self) -> (f64, [f64; N], [f64; N]) {
        (self.t, self.y, self.f)
    }
    #[inline]
    fn work(&self) -> Stats {
        self.stats
    }
}

impl<const N: usize> crate::ode::Interpolant<N> for Dense853<N> {
    #[inline]
    fn span(&self) -> (f64, f64) {
        (self.t0, self.t1())
    }
    #[inline]
    fn at(&self, t: f64) -> [f64; N] {
        self.eval(t)
    }
    #[inline]
    fn component(&self, t: f64, i: usize) -> f64 {
        self.eval_component(t, i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{brent, Dopri5};

    /// Harmonic oscillator y'' = −y: exact solution (sin t, cos t).
    fn osc(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    fn fixed(h: f64) -> Settings {
        Settings {
            rtol: 1e3,
            atol: 1e3,
            h_max: h,
            h_min_rel: 1e-14,
        }
    }

    /// Integrate the oscillator to `t_end` with fixed steps `h` (tolerance effectively off).
    fn fixed_step_error(h: f64, t_end: f64) -> f64 {
        let mut rhs = osc;
        let mut s = Dop853::new(fixed(h), 0.0, [0.0, 1.0], &mut rhs).unwrap();
        for _ in 0..100_000 {
            if s.t >= t_end {
                break;
            }
            let d = s.step(t_end, &mut rhs).unwrap();
            assert!(d.h <= h * (1.0 + 1e-12) || d.t1() == t_end);
        }
        assert_eq!(s.t, t_end);
        ((s.y[0] - t_end.sin()).powi(2) + (s.y[1] - t_end.cos()).powi(2)).sqrt()
    }

    #[test]
    fn tableau_is_consistent() {
        // Row sums of A equal the nodes (checks the transcription of every row).
        for s in 1..STAGES_EXT {
            let row: f64 = A[s].iter().sum();
            let c = if s == STAGES { 1.0 } else { C[s] };
            assert!((row - c).abs() < 1e-14, "row {s}: {row} vs {c}");
        }
        // Explicit: nothing on or above the diagonal.
        for s in 0..STAGES_EXT {
            for j in s..STAGES_EXT {
                assert_eq!(A[s][j], 0.0, "a[{s}][{j}]");
            }
        }
        // Both embedded formulas are consistent: Σ er = 0, Σ bhh = 1.
        let er: f64 = ER.iter().sum();
        assert!(er.abs() < 1e-14, "sum er = {er}");
        assert!((BHH1 + BHH2 + BHH3 - 1.0).abs() < 1e-15);
        // The 8th-order weights satisfy b·c^(q−1) = 1/q for q = 1..8.
        for q in 1..=8 {
            let sum: f64 = (0..STAGES).map(|j| A[STAGES][j] * C[j].powi(q - 1)).sum();
            assert!((sum - 1.0 / f64::from(q)).abs() < 1e-14, "q = {q}: {sum}");
        }
    }

    #[test]
    fn order_of_convergence_is_eight() {
        // Halving the step divides the global error by 2^8 = 256 for an 8th-order method.
        let e1 = fixed_step_error(0.8, 10.0);
        let e2 = fixed_step_error(0.4, 10.0);
        let e3 = fixed_step_error(0.2, 10.0);
        let p1 = (e1 / e2).log2();
        let p2 = (e2 / e3).log2();
        eprintln!("dop853 fixed-step errors {e1:e} {e2:e} {e3:e}; orders {p1:.3} {p2:.3}");
        assert!((p2 - 8.0).abs() < 0.5, "observed order {p2}");
        assert!((p1 - 8.0).abs() < 1.0, "observed order {p1}");
    }

    #[test]
    fn adaptive_meets_tolerance() {
        for &tol in &[1e-6, 1e-8, 1e-10, 1e-12] {
            let settings = Settings {
                rtol: tol,
                atol: tol,
                ..Settings::default()
            };
            let mut rhs = osc;
            let mut s = Dop853::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
            let t_end = 20.0;
            for _ in 0..100_000 {
                if s.t >= t_end {
                    break;
                }
                s.step(t_end, &mut rhs).unwrap();
            }
            assert_eq!(s.t, t_end);
            let err = (s.y[0] - t_end.sin()).abs().max((s.y[1] - t_end.cos()).abs());
            eprintln!("dop853 tol {tol:e}: err {err:e}, {:?}", s.stats);
            // Global error over ~3 periods stays within a small multiple of the local tolerance.
            assert!(err < 50.0 * tol, "tol {tol}: err {err}");
            // Cost accounting: 2 at start, 11 per attempt, 4 more per accepted step.
            let st = s.stats;
            assert_eq!(st.rhs_evals, 2 + 11 * (st.steps + st.rejected) + 4 * st.steps);
        }
    }

    #[test]
    fn dense_output_is_seventh_order() {
        // Error of the interpolant at interior points shrinks like h^8 (local order 8).
        let mut errs = Vec::new();
        let hs = [0.4, 0.2, 0.1];
        for &h in &hs {
            let mut rhs = osc;
            let mut s = Dop853::new(fixed(h), 0.0, [0.0, 1.0], &mut rhs).unwrap();
            let d = s.step(10.0, &mut rhs).unwrap();
            assert_eq!(d.h, h);
            let mut worst: f64 = 0.0;
            for j in 1..10 {
                let t = d.t0 + d.h * f64::from(j) / 10.0;
                let y = d.eval(t);
                worst = worst.max((y[0] - t.sin()).abs()).max((y[1] - t.cos()).abs());
                assert_eq!(d.eval_component(t, 0), y[0]);
                assert_eq!(d.eval_component(t, 1), y[1]);
            }
            errs.push(worst);
        }
        let p1 = (errs[0] / errs[1]).log2();
        let p2 = (errs[1] / errs[2]).log2();
        eprintln!("dop853 dense errors {errs:?}; local orders {p1:.3} {p2:.3}");
        assert!(p1 > 7.5 && p2 > 7.5, "dense-output local order {p1} {p2}");
        // Ends reproduce the step: y0 exactly, y1 to rounding.
        let settings = Settings {
            rtol: 1e-9,
            atol: 1e-9,
            ..Settings::default()
        };
        let mut rhs = osc;
        let mut s = Dop853::new(settings, 0.0, [0.3, 1.0], &mut rhs).unwrap();
        for _ in 0..5 {
            let y0 = s.y;
            let d = s.step(10.0, &mut rhs).unwrap();
            assert_eq!(d.eval(d.t0), y0);
            let y1 = d.eval(d.t1());
            for i in 0..2 {
                assert!(
                    (y1[i] - s.y[i]).abs() <= 2.0 * f64::EPSILON * s.y[i].abs().max(y0[i].abs()),
                    "{} vs {}",
                    y1[i],
                    s.y[i]
                );
            }
            assert_eq!(d.t1(), s.t);
        }
    }

    #[test]
    fn event_located_on_dense_output() {
        // Vacuum fall from h0 = 100 m: h(t) = h0 − g t²/2, impact at sqrt(2 h0/g).
        let g = 9.80665;
        let mut rhs = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            dy[0] = y[1];
            dy[1] = -g;
        };
        let settings = Settings {
            rtol: 1e-10,
            atol: 1e-10,
            ..Settings::default()
        };
        let mut s = Dop853::new(settings, 0.0, [100.0, 0.0], &mut rhs).unwrap();
        let mut t_impact = f64::NAN;
        for _ in 0..10_000 {
            let h_old = s.y[0];
            let d = s.step(100.0, &mut rhs).unwrap();
            if s.y[0] <= 0.0 {
                t_impact = brent(
                    |t| d.eval_component(t, 0),
                    d.t0,
                    d.t1(),
                    h_old,
                    s.y[0],
                    1e-13,
                    100,
                );
                break;
            }
        }
        let exact = (2.0 * 100.0 / g).sqrt();
        assert!((t_impact - exact).abs() < 1e-11, "{t_impact} vs {exact}");
    }

    #[test]
    fn collapse_is_an_error() {
        // y' = 1/(1 − t) blows up at t = 1: the step size must collapse with an error, not hang.
        let mut rhs = |t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = 1.0 / (1.0 - t);
        let settings = Settings {
            rtol: 1e-10,
            atol: 1e-10,
            ..Settings::default()
        };
        let mut s = Dop853::new(settings, 0.0, [0.0], &mut rhs).unwrap();
        let mut result = Ok(());
        for _ in 0..100_000 {
            match s.step(2.0, &mut rhs) {
                Ok(_) if s.t >= 2.0 => break,
                Ok(_) => {}
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        eprintln!("dop853 collapse: {result:?} after {:?}", s.stats);
        assert!(result.is_err(), "reached t = {}", s.t);
        assert!(s.t < 1.0);
    }

    #[test]
    fn non_finite_and_misuse_are_errors() {
        let mut rhs = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0].sqrt();
        let settings = Settings::default();
        // f(y0) not finite.
        let mut bad = |_t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = f64::NAN;
        assert!(matches!(
            Dop853::new(settings, 0.0, [1.0], &mut bad),
            Err(OdeError::NonFinite { .. })
        ));
        // Stepping to where we already are.
        let mut s = Dop853::new(settings, 0.0, [1.0], &mut rhs).unwrap();
        for _ in 0..1000 {
            if s.t >= 1.0 {
                break;
            }
            s.step(1.0, &mut rhs).unwrap();
        }
        assert_eq!(s.t, 1.0);
        assert!(s.step(1.0, &mut rhs).is_err());
        // y = (1 + t/2)^2 for y' = sqrt(y), y(0) = 1.
        assert!((s.y[0] - 2.25).abs() < 1e-7, "{}", s.y[0]);
    }

    /// Integrate the oscillator over [0, 20] with both integrators; returns the evals.
    fn evals_both(tol: f64) -> (usize, usize, f64, f64) {
        let settings = Settings {
            rtol: tol,
            atol: tol,
            ..Settings::default()
        };
        let t_end = 20.0;
        let mut rhs = osc;
        let mut a = Dopri5::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
        for _ in 0..1_000_000 {
            if a.t >= t_end {
                break;
            }
            a.step(t_end, &mut rhs).unwrap();
        }
        let mut b = Dop853::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
        for _ in 0..1_000_000 {
            if b.t >= t_end {
                break;
            }
            b.step(t_end, &mut rhs).unwrap();
        }
        assert_eq!((a.t, b.t), (t_end, t_end));
        let err = |y: [f64; 2]| (y[0] - t_end.sin()).abs().max((y[1] - t_end.cos()).abs());
        eprintln!(
            "tol {tol:e}: Dopri5 {} rhs evals ({} steps, {} rejected, err {:e}); \
             Dop853 {} rhs evals ({} steps, {} rejected, err {:e})",
            a.stats.rhs_evals,
            a.stats.steps,
            a.stats.rejected,
            err(a.y),
            b.stats.rhs_evals,
            b.stats.steps,
            b.stats.rejected,
            err(b.y),
        );
        (a.stats.rhs_evals, b.stats.rhs_evals, err(a.y), err(b.y))
    }

    #[test]
    fn fewer_rhs_evals_than_dopri5() {
        for &tol in &[1e-8, 1e-10] {
            let (n5, n8, e5, e8) = evals_both(tol);
            assert!(n8 < n5, "tol {tol}: Dop853 {n8} vs Dopri5 {n5} rhs evals");
            assert!(e8 < 50.0 * tol && e5 < 50.0 * tol, "{e5} {e8}");
        }
    }
}
