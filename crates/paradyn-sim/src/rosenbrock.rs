//! A stiffly stable integrator for the fully-open quasi-steady descent, and the stepper that
//! hands a piece over to it from Dormand–Prince 5(4) once DP5 is limited by stability.
//!
//! [`Rosenbrock`] is ROS34PW2, a linearly implicit Rosenbrock-W method of order 3 with an
//! embedded method of order 2, L-stable and stiffly accurate: J. Rang, L. Angermann, *New
//! Rosenbrock W-methods of order 3 for partial differential algebraic equations of index 1*,
//! BIT Numer. Math. 45 (2005) 761–787, table "ROS34PW2". One step of size `h` solves
//! `(I − hγJ) k_i = h f(t + α_i h, y + Σ_{j<i} α_ij k_j) + hJ Σ_{j<i} γ_ij k_j` for its four
//! stages (one LU of `I − hγJ`, the state's size) and takes `y1 = y + Σ b_i k_i`; the error
//! estimate is `Σ (b_i − b̂_i) k_i`, in the norm of [`crate::dopri5`] (same `rtol`, `atol`).
//! The explicit time dependence enters as `+ h²γ_i ∂f/∂t` (`γ_i = γ + Σ_j γ_ij`). As a
//! W-method its order holds for any matrix in place of `J` (test
//! `order_three_with_any_matrix`), so `J` and `∂f/∂t` — forward differences of `f` — are kept
//! over two accepted steps ([`JAC_MAX_AGE`]) and refreshed after a rejection. The step size
//! follows Gustafsson's predictive control ([`Predictive`]). Cost per accepted step: 3
//! stage evaluations and `f` at the new point (the next step's first stage and the dense
//! output's end slope), plus `N + 1` evaluations each time the derivatives are refreshed.
//! Dense output: the cubic Hermite interpolant of `y0, f0, y1, f1` (local error `O(h⁴)`, the
//! method's order), in the row form of [`crate::ode::DenseOutput`].
//!
//! [`StiffSwitch`] is what a flight's long last piece runs (the hook in `flight.rs`'s
//! `run_inner`: nothing scheduled before the time limit and at least [`LONG_PIECE`] to the
//! ground by height / descent rate): Dormand–Prince 5(4), exactly
//! (the same steps, so a flight that never turns stiff is bit for bit the DP5 flight), until
//! the step size has stopped growing fast and the stability test says DP5 is near its bound:
//! the forward-difference Jacobian's spectral radius `ρ` times the proposed step, `h·ρ ≥`
//! [`STIFF_H_RHO`] (DP5's stability interval on the negative real axis ends at `h|λ| ≈ 3.3`;
//! Hairer's `dopri5` declares stiffness at 3.25, Hairer & Wanner *Solving ODEs II*, §IV.2).
//! From there the piece continues with [`Rosenbrock`], starting from that Jacobian. The step
//! the piece ends with is carried into the next; a resumed piece runs the test before its
//! first step too, so a descent cut by a root (a wind-table knot) goes on with Rosenbrock.

// Index loops over the state components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use crate::dopri5::DormandPrince54;
use crate::ode::{
    initial_step, DenseOutput, Interpolant, OdeError, Rhs, Rk, Settings, Stats, StepControl, Stepper, Tableau,
};

/// ROS34PW2's diagonal `γ`.
const GAMMA: f64 = 4.358_665_215_084_59e-1;
/// `α_ij`, row `i` with `i` entries (stage `i` is evaluated at `y + Σ_j α_ij k_j`).
const ALPHA: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [8.717_330_430_169_18e-1, 0.0, 0.0],
    [8.445_706_001_536_942e-1, -1.129_906_423_648_418_5e-1, 0.0],
    [0.0, 0.0, 1.0],
];
/// `γ_ij` below the diagonal.
const GAMMAS: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [-8.717_330_430_169_18e-1, 0.0, 0.0],
    [-9.033_805_701_304_408e-1, 5.418_067_238_809_533e-2, 0.0],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021e-1,
    ],
];
/// Stage nodes `α_i = Σ_j α_ij`.
const NODES: [f64; 4] = [0.0, 8.717_330_430_169_18e-1, 7.315_799_577_888_524e-1, 1.0];
/// Weights of the 3rd-order solution.
const B: [f64; 4] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102,
    4.358_665_215_084_59e-1,
];
/// Weights of the embedded 2nd-order solution.
const B_HAT: [f64; 4] = [
    3.781_090_314_581_937e-1,
    -9.604_229_221_242_318e-2,
    0.5,
    2.179_332_607_542_295e-1,
];
/// Order of the propagated solution.
pub const ORDER: i32 = 3;

/// The elementary (I) step-size control of [`Rosenbrock`], a [`StepControl`] like Dormand–
/// Prince's PI control ([`crate::dopri5::PiControl`]): the error estimate is `O(h³)` (embedded
/// order 2), so `h_new = h · clamp(0.9 · err^(−1/3), 0.2, 6)`, at most `h` right after a
/// rejection; a rejected attempt shrinks by `clamp(0.9 · err^(−1/3), 0.2, 1)`, a failed one
/// (not finite, or `I − hγJ` singular) by 0.2. It has no memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IControl;

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 6.0;
/// The error estimate is `O(h³)` (embedded order 2).
const EXPO: f64 = 1.0 / 3.0;

impl StepControl for IControl {
    fn initial() -> Self {
        Self
    }

    #[inline]
    fn accepted(&mut self, h: f64, err: f64, after_reject: bool) -> f64 {
        let mut fac = (SAFETY * err.max(1e-10).powf(-EXPO)).clamp(FAC_MIN, FAC_MAX);
        if after_reject {
            fac = fac.min(1.0);
        }
        h * fac
    }

    #[inline]
    fn rejected(&self, h: f64, err: f64) -> f64 {
        h * (SAFETY * err.powf(-EXPO)).clamp(FAC_MIN, 1.0)
    }

    #[inline]
    fn failed(&self, h: f64) -> f64 {
        h * FAC_MIN
    }
}
/// Gustafsson's predictive step-size control (K. Gustafsson, ACM TOMS 20 (1994) 496–517; as in
/// Hairer's `rodas.f`), the control of [`Rosenbrock`]: after an accepted step
/// that follows another, the proposal of [`IControl`] is capped by the step that the error's
/// observed growth predicts, `h · 0.9 · (h/h_acc) · (err_acc/err²)^(1/3)` (clamped like
/// [`IControl`]'s factor; `h_acc`, `err_acc ≥ 0.01`: the previous accepted step). Where the
/// error grows faster than `h³` — a W-method's Jacobian grows stale at `h·ρ(J)` ≈ 30 — the
/// I control alone overshoots and every other step was rejected; rejections and failures
/// are [`IControl`]'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Predictive {
    /// `(h_acc, max(err_acc, 0.01))` of the previous accepted step.
    last: Option<(f64, f64)>,
}

impl StepControl for Predictive {
    fn initial() -> Self {
        Self { last: None }
    }

    #[inline]
    fn accepted(&mut self, h: f64, err: f64, after_reject: bool) -> f64 {
        let mut h_new = IControl.accepted(h, err, after_reject);
        if let Some((h_acc, err_acc)) = self.last {
            let e = err.max(1e-10);
            let fac = (SAFETY * (h / h_acc) * (err_acc / (e * e)).powf(EXPO)).clamp(FAC_MIN, FAC_MAX);
            h_new = h_new.min(h * fac);
        }
        self.last = Some((h, err.max(1e-2)));
        h_new
    }

    #[inline]
    fn rejected(&self, h: f64, err: f64) -> f64 {
        IControl.rejected(h, err)
    }

    #[inline]
    fn failed(&self, h: f64) -> f64 {
        IControl.failed(h)
    }
}

/// Accepted steps after which the Jacobian is recomputed even without a rejection. At the
/// descent's steps (`h·ρ(J)` ≈ 30) the error estimate grows with the Jacobian's age (from
/// 5000 m, steps of 26–30 s: err ≈ 0.4 with a fresh one, 1.0–1.3 at age 2), so a fresh one every
/// other step buys longer steps than its `N + 1` evaluations cost (measured on that flight,
/// age 10 → 2: 99 → 96 steps, 12 → 4 rejections, 635 → 614 right-hand sides).
const JAC_MAX_AGE: usize = 2;
/// The shortest fully-open piece (s) worth watching for stiffness: Dormand–Prince's steps take
/// tens of seconds of the decaying transient to grow to the stability bound (in the standard
/// flight's 10 s last piece they grow from 0.02 s to 1.25 s and never reach it), so a shorter
/// piece is left to Dormand–Prince alone, exactly as before, without the watch's overhead.
pub const LONG_PIECE: f64 = 60.0;
/// `h·ρ(J)` at or above which Dormand–Prince 5(4) counts as limited by stability: below its
/// bound 3.3, because its steps, growing by less than 19 % a step once the switch is tested,
/// reach the bound within a few steps, and the Rosenbrock steps from there cost less (from
/// 5000 m the switch comes at t = 24 s instead of 42 s: 6 steps and 26 right-hand sides fewer).
pub const STIFF_H_RHO: f64 = 2.0;
/// The growth of the explicit steps below which the switch is tested: the newest four at most
/// this times the four before (at most 19 % a step).
const GROWN: f64 = 2.0;

/// The dense output of one [`Rosenbrock`] step: the cubic Hermite interpolant through
/// `(t0, y0, f0)` and `(t0 + h, y1, f1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hermite<const N: usize> {
    /// Start of the step (s).
    pub t0: f64,
    /// Length of the step (s).
    pub h: f64,
    /// `y0`, `Δy`, `h f0 − Δy`, `Δy − h f1 − (h f0 − Δy)`.
    r: [[f64; N]; 4],
}

impl<const N: usize> Hermite<N> {
    /// The interpolant of a step from `(t0, y0, f0)` to `(t0 + h, y1, f1)`.
    pub fn new(t0: f64, h: f64, (y0, f0): (&[f64; N], &[f64; N]), (y1, f1): (&[f64; N], &[f64; N])) -> Self {
        let mut r = [[0.0; N]; 4];
        for i in 0..N {
            let dy = y1[i] - y0[i];
            let b = h * f0[i] - dy;
            r[0][i] = y0[i];
            r[1][i] = dy;
            r[2][i] = b;
            r[3][i] = dy - h * f1[i] - b;
        }
        Self { t0, h, r }
    }
}

impl<const N: usize> Interpolant<N> for Hermite<N> {
    #[inline]
    fn span(&self) -> (f64, f64) {
        (self.t0, self.t0 + self.h)
    }
    #[inline]
    fn at(&self, t: f64) -> [f64; N] {
        std::array::from_fn(|i| self.component(t, i))
    }
    #[inline]
    fn component(&self, t: f64, i: usize) -> f64 {
        let s = (t - self.t0) / self.h;
        let r = &self.r;
        r[0][i] + s * (r[1][i] + (1.0 - s) * (r[2][i] + s * r[3][i]))
    }
}

/// A square matrix of the state's size, rows first.
type Matrix<const N: usize> = [[f64; N]; N];

/// LU decomposition with partial pivoting in place; `false` if a pivot is zero or not finite.
fn lu<const N: usize>(a: &mut Matrix<N>, piv: &mut [usize; N]) -> bool {
    for k in 0..N {
        let p = (k..N)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap_or(k);
        piv[k] = p;
        a.swap(k, p);
        let d = a[k][k];
        if d == 0.0 || !d.is_finite() {
            return false;
        }
        for i in k + 1..N {
            let l = a[i][k] / d;
            a[i][k] = l;
            for j in k + 1..N {
                a[i][j] -= l * a[k][j];
            }
        }
    }
    true
}

/// Solve `A x = b` in place from [`lu`]'s factors.
fn lu_solve<const N: usize>(a: &Matrix<N>, piv: &[usize; N], b: &mut [f64; N]) {
    for k in 0..N {
        b.swap(k, piv[k]);
    }
    for i in 0..N {
        for j in 0..i {
            b[i] -= a[i][j] * b[j];
        }
    }
    for i in (0..N).rev() {
        for j in i + 1..N {
            b[i] -= a[i][j] * b[j];
        }
        b[i] /= a[i][i];
    }
}

/// `J v`.
fn mul<const N: usize>(j: &Matrix<N>, v: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| (0..N).map(|k| j[i][k] * v[k]).sum())
}

/// `∂f/∂y` and `∂f/∂t` at `(t, y)` with `f = f(t, y)`, by forward differences (`N + 1`
/// evaluations): column `j` from a step `√ε·max(|y_j|, 1)` (states in m and m/s: 1 is the
/// unit's scale), `∂f/∂t` from `√ε·max(|t|, 1)` s.
pub fn jacobian<const N: usize, R: Rhs<N>>(
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    rhs: &mut R,
) -> (Matrix<N>, [f64; N]) {
    let mut jac = [[0.0; N]; N];
    let mut yp = *y;
    let mut fp = [0.0; N];
    for j in 0..N {
        let d = f64::EPSILON.sqrt() * y[j].abs().max(1.0);
        yp[j] = y[j] + d;
        let d = yp[j] - y[j];
        rhs.eval(t, &yp, &mut fp);
        for i in 0..N {
            jac[i][j] = (fp[i] - f[i]) / d;
        }
        yp[j] = y[j];
    }
    let tp = t + f64::EPSILON.sqrt() * t.abs().max(1.0);
    rhs.eval(tp, y, &mut fp);
    let dfdt = std::array::from_fn(|i| (fp[i] - f[i]) / (tp - t));
    (jac, dfdt)
}

/// The spectral radius of `J`, estimated as `‖J³²‖_F^(1/32)` (five squarings; overestimates
/// by at most the 32nd root of the eigenvector basis's condition number). 0 for `J = 0`; NaN
/// or infinite if `J` is not finite.
pub fn spectral_radius<const N: usize>(jac: &Matrix<N>) -> f64 {
    // `m` is `J^(2^k) / e^ln_scale`, rescaled to unit Frobenius norm before each squaring.
    let mut m = *jac;
    let mut ln_scale = 0.0;
    for _ in 0..5 {
        let norm = frobenius(&m);
        if norm == 0.0 || !norm.is_finite() {
            return if norm == 0.0 { 0.0 } else { f64::NAN };
        }
        ln_scale = 2.0 * (ln_scale + norm.ln());
        m.iter_mut().flatten().for_each(|v| *v /= norm);
        m = std::array::from_fn(|i| std::array::from_fn(|j| (0..N).map(|k| m[i][k] * m[k][j]).sum()));
    }
    let norm = frobenius(&m);
    if norm == 0.0 {
        return 0.0;
    }
    ((ln_scale + norm.ln()) / 32.0).exp()
}

fn frobenius<const N: usize>(m: &Matrix<N>) -> f64 {
    m.iter().flatten().map(|v| v * v).sum::<f64>().sqrt()
}

/// The ROS34PW2 integrator's state between steps.
#[derive(Debug, Clone)]
pub struct Rosenbrock<const N: usize> {
    /// The tolerances and limits it runs with.
    pub settings: Settings,
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: [f64; N],
    /// `f(t, y)`.
    pub f: [f64; N],
    /// Proposed next step.
    h: f64,
    /// The step-size controller.
    control: Predictive,
    /// The Jacobian in use.
    jac: Matrix<N>,
    /// `∂f/∂t` where `jac` was computed.
    dfdt: [f64; N],
    /// Whether `jac` was computed at the current point.
    jac_fresh: bool,
    /// Accepted steps since `jac` was computed.
    jac_age: usize,
    /// The age at which `jac` is recomputed ([`JAC_MAX_AGE`]).
    jac_max_age: usize,
    /// Work done since the start.
    pub stats: Stats,
}

impl<const N: usize> Rosenbrock<N> {
    /// Start at `(t, y)` with `f0 = f(t, y)`, a first step `h` and the derivatives
    /// `(∂f/∂y, ∂f/∂t)` at `(t, y)` ([`jacobian`]; no evaluation here).
    pub fn with_jacobian(
        settings: Settings,
        (t, y, f0): (f64, [f64; N], [f64; N]),
        h: f64,
        (jac, dfdt): (Matrix<N>, [f64; N]),
    ) -> Result<Self, OdeError> {
        let given = f0.iter().chain(jac.iter().flatten()).chain(&dfdt);
        if given.into_iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFinite { t });
        }
        Ok(Self {
            settings,
            t,
            y,
            f: f0,
            h,
            control: Predictive::initial(),
            jac,
            dfdt,
            jac_fresh: true,
            jac_age: 0,
            jac_max_age: JAC_MAX_AGE,
            stats: Stats::default(),
        })
    }

    /// The step size the controller proposes next.
    pub fn proposal(&self) -> f64 {
        self.h
    }

    fn refresh_jacobian<R: Rhs<N>>(&mut self, rhs: &mut R) {
        (self.jac, self.dfdt) = jacobian(self.t, &self.y, &self.f, rhs);
        self.stats.rhs_evals += N + 1;
        self.jac_fresh = true;
        self.jac_age = 0;
    }

    /// One attempt of size `h`: the new state and the scaled error norm, `None` if
    /// `I − hγJ` is singular.
    fn attempt<R: Rhs<N>>(&mut self, h: f64, rhs: &mut R) -> Option<([f64; N], f64)> {
        let mut m = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                m[i][j] = f64::from(u8::from(i == j)) - h * GAMMA * self.jac[i][j];
            }
        }
        let mut piv = [0; N];
        if !lu(&mut m, &mut piv) {
            return None;
        }
        let mut k = [[0.0; N]; 4];
        for s in 0..4 {
            let mut ys = self.y;
            let mut g = [0.0; N];
            for j in 0..s {
                for i in 0..N {
                    ys[i] += ALPHA[s][j] * k[j][i];
                    g[i] += GAMMAS[s][j] * k[j][i];
                }
            }
            let mut fs = self.f;
            if s > 0 {
                rhs.eval(self.t + NODES[s] * h, &ys, &mut fs);
                self.stats.rhs_evals += 1;
            }
            let jg = mul(&self.jac, &g);
            // `γ_s = γ + Σ_j γ_sj` weighs the explicit time dependence.
            let gs = h * (GAMMA + GAMMAS[s].iter().sum::<f64>());
            let mut b: [f64; N] = std::array::from_fn(|i| h * (fs[i] + jg[i] + gs * self.dfdt[i]));
            lu_solve(&m, &piv, &mut b);
            k[s] = b;
        }
        let Settings { rtol, atol, .. } = self.settings;
        let mut y1 = self.y;
        let mut err = 0.0;
        for i in 0..N {
            let (mut dy, mut e) = (0.0, 0.0);
            for s in 0..4 {
                dy += B[s] * k[s][i];
                e += (B[s] - B_HAT[s]) * k[s][i];
            }
            y1[i] += dy;
            let sk = atol + rtol * self.y[i].abs().max(y1[i].abs());
            err += (e / sk) * (e / sk);
        }
        Some((y1, (err / N as f64).sqrt()))
    }

    /// One accepted step, never past `t_end`; the last step lands on `t_end` exactly (the
    /// same rules as [`crate::ode::Rk::step`]: stretch within 1 %, collapse and rejection
    /// limits). `f` at the new point is evaluated by [`Rhs::eval_step_end`] once per accepted
    /// attempt, then [`Rhs::step_accepted`].
    pub fn step<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<Hermite<N>, OdeError> {
        let limit = self.settings.max_steps;
        if self.stats.steps >= limit {
            return Err(OdeError::StepLimit { t: self.t, limit });
        }
        let mut rejections = 0;
        loop {
            let (h, last, h_min) = self.next_size(t_end)?;
            if self.jac_age >= self.jac_max_age {
                self.refresh_jacobian(rhs);
            }
            let t1 = if last { t_end } else { self.t + h };
            let tried = self.attempt(h, rhs);
            let mut error = None;
            if let Some((y1, err)) = tried {
                if err.is_finite() && y1.iter().all(|v| v.is_finite()) {
                    if err <= 1.0 {
                        let mut f1 = [0.0; N];
                        rhs.eval_step_end(t1, &y1, &mut f1);
                        self.stats.rhs_evals += 1;
                        if f1.iter().all(|v| v.is_finite()) {
                            rhs.step_accepted();
                            return Ok(self.accept(h, t1, last, rejections > 0, err, y1, f1));
                        }
                    } else {
                        error = Some(err);
                    }
                }
            }
            rejections += 1;
            self.reject(h, h_min, error, rejections, rhs)?;
        }
    }

    /// After a rejected attempt of size `h` (`error`: its finite error norm, `None` if it was
    /// not finite or `I − hγJ` singular): count it, refresh an old Jacobian, shrink the step.
    /// An error past [`Settings::max_rejections`] or below the collapse size `h_min`.
    fn reject<R: Rhs<N>>(
        &mut self,
        h: f64,
        h_min: f64,
        error: Option<f64>,
        rejections: usize,
        rhs: &mut R,
    ) -> Result<(), OdeError> {
        let t = self.t;
        self.stats.rejected += 1;
        if rejections >= self.settings.max_rejections {
            return Err(OdeError::TooManyRejections { t, h, rejections });
        }
        // A rejection with an old Jacobian retries with a fresh one.
        if !self.jac_fresh {
            self.refresh_jacobian(rhs);
        }
        self.h = match error {
            Some(err) => self.control.rejected(h, err),
            None => self.control.failed(h),
        };
        if self.h >= h_min {
            Ok(())
        } else if error.is_some() {
            Err(OdeError::StepSizeTooSmall { t, h: self.h })
        } else {
            Err(OdeError::NonFinite { t })
        }
    }

    /// The size of the next attempt towards `t_end`, whether it is the last (within 1 % of
    /// the end: stretched to it), and the collapse size below which it is an error.
    fn next_size(&self, t_end: f64) -> Result<(f64, bool, f64), OdeError> {
        let (t, s) = (self.t, &self.settings);
        let remaining = t_end - t;
        if remaining.is_nan() || remaining <= 0.0 {
            return Err(OdeError::StepSizeTooSmall { t, h: remaining });
        }
        let h = self.h.min(s.h_max).min(remaining);
        let last = h >= remaining * 0.99;
        let h = if last { remaining } else { h };
        let h_min = (s.h_min_rel * t.abs().max(1.0)).max(10.0 * f64::EPSILON * t.abs());
        if h.is_nan() || h <= 0.0 || (h < h_min && !last) {
            return Err(OdeError::StepSizeTooSmall { t, h });
        }
        Ok((h, last, h_min))
    }

    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        h: f64,
        t1: f64,
        last: bool,
        after_reject: bool,
        err: f64,
        y1: [f64; N],
        f1: [f64; N],
    ) -> Hermite<N> {
        let dense = Hermite::new(self.t, h, (&self.y, &self.f), (&y1, &f1));
        let mut h_new = self.control.accepted(h, err, after_reject);
        if last {
            h_new = h_new.max(h);
        }
        self.t = t1;
        self.y = y1;
        self.f = f1;
        self.h = h_new.min(self.settings.h_max);
        self.stats.steps += 1;
        self.jac_age += 1;
        self.jac_fresh = false;
        dense
    }
}

impl<const N: usize> Stepper<N> for Rosenbrock<N> {
    type Dense = Hermite<N>;
    /// The Jacobian at the start (`N` evaluations) and Hairer's starting step for order 3
    /// (one more).
    fn start<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        let mut stats = Stats::default();
        let h = initial_step(ORDER, &settings, t, &y, &f0, rhs, &mut stats)?;
        let jac = jacobian(t, &y, &f0, rhs);
        stats.rhs_evals += N + 1;
        let mut s = Self::with_jacobian(settings, (t, y, f0), h, jac)?;
        s.stats = stats;
        Ok(s)
    }
    #[inline]
    fn step<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<Self::Dense, OdeError> {
        Rosenbrock::step(self, t_end, rhs)
    }
    /// Back to an earlier point; the Jacobian (of a nearby point) is kept as a stale one.
    fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        self.t = t;
        self.y = y;
        self.f = f;
        self.jac_fresh = false;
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

/// The integrator a [`StiffSwitch`] is running.
#[derive(Debug, Clone)]
enum Phase<const N: usize, T: Tableau<N>> {
    /// Dormand–Prince 5(4) (or the explicit pair `T`), watched for stiffness.
    Explicit(Rk<T, N>),
    /// ROS34PW2 after the switch; the work of the explicit part is kept beside it.
    Implicit(Rosenbrock<N>, Stats),
}

/// Dormand–Prince 5(4) that hands over to [`Rosenbrock`] once its steps are limited by
/// stability (the module's documentation gives the test). `T` is the explicit pair:
/// Dormand–Prince 5(4) unless the flight's `solver.method` is `"tsit5"` (Tsitouras 5(4), whose
/// stability interval on the negative real axis, `h|λ| ≈ 3.5`, is as long as DP5's, so the
/// same test applies).
#[derive(Debug, Clone)]
pub struct StiffSwitch<const N: usize, T: Tableau<N> = DormandPrince54> {
    phase: Phase<N, T>,
    /// The last accepted explicit step sizes, newest last.
    recent: [f64; 8],
    /// Accepted explicit steps before which the stability test is not run again.
    next_test: usize,
    /// Evaluations spent on stability tests that did not switch.
    test_evals: usize,
    /// Whether the stability test runs before the first step too (a resumed piece).
    at_once: bool,
}

/// The dense output of a [`StiffSwitch`] step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SwitchDense<const N: usize, T: Tableau<N> = DormandPrince54> {
    /// A Dormand–Prince 5(4) step (or one of the explicit pair `T`).
    Explicit(DenseOutput<T, N>),
    /// A ROS34PW2 step.
    Implicit(Hermite<N>),
}

impl<const N: usize, T: Tableau<N>> Interpolant<N> for SwitchDense<N, T> {
    #[inline]
    fn span(&self) -> (f64, f64) {
        match self {
            Self::Explicit(d) => d.span(),
            Self::Implicit(d) => d.span(),
        }
    }
    #[inline]
    fn at(&self, t: f64) -> [f64; N] {
        match self {
            Self::Explicit(d) => d.at(t),
            Self::Implicit(d) => d.at(t),
        }
    }
    #[inline]
    fn component(&self, t: f64, i: usize) -> f64 {
        match self {
            Self::Explicit(d) => d.component(t, i),
            Self::Implicit(d) => d.component(t, i),
        }
    }
}

impl<const N: usize, T: Tableau<N>> StiffSwitch<N, T> {
    /// Whether the run is on the stiffly stable integrator.
    pub fn switched(&self) -> bool {
        matches!(self.phase, Phase::Implicit(..))
    }

    /// Before an explicit step: when the last eight steps have stopped growing fast (the
    /// newest four at most [`GROWN`] times the four before), or before the first step of a
    /// resumed piece, test `h·ρ(J)`; switch when it reaches
    /// [`STIFF_H_RHO`], else test again eight steps later at the earliest.
    fn maybe_switch<R: Rhs<N>>(&mut self, rhs: &mut R) -> Result<(), OdeError> {
        let Phase::Explicit(dp) = &self.phase else {
            return Ok(());
        };
        let n = dp.stats.steps;
        let r = &self.recent;
        let newest = r[4..].iter().fold(0.0, |a: f64, &b| a.max(b));
        let before = r[..4].iter().fold(0.0, |a: f64, &b| a.max(b));
        let at_once = self.at_once && n == 0;
        if !at_once && (n < self.next_test || n < r.len() || newest > GROWN * before) {
            return Ok(());
        }
        let jac = jacobian(dp.t, &dp.y, &dp.f, rhs);
        let h = dp.proposal().min(dp.settings.h_max);

        if h * spectral_radius(&jac.0) >= STIFF_H_RHO {
            let mut work = dp.stats;
            work.rhs_evals += self.test_evals + N + 1;
            let ros = Rosenbrock::with_jacobian(dp.settings, (dp.t, dp.y, dp.f), h, jac)?;
            self.phase = Phase::Implicit(ros, work);
        } else {
            self.test_evals += N + 1;
            self.next_test = n + r.len();
        }
        Ok(())
    }
}

impl<const N: usize, T: Tableau<N>> StiffSwitch<N, T> {
    /// Dormand–Prince 5(4) watched for stiffness, from a started (or resumed) DP5.
    fn explicit(dp: Rk<T, N>, at_once: bool) -> Self {
        Self {
            phase: Phase::Explicit(dp),
            recent: [0.0; 8],
            next_test: 0,
            test_evals: 0,
            at_once,
        }
    }
}

impl<const N: usize, T: Tableau<N>> Stepper<N> for StiffSwitch<N, T> {
    type Dense = SwitchDense<N, T>;
    /// Starts Dormand–Prince 5(4) (or `T`) exactly as [`Dopri5`](crate::ode::Dopri5)'s
    /// [`Stepper::start`].
    fn start<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        Ok(Self::explicit(
            <Rk<T, N> as Stepper<N>>::start(settings, t, y, f0, rhs)?,
            false,
        ))
    }
    /// Resumes Dormand–Prince 5(4) (or `T`) with the carried step, as
    /// [`Dopri5`](crate::ode::Dopri5)'s [`Stepper::resume`], and tests that step for stiffness before the first step: a piece after a root that
    /// ended a switched descent (a wind-table knot) goes on with [`Rosenbrock`] at once
    /// instead of growing Dormand–Prince's steps to the bound again (`N + 1` evaluations
    /// when it does not switch).
    fn resume<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        h: f64,
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        Ok(Self::explicit(
            <Rk<T, N> as Stepper<N>>::resume(settings, t, y, f0, h, rhs)?,
            true,
        ))
    }
    /// The proposal of the integrator running, carried into the next piece.
    fn proposal(&self) -> Option<f64> {
        Some(match &self.phase {
            Phase::Explicit(dp) => dp.proposal(),
            Phase::Implicit(ros, _) => ros.proposal(),
        })
    }
    fn step<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<Self::Dense, OdeError> {
        self.maybe_switch(rhs)?;
        match &mut self.phase {
            Phase::Explicit(dp) => {
                let d = dp.step(t_end, rhs)?;
                self.recent.rotate_left(1);
                self.recent[7] = d.h;
                Ok(SwitchDense::Explicit(d))
            }
            Phase::Implicit(ros, _) => Ok(SwitchDense::Implicit(ros.step(t_end, rhs)?)),
        }
    }
    fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        match &mut self.phase {
            Phase::Explicit(dp) => dp.rewind(t, y, f),
            Phase::Implicit(ros, _) => Stepper::rewind(ros, t, y, f),
        }
    }
    fn point(&self) -> (f64, [f64; N], [f64; N]) {
        match &self.phase {
            Phase::Explicit(dp) => (dp.t, dp.y, dp.f),
            Phase::Implicit(ros, _) => (ros.t, ros.y, ros.f),
        }
    }
    fn work(&self) -> Stats {
        match &self.phase {
            Phase::Explicit(dp) => Stats {
                rhs_evals: dp.stats.rhs_evals + self.test_evals,
                ..dp.stats
            },
            Phase::Implicit(ros, before) => Stats {
                steps: before.steps + ros.stats.steps,
                rejected: before.rejected + ros.stats.rejected,
                rhs_evals: before.rhs_evals + ros.stats.rhs_evals,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::Dopri5;

    fn osc(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    /// Steps of exactly `h` (tolerance off) from `(0, y0)`, the derivatives refreshed as in a
    /// run (`frozen`: the zero matrix kept throughout instead).
    fn fixed_steps<const N: usize>(
        rhs: &mut impl Rhs<N>,
        y0: [f64; N],
        h: f64,
        t_end: f64,
        frozen: bool,
    ) -> Rosenbrock<N> {
        let settings = Settings {
            rtol: 1e3,
            atol: 1e3,
            h_max: h,
            ..Settings::default()
        };
        let mut f0 = [0.0; N];
        rhs.eval(0.0, &y0, &mut f0);
        let mut s = if frozen {
            let mut s =
                Rosenbrock::with_jacobian(settings, (0.0, y0, f0), h, ([[0.0; N]; N], [0.0; N])).unwrap();
            s.jac_max_age = usize::MAX;
            s
        } else {
            Rosenbrock::start(settings, 0.0, y0, f0, rhs).unwrap()
        };
        s.h = h;
        while s.t < t_end {
            s.step(t_end, rhs).unwrap();
        }
        assert_eq!(s.stats.rejected, 0);
        s
    }

    /// The observed orders `log2(e(h)/e(h/2))` of the oscillator's error at t = 10.
    fn oscillator_orders(h: f64, frozen: bool) -> [f64; 2] {
        let e: Vec<f64> = [h, h / 2.0, h / 4.0]
            .iter()
            .map(|&h| {
                let s = fixed_steps(&mut osc, [0.0, 1.0], h, 10.0, frozen);
                (s.y[0] - 10f64.sin()).abs().max((s.y[1] - 10f64.cos()).abs())
            })
            .collect();
        [(e[0] / e[1]).log2(), (e[1] / e[2]).log2()]
    }

    /// Rosenbrock order conditions with the exact Jacobian (Hairer & Wanner II, table IV.7.1,
    /// `β_ij = α_ij + γ_ij`): order 3 for `b`, order 2 for `b̂`; stiffly accurate
    /// (`b_i = β_4i`, `b_4 = γ`), so `R(∞) = 0` with an A-stable `R`: L-stable.
    #[test]
    fn tableau_satisfies_the_order_conditions() {
        let beta = |i: usize, j: usize| ALPHA[i][j] + GAMMAS[i][j];
        let beta_row: Vec<f64> = (0..4).map(|i| (0..i).map(|j| beta(i, j)).sum()).collect();
        let g = GAMMA;
        for w in [&B, &B_HAT] {
            let sum: f64 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "{sum}");
            let second: f64 = (0..4).map(|i| w[i] * beta_row[i]).sum();
            assert!((second - (0.5 - g)).abs() < 1e-14, "{second}");
        }
        let third_a: f64 = (0..4).map(|i| B[i] * NODES[i] * NODES[i]).sum();
        assert!((third_a - 1.0 / 3.0).abs() < 1e-14, "{third_a}");
        let third_b: f64 = (0..4)
            .map(|i| B[i] * (0..i).map(|j| beta(i, j) * beta_row[j]).sum::<f64>())
            .sum();
        assert!((third_b - (1.0 / 6.0 - g + g * g)).abs() < 1e-14, "{third_b}");
        for i in 0..4 {
            let node: f64 = ALPHA[i].iter().sum();
            assert!((node - NODES[i]).abs() < 1e-15, "node {i}");
        }
        for j in 0..3 {
            assert!((B[j] - beta(3, j)).abs() < 1e-15, "stiffly accurate: b{j}");
        }
        assert_eq!(B[3], GAMMA);
    }

    /// One step of size 1 on `y' = λy`, λ = −1e8: `y1/y0 = R(λ) ≈ R(∞) = 0` (L-stable), where
    /// Dormand–Prince would multiply by ≈ 1e37.
    #[test]
    fn one_huge_step_on_a_stiff_decay_damps_it() {
        let mut rhs = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -1e8 * y[0];
        let s = fixed_steps(&mut rhs, [1.0], 1.0, 1.0, false);
        assert!(s.y[0].abs() < 1e-7, "R(-1e8) = {}", s.y[0]);
    }

    /// Halving the step divides the oscillator's global error by 2³ (order 3).
    #[test]
    fn order_three_on_the_oscillator() {
        let p = oscillator_orders(0.2, false);
        assert!(p.iter().all(|p| (p - 3.0).abs() < 0.3), "observed orders {p:?}");
    }

    /// A W-method: still order 3 with the zero matrix in place of `J` (and of `∂f/∂t`).
    #[test]
    fn order_three_with_any_matrix() {
        let p = oscillator_orders(0.2, true);
        assert!(p.iter().all(|p| (p - 3.0).abs() < 0.3), "observed orders {p:?}");
    }

    /// Prothero–Robinson `y' = λ(y − sin t) + cos t`, `y = sin t`, λ = −1e4. At steps with
    /// `h|λ|` = 1250–5000 the error stays at the tolerance's scale and falls with `h` (the
    /// stiff limit is the index-1 DAE `y = sin t`, on which ROS34PW2 has order 3, Rang &
    /// Angermann 2005). Adaptive at tolerance 1e-6 it needs few steps where Dormand–Prince,
    /// whose real stability interval ends at `h|λ| ≈ 3.3`, needs at least
    /// `10 s · 1e4 / 3.4 ≈ 29 400`.
    #[test]
    fn prothero_robinson_is_stable_at_large_steps() {
        let lambda = -1e4;
        let mut pr = |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = lambda * (y[0] - t.sin()) + t.cos();
        let errs: Vec<f64> = [0.5, 0.25, 0.125]
            .iter()
            .map(|&h| (fixed_steps(&mut pr, [0.0], h, 10.0, false).y[0] - 10f64.sin()).abs())
            .collect();
        assert!(errs[0] < 1e-4, "{errs:?}");
        assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
        let settings = Settings {
            rtol: 1e-6,
            atol: 1e-6,
            ..Settings::default()
        };
        let mut ros = Rosenbrock::start(settings, 0.0, [0.0], [1.0], &mut pr).unwrap();
        let mut dp = <Dopri5<1> as Stepper<1>>::start(settings, 0.0, [0.0], [1.0], &mut pr).unwrap();
        while ros.t < 10.0 {
            ros.step(10.0, &mut pr).unwrap();
        }
        dp.integrate_to(10.0, &mut pr).unwrap();
        assert!((ros.y[0] - 10f64.sin()).abs() < 1e-5, "{}", ros.y[0]);
        assert!(ros.stats.steps < 300, "{:?}", ros.stats);
        assert!(dp.stats.steps > 29_400, "{:?}", dp.stats);
    }

    /// `y' = 3t²` from 0: the method integrates the quadratic exactly (order 3), and the
    /// Hermite cubic through `(0, 0, 0)` and `(1, 1, 3)` is `t³` itself; on the oscillator
    /// the interpolant's interior error falls like `h⁴`, its ends are the step's.
    #[test]
    fn dense_output_against_closed_forms() {
        let mut cube = |t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = 3.0 * t * t;
        let mut s = fixed_steps(&mut cube, [0.0], 1.0, 1.0, false);
        s.rewind(0.0, [0.0], [0.0]);
        let d = s.step(1.0, &mut cube).unwrap();
        for j in 0..=10 {
            let t = f64::from(j) / 10.0;
            assert!((d.component(t, 0) - t.powi(3)).abs() < 1e-15, "t = {t}");
        }
        let mut worst = Vec::new();
        for h in [0.4, 0.2, 0.1] {
            let mut s = fixed_steps(&mut osc, [0.0, 1.0], h, h, false);
            let y1 = s.y;
            s.rewind(0.0, [0.0, 1.0], [1.0, 0.0]);
            let d = s.step(h, &mut osc).unwrap();
            assert_eq!(d.at(0.0), [0.0, 1.0]);
            assert_eq!(d.span(), (0.0, h));
            for i in 0..2 {
                assert!((d.component(h, i) - y1[i]).abs() <= 4.0 * f64::EPSILON);
            }
            let e = (1..10)
                .map(|j| {
                    let t = h * f64::from(j) / 10.0;
                    let y = d.at(t);
                    (y[0] - t.sin()).abs().max((y[1] - t.cos()).abs())
                })
                .fold(0.0, f64::max);
            worst.push(e);
        }
        for w in worst.windows(2) {
            assert!((w[0] / w[1]).log2() > 3.5, "{worst:?}");
        }
    }

    /// The predictive control proposes what the I control does on a first step and when the
    /// error grows like `h³`, and less when it grows faster (the stale-Jacobian steps of the
    /// descent); rejections and failures are the I control's.
    #[test]
    fn the_predictive_control_caps_the_i_control_when_the_error_grows_fast() {
        let i = |h: f64, err: f64| IControl.accepted(h, err, false);
        let mut p = Predictive::initial();
        assert_eq!(p.accepted(1.0, 0.01, false), i(1.0, 0.01));
        let cubic = 0.01 * 1.5f64.powi(3);
        let mut q = p;
        let (a, b) = (q.accepted(1.5, cubic, false), i(1.5, cubic));
        assert!((a - b).abs() <= 1e-12 * b, "{a} vs {b}");
        let fast = p.accepted(1.5, 0.8, false);
        assert!(fast < 0.4 * i(1.5, 0.8), "{fast} vs {}", i(1.5, 0.8));
        assert_eq!(p.rejected(2.0, 3.0), IControl.rejected(2.0, 3.0));
        assert_eq!(p.failed(2.0), IControl.failed(2.0));
    }

    /// `ρ` of matrices whose eigenvalues are known: a real diagonal, a rotation (±2i), a
    /// non-normal triangular block like the flight's velocity damping.
    #[test]
    fn spectral_radius_of_known_matrices() {
        for (m, rho) in [
            ([[-3.0, 0.0], [0.0, 1.0]], 3.0),
            ([[0.0, -2.0], [2.0, 0.0]], 2.0),
            ([[0.0, 1.0], [0.0, -1.3]], 1.3),
            ([[0.0, 0.0], [0.0, 0.0]], 0.0),
        ] {
            let r = spectral_radius(&m);
            assert!((r - rho).abs() <= 0.02 * rho, "{m:?}: {r}");
        }
        assert!(spectral_radius(&[[f64::NAN, 0.0], [0.0, 1.0]]).is_nan());
    }

    /// `y' = −1000 (y − cos t) − sin t`, `y = cos t` from `y(0) = 1`: Dormand–Prince at 1e-6
    /// is held at `h ≈ 3.3/1000`, the switch hands over, and the result is still `cos t`. The
    /// oscillator (`ρ = 1`, accuracy-limited) never switches: its steps are Dormand–Prince's,
    /// bit for bit.
    #[test]
    fn the_switch_hands_over_only_when_stiff() {
        let settings = Settings {
            rtol: 1e-6,
            atol: 1e-6,
            ..Settings::default()
        };
        let mut stiff = |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -1e3 * (y[0] - t.cos()) - t.sin();
        let mut s = <StiffSwitch<1>>::start(settings, 0.0, [1.0], [0.0], &mut stiff).unwrap();
        while s.point().0 < 10.0 {
            s.step(10.0, &mut stiff).unwrap();
        }
        assert!(s.switched());
        assert!((s.point().1[0] - 10f64.cos()).abs() < 1e-5, "{:?}", s.point());
        // Dormand–Prince alone: at least 10 s · 1000 / 3.4 ≈ 2940 steps.
        assert!(s.work().steps < 2940 / 4, "{:?}", s.work());

        let mut a = StiffSwitch::start(settings, 0.0, [0.0, 1.0], [1.0, 0.0], &mut osc).unwrap();
        let mut b =
            <Dopri5<2> as Stepper<2>>::start(settings, 0.0, [0.0, 1.0], [1.0, 0.0], &mut osc).unwrap();
        while b.t < 50.0 {
            let (da, db) = (a.step(50.0, &mut osc).unwrap(), b.step(50.0, &mut osc).unwrap());
            assert_eq!(da, SwitchDense::Explicit(db));
        }
        assert!(!a.switched());
        assert_eq!(a.point(), (b.t, b.y, b.f));
        assert!(a.work().rhs_evals >= b.stats.rhs_evals);
    }

    /// A right-hand side that turns NaN after the start ends in an error, not a panic or a
    /// loop; so does a step limit.
    #[test]
    fn failures_are_errors() {
        let settings = Settings {
            max_rejections: 30,
            ..Settings::default()
        };
        let mut bad =
            |t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = if t == 0.0 { 1.0 } else { f64::NAN };
        let jac = ([[0.0]], [0.0]);
        let mut s = Rosenbrock::with_jacobian(settings, (0.0, [0.0], [1.0]), 0.1, jac).unwrap();
        let e = s.step(1.0, &mut bad).unwrap_err();
        assert!(
            matches!(e, OdeError::TooManyRejections { .. } | OdeError::NonFinite { .. }),
            "{e:?}"
        );
        let limited = Settings {
            max_steps: 3,
            ..Settings::default()
        };
        let mut decay = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -y[0];
        let mut s = Rosenbrock::start(limited, 0.0, [1.0], [-1.0], &mut decay).unwrap();
        let e = (0..10).find_map(|_| s.step(100.0, &mut decay).err()).unwrap();
        assert!(matches!(e, OdeError::StepLimit { limit: 3, .. }), "{e:?}");
        assert!(Rosenbrock::with_jacobian(settings, (0.0, [0.0], [f64::NAN]), 0.1, jac).is_err());
    }
}
