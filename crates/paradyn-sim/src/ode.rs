//! The one embedded Runge–Kutta driver: step, accept or reject, PI / I step-size control and
//! dense output, generic over a [`Tableau`] — Dormand–Prince 5(4) ([`crate::dopri5`], the
//! default) and DOP853 8(5,3) ([`crate::dop853`]).
//!
//! No ODE crate is used because their event location falls short here (events only at step
//! ends, or roots left metres from zero). The flight loop drives [`Rk`] one accepted step at
//! a time (never across a breakpoint) and locates roots by Brent's method
//! ([`crate::roots`]) on each step's continuous extension. The right-hand side is a [`Rhs`]:
//! its [`Rhs::eval_step_end`] is the evaluation at a step's new point, where a caller computes
//! its by-products (loads) once per step; the other stages use the cheaper [`Rhs::eval`].
//!
//! Every loop is bounded: the attempts of one step by [`Settings::max_rejections`]
//! ([`OdeError::TooManyRejections`]), the steps of one integrator by [`Settings::max_steps`]
//! ([`OdeError::StepLimit`]), the step size from below by [`Settings::h_min_rel`]
//! ([`OdeError::StepSizeTooSmall`]); the starting-step heuristic is one probe, no loop.

// Index loops over the state components read like the tableau they implement.
#![allow(clippy::needless_range_loop)]

/// Re-exported from [`crate::dop853`]: the DOP853 integrator and its interpolant.
pub use crate::dop853::{Dense853, Dop853};
/// Re-exported from [`crate::dopri5`]: the Dormand–Prince 5(4) integrator and its interpolant.
pub use crate::dopri5::{Dense5 as Dense, Dopri5};
/// Re-exported from [`crate::roots`], where they live, for existing callers.
pub use crate::roots::{brent, maximize, minimize};

/// Integrator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: f64,
    /// Largest step (s).
    pub h_max: f64,
    /// Smallest step relative to `t` before the step size is deemed to have collapsed.
    pub h_min_rel: f64,
    /// Largest number of rejected attempts within one accepted step.
    pub max_rejections: usize,
    /// Largest number of accepted steps of one integrator (from its start).
    pub max_steps: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-8,
            h_max: f64::INFINITY,
            h_min_rel: 1e-13,
            // Each rejection shrinks the step by at least 10 % (both controllers), so a step
            // collapses to `h_min_rel` long before: from 1e4 s to 1e-13 s takes ≤ 390.
            max_rejections: 1000,
            max_steps: 10_000_000,
        }
    }
}

/// Counters of the work done.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// The integrator failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The step size fell below [`Settings::h_min_rel`] (or what `t + h` resolves).
    #[error("step size collapsed to {h:e} s at t = {t} s")]
    StepSizeTooSmall {
        /// Where (s).
        t: f64,
        /// The step size then (s).
        h: f64,
    },
    /// A stage, the new state or the dense output was not finite, even at the smallest step.
    #[error("the right-hand side is not finite at t = {t} s")]
    NonFinite {
        /// Where (s).
        t: f64,
    },
    /// [`Settings::max_rejections`] attempts of one step were rejected.
    #[error("{rejections} rejected attempts in one step at t = {t} s (last step size {h:e} s)")]
    TooManyRejections {
        /// Where (s).
        t: f64,
        /// The last attempt's step size (s).
        h: f64,
        /// How many attempts were rejected.
        rejections: usize,
    },
    /// [`Settings::max_steps`] accepted steps were taken.
    #[error("the integrator's step limit of {limit} was reached at t = {t} s")]
    StepLimit {
        /// Where (s).
        t: f64,
        /// The limit.
        limit: usize,
    },
}

/// The right-hand side `y' = f(t, y)`. Every closure `FnMut(f64, &[f64; N], &mut [f64; N])`
/// is one (both evaluations the same).
pub trait Rhs<const N: usize> {
    /// `dy = f(t, y)` at a stage.
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]);
    /// `dy = f(t, y)` at the new point of a step, the evaluation that becomes the next step's
    /// first stage. Called once per attempt (Dormand–Prince 5(4), where it is the last stage)
    /// or once per accepted step (DOP853, before its dense-output stages); either way the last
    /// call of it within an accepted step is at the step's end, with the step's new state.
    #[inline]
    fn eval_step_end(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        self.eval(t, y, dy);
    }
    /// The attempt whose [`Rhs::eval_step_end`] call was the last is accepted: called once per
    /// accepted step, after its last `eval_step_end` and before the step returns, never for a
    /// rejected attempt (a caller computes its by-products at the step's end here).
    #[inline]
    fn step_accepted(&mut self) {}
}

impl<const N: usize, F: FnMut(f64, &[f64; N], &mut [f64; N])> Rhs<N> for F {
    #[inline]
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        self(t, y, dy);
    }
}

/// A step-size controller: the next step size from the last one and its error norm.
pub trait StepControl: Copy + std::fmt::Debug {
    /// The controller before the first step.
    fn initial() -> Self;
    /// After an accepted step of size `h` with error `err ≤ 1`; `after_reject`: the step was
    /// retried within this call. The driver then clips the result to `[h, h_max]` on a last
    /// step and to `h_max` otherwise.
    fn accepted(&mut self, h: f64, err: f64, after_reject: bool) -> f64;
    /// After a rejected attempt of size `h` with finite error `err > 1`.
    fn rejected(&self, h: f64, err: f64) -> f64;
    /// After an attempt whose stages, state or dense output were not finite.
    fn failed(&self, h: f64) -> f64;
}

/// An explicit embedded Runge–Kutta pair with a continuous extension, for states of `N`
/// components. Stage `k[0]` is `f(t, y)`; stages `1..STAGES` are evaluated at
/// `t + C[s]·h`, `y + h·Σ_j A[s][j]·k[j]`; row `A[STAGES]` holds the weights `b` of the
/// propagated solution; `k[STAGES]` is `f` at the new point (inside each attempt when
/// `FSAL_IN_ATTEMPT`, else after acceptance); stages `STAGES + 1..` (if any) feed the dense
/// output only. The dense output has rows `r[0] = y`, `r[1] = Δy`, `r[2] = h f0 − Δy`,
/// `r[3] = Δy − h f1 − r[2]`, `r[4 + m] = h·Σ_j D[m][j]·k[j]`, evaluated as
/// `r0 + s(r1 + s'(r2 + s(r3 + s'(r4 + …))))` with `s = (t − t0)/h`, `s' = 1 − s`.
pub trait Tableau<const N: usize>: Copy + std::fmt::Debug + PartialEq {
    /// Order of the propagated solution (the starting-step heuristic's exponent).
    const ORDER: i32;
    /// Stages of the step formula, `k[0]` included.
    const STAGES: usize;
    /// Whether `k[STAGES] = f(t + h, y_new)` is evaluated in every attempt (and enters the
    /// error estimate) rather than after acceptance.
    const FSAL_IN_ATTEMPT: bool;
    /// Nodes, one per stage of `Self::Stages`.
    const C: &'static [f64];
    /// Rows of the Runge–Kutta matrix, row `s` with (at least) `s` entries.
    const A: &'static [&'static [f64]];
    /// Dense-output weights, one row per row `r[4 + m]`.
    const D: &'static [&'static [f64]];
    /// The stage values `k`.
    type Stages: Copy + std::fmt::Debug + AsRef<[[f64; N]]> + AsMut<[[f64; N]]>;
    /// The rows of the dense output.
    type Rows: Copy + std::fmt::Debug + PartialEq + AsRef<[[f64; N]]> + AsMut<[[f64; N]]>;
    /// The step-size controller.
    type Control: StepControl;
    /// Zeroed stages.
    fn stages() -> Self::Stages;
    /// Zeroed dense-output rows.
    fn rows() -> Self::Rows;
    /// The scaled error norm of an attempt of size `h` from `y` to `y_new`. It must take
    /// every stage of the attempt (`k[0..STAGES]`, and `k[STAGES]` if `FSAL_IN_ATTEMPT`) into
    /// a sum that is not finite when the stage is not, zero weights included (as
    /// [`weighted`] does): the stage states and the propagated solution skip zero weights, so
    /// the norm is what rejects an attempt with a stage that is not finite where the solution
    /// weights it by zero.
    fn error(settings: &Settings, h: f64, y: &[f64; N], y_new: &[f64; N], k: &[[f64; N]]) -> f64;
}

/// `S` stages of `N` components on a 16-byte boundary (a [`Tableau::Stages`]): the stage sums
/// then load two components at a time with aligned loads, which x86-64's SSE2 arithmetic
/// takes as memory operands (and [`Rk`], holding them, puts its state on the same boundary).
/// It saves about 0.45 % of a standard flight's instructions and changes no result.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
pub struct AlignedStages<const N: usize, const S: usize>(pub [[f64; N]; S]);

impl<const N: usize, const S: usize> AsRef<[[f64; N]]> for AlignedStages<N, S> {
    #[inline(always)]
    fn as_ref(&self) -> &[[f64; N]] {
        &self.0
    }
}

impl<const N: usize, const S: usize> AsMut<[[f64; N]]> for AlignedStages<N, S> {
    #[inline(always)]
    fn as_mut(&mut self) -> &mut [[f64; N]] {
        &mut self.0
    }
}

/// Dense output of one accepted step: `y(t)` for `t` in `[t0, t0 + h]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseOutput<T: Tableau<N>, const N: usize> {
    /// Start of the step (s).
    pub t0: f64,
    /// Length of the step (s).
    pub h: f64,
    r: T::Rows,
}

impl<T: Tableau<N>, const N: usize> DenseOutput<T, N> {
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
        let r = self.r.as_ref();
        let last = r.len() - 1;
        let mut acc = r[last][i];
        for j in (0..last).rev() {
            let f = if j % 2 == 0 { s } else { s1 };
            acc = r[j][i] + f * acc;
        }
        acc
    }
}

/// The integrator's state between steps.
#[derive(Debug, Clone)]
pub struct Rk<T: Tableau<N>, const N: usize> {
    /// The tolerances and limits it runs with.
    pub settings: Settings,
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: [f64; N],
    /// `f(t, y)` (first-same-as-last).
    pub f: [f64; N],
    /// Proposed next step.
    h: f64,
    control: T::Control,
    /// The stages of the last attempt (a work space: the attempt evaluates them in place
    /// rather than returning them by value).
    k: T::Stages,
    /// Work done since the start.
    pub stats: Stats,
}

/// `out = y + h Σ_j a_j k_j` (the state at which a stage is evaluated; zero weights skipped).
#[inline(always)]
fn stage_state<const N: usize>(y: &[f64; N], h: f64, a: &[f64], k: &[[f64; N]], out: &mut [f64; N]) {
    let acc = combination::<N, true>(a, k);
    for i in 0..N {
        out[i] = y[i] + h * acc[i];
    }
}

/// `out[i] = h Σ_j w_j k_j[i]` over every stage, zero weights included: what a
/// [`Tableau::error`] sums, so that a stage that is not finite makes the norm not finite
/// (`0 · ∞` is NaN) although the solution skips it.
#[inline(always)]
pub(crate) fn weighted<const N: usize>(h: f64, w: &[f64], k: &[[f64; N]], out: &mut [f64; N]) {
    let acc = combination::<N, false>(w, k);
    for i in 0..N {
        out[i] = h * acc[i];
    }
}

/// `Σ_j w_j k_j` component by component, summed in stage order from the first product, and
/// without the products of zero weights if `SKIP_ZEROS` (the weights are the tableau's
/// constants: the tests fold away, and so does the start at `−0`, as `−0 + x` is `x` for every
/// `x`; a start at `+0` would cost an addition per component and turn a first product of `−0`
/// into `+0`). Against a plain sum from `+0` over every weight the result differs at most by
/// the sign of a zero, when the terms are finite.
#[inline(always)]
fn combination<const N: usize, const SKIP_ZEROS: bool>(w: &[f64], k: &[[f64; N]]) -> [f64; N] {
    let mut acc = [-0.0; N];
    for (&wj, kj) in w.iter().zip(k) {
        if wj != 0.0 || !SKIP_ZEROS {
            for i in 0..N {
                acc[i] += wj * kj[i];
            }
        }
    }
    acc
}

/// Whether every value is finite, without a branch per value: `v · 0` is `±0` for a finite
/// `v` and NaN for an infinite or NaN one, and a sum of zeros is zero (the rows are summed
/// component by component, which the compiler does two or four at a time).
#[inline(always)]
fn all_finite<const N: usize>(rows: &[[f64; N]]) -> bool {
    let mut z = [0.0; N];
    for row in rows {
        for i in 0..N {
            z[i] += row[i] * 0.0;
        }
    }
    z.iter().fold(0.0, |a, b| a + b) == 0.0
}

/// `max(a, b)` for the error scale `atol + rtol·max(|y|, |y_new|)`, as one `maxpd`: it differs
/// from [`f64::max`] only when `b` is NaN (it returns NaN, `f64::max` returns `a`), and the
/// drivers reject an attempt whose new state is not finite whatever its error norm.
#[inline(always)]
pub(crate) fn scale_max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `a.min(b)` for a `b` that is not NaN (a NaN `a` gives `b`, as `f64::min` does), as one
/// `minsd`: `f64::min` must also handle a NaN `b`, which costs four more instructions.
#[inline(always)]
fn min_of(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// `a.max(b)` for a `b` that is not NaN (a NaN `a` gives `b`, as `f64::max` does), as one
/// `maxsd`.
#[inline(always)]
fn max_of(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

impl<T: Tableau<N>, const N: usize> Rk<T, N> {
    /// Start at `(t, y)`; evaluates `f` once and picks an initial step.
    pub fn new<R: Rhs<N>>(settings: Settings, t: f64, y: [f64; N], rhs: &mut R) -> Result<Self, OdeError> {
        let mut f0 = [0.0; N];
        rhs.eval(t, &y, &mut f0);
        let mut s = Self::with_derivative(settings, t, y, f0, rhs)?;
        s.stats.rhs_evals += 1;
        Ok(s)
    }

    /// Start at `(t, y)` with `f0 = f(t, y)` already known (the caller evaluated it):
    /// only the starting-step heuristic's one evaluation is spent here.
    pub fn with_derivative<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        let mut s = Self::with_step(settings, t, y, f0, 0.0)?;
        s.h = initial_step(T::ORDER, &s.settings, t, &y, &f0, rhs, &mut s.stats)?;
        Ok(s)
    }

    /// Start at `(t, y)` with `f0 = f(t, y)` and a first step `h` the caller carries (the
    /// last accepted proposal of an earlier integrator, [`Rk::proposal`]): no evaluation.
    pub fn with_step(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        h: f64,
    ) -> Result<Self, OdeError> {
        if f0.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFinite { t });
        }
        Ok(Self {
            settings,
            t,
            y,
            f: f0,
            h,
            control: T::Control::initial(),
            k: T::stages(),
            stats: Stats::default(),
        })
    }

    /// The step size the controller proposes next.
    pub fn proposal(&self) -> f64 {
        self.h
    }

    /// Go back to an earlier accepted point `(t, y)` with `f = f(t, y)` (to redo a step
    /// up to an event found inside it); the step-size proposal is kept.
    pub fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        self.t = t;
        self.y = y;
        self.f = f;
    }

    /// Step until `t_end` (landing on it exactly), at most `settings.max_steps` steps.
    pub fn integrate_to<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<(), OdeError> {
        while self.t < t_end {
            self.step(t_end, rhs)?;
        }
        Ok(())
    }

    /// Take one accepted step, never past `t_end`; the last step lands on `t_end` exactly.
    /// Returns the step's dense output. `self.t`, `self.y`, `self.f` move to the step's end.
    /// Calling it with `t_end <= self.t` is an error (`StepSizeTooSmall`), not a step of
    /// zero length.
    pub fn step<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<DenseOutput<T, N>, OdeError> {
        let Settings {
            h_max,
            h_min_rel,
            max_rejections,
            max_steps,
            ..
        } = self.settings;
        if self.stats.steps >= max_steps {
            return Err(OdeError::StepLimit {
                t: self.t,
                limit: max_steps,
            });
        }
        let mut rejections = 0;
        loop {
            let remaining = t_end - self.t;
            if remaining.is_nan() || remaining <= 0.0 {
                return Err(OdeError::StepSizeTooSmall {
                    t: self.t,
                    h: remaining,
                });
            }
            // `f64::min` of the three, as two `minsd`: `remaining` is not NaN, and a NaN
            // `self.h` or `h_max` is ignored as `f64::min` would.
            let mut h = min_of(h_max, min_of(self.h, remaining));
            // Avoid a sliver of a last step: stretch to the end when within 1 %.
            let last = h >= remaining * 0.99;
            if last {
                h = remaining;
            }
            // Collapse: below `h_min_rel` (relative to |t|, at least 1 s) or below what
            // `t + h` can resolve (Hairer's 0.1 |h| <= |t| · uround).
            let h_min = max_of(
                h_min_rel * self.t.abs().max(1.0),
                10.0 * f64::EPSILON * self.t.abs(),
            );
            if h.is_nan() || h <= 0.0 || (h < h_min && !last) {
                return Err(OdeError::StepSizeTooSmall { t: self.t, h });
            }
            let t1 = if last { t_end } else { self.t + h };
            let (y_new, err) = self.attempt(h, rhs);
            let finite = all_finite(std::slice::from_ref(&y_new)) && err.is_finite();
            if finite && err <= 1.0 {
                if let Some(r) = self.dense(h, t1, &y_new, rhs) {
                    rhs.step_accepted();
                    return Ok(self.accept(h, t1, last, rejections > 0, err, y_new, r));
                }
            }
            self.stats.rejected += 1;
            rejections += 1;
            if rejections >= max_rejections {
                return Err(OdeError::TooManyRejections {
                    t: self.t,
                    h,
                    rejections,
                });
            }
            if finite && err > 1.0 {
                self.h = self.control.rejected(h, err);
                if self.h < h_min {
                    return Err(OdeError::StepSizeTooSmall { t: self.t, h: self.h });
                }
            } else {
                // A non-finite stage, state or dense output: shrink hard.
                self.h = self.control.failed(h);
                if self.h < h_min {
                    return Err(OdeError::NonFinite { t: self.t });
                }
            }
        }
    }

    /// Move to the end of an accepted step and propose the next step size.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn accept(
        &mut self,
        h: f64,
        t1: f64,
        last: bool,
        after_reject: bool,
        err: f64,
        y_new: [f64; N],
        r: T::Rows,
    ) -> DenseOutput<T, N> {
        let t0 = self.t;
        let mut h_new = self.control.accepted(h, err, after_reject);
        if last {
            // Keep the proposal from the error estimate, not the clipped step.
            h_new = max_of(h_new, h);
        }
        self.t = t1;
        self.y = y_new;
        self.f = self.k.as_ref()[T::STAGES];
        self.h = min_of(self.settings.h_max, h_new);
        self.stats.steps += 1;
        DenseOutput { t0, h, r }
    }

    /// One attempt of size `h` from the current point: the propagated state and the scaled
    /// error norm; the stages (`0..STAGES`, and `STAGES` if `FSAL_IN_ATTEMPT`) are left in
    /// `self.k`.
    #[inline(always)]
    fn attempt<R: Rhs<N>>(&mut self, h: f64, rhs: &mut R) -> ([f64; N], f64) {
        let (t, y) = (self.t, &self.y);
        let k = self.k.as_mut();
        k[0] = self.f;
        let mut yt = [0.0; N];
        for s in 1..T::STAGES {
            stage_state(y, h, T::A[s], &k[..s], &mut yt);
            rhs.eval(t + T::C[s] * h, &yt, &mut k[s]);
        }
        let mut y_new = [0.0; N];
        stage_state(y, h, T::A[T::STAGES], &k[..T::STAGES], &mut y_new);
        self.stats.rhs_evals += T::STAGES - 1;
        if T::FSAL_IN_ATTEMPT {
            rhs.eval_step_end(t + T::C[T::STAGES] * h, &y_new, &mut k[T::STAGES]);
            self.stats.rhs_evals += 1;
        }
        let err = T::error(&self.settings, h, y, &y_new, k);
        (y_new, err)
    }

    /// The dense output of an accepted attempt, evaluating `f` at the new point `t1` first
    /// unless the attempt did, then the dense-output stages; `None` if any is not finite.
    #[inline(always)]
    fn dense<R: Rhs<N>>(&mut self, h: f64, t1: f64, y_new: &[f64; N], rhs: &mut R) -> Option<T::Rows> {
        let (t, y) = (self.t, &self.y);
        let k = self.k.as_mut();
        if !T::FSAL_IN_ATTEMPT {
            rhs.eval_step_end(t1, y_new, &mut k[T::STAGES]);
            self.stats.rhs_evals += 1;
            if !all_finite(&k[T::STAGES..=T::STAGES]) {
                return None;
            }
        }
        let mut yt = [0.0; N];
        for s in T::STAGES + 1..k.len() {
            stage_state(y, h, T::A[s], &k[..s], &mut yt);
            rhs.eval(t + T::C[s] * h, &yt, &mut k[s]);
            self.stats.rhs_evals += 1;
        }
        let mut rows = T::rows();
        let r = rows.as_mut();
        for i in 0..N {
            let ydiff = y_new[i] - y[i];
            let bspl = h * k[0][i] - ydiff;
            r[0][i] = y[i];
            r[1][i] = ydiff;
            r[2][i] = bspl;
            r[3][i] = ydiff - h * k[T::STAGES][i] - bspl;
        }
        for (m, dm) in T::D.iter().enumerate() {
            let acc = combination::<N, true>(dm, k);
            for i in 0..N {
                r[4 + m][i] = h * acc[i];
            }
        }
        // Rows 0–2 need no test of their own: the attempt's `y_new` is finite, so `y` (row 0)
        // is, and row 3 is rows 1 and 2 combined by subtractions, which is not finite if
        // either of them is not.
        all_finite(&r[3..]).then_some(rows)
    }
}

/// Powers for the step-size controllers without libm's `log`, `exp` or `pow`: `x^p` as
/// `2^(p log2 x)`, each factor a short polynomial (about 60 instructions for both, where
/// glibc's `log` and `exp` take about 100), deterministic (the same bits on every platform,
/// where libm's results may differ), relative error below 1e-10 (tested) and monotone —
/// non-decreasing — which is what a controller needs of it, exactness not.
///
/// Monotone by construction: every polynomial has positive coefficients and is evaluated by
/// Horner's rule at a non-negative argument, so each rounded operation is non-decreasing in
/// it (`log2`'s odd series by symmetry), and the truncated series fall short, by far more
/// than rounding, at the ends of their ranges, so the pieces join without a step down
/// (tested float by float across every joint).
pub(crate) mod monopow {
    /// `2 / (k ln 2)` for `k = 1, 3, …, 11`: `log2 m = (2/ln 2)·atanh t`, `t = (m−1)/(m+1)`.
    const L: [f64; 6] = [
        2.8853900817779268,
        0.9617966939259756,
        0.5770780163555853,
        0.4121985831111324,
        0.3205988979753252,
        0.2623081892525388,
    ];
    /// `(ln 2)^k / k!` for `k = 0..=7`: the Taylor polynomial of `2^f`.
    const E: [f64; 8] = [
        1.0,
        std::f64::consts::LN_2,
        0.24022650695910072,
        0.05550410866482158,
        0.009618129107628477,
        0.0013333558146428443,
        0.0001540353039338161,
        1.5252733804059841e-05,
    ];
    /// `2^(j/4)`, `j = 0..4`.
    const QUARTERS: [f64; 4] = [
        1.0,
        1.189207115002721,
        std::f64::consts::SQRT_2,
        1.681792830507429,
    ];
    const MANTISSA: u64 = (1 << 52) - 1;
    const ONE: u64 = 1023 << 52;
    /// The largest `|y|` of [`exp2`].
    const Y_MAX: f64 = 64.0;

    /// `log2 x` for a positive normal `x`: `x = 2^e·m` with `m` in `(√½, √2]`, then the
    /// `atanh` series to `t^11` (`|t| ≤ 0.1716`, truncation below 3e-11). Not for NaN; on
    /// `[0, ∞]` outside the normal range it is still monotone and bounded (`[−1023, 1024]`).
    #[inline(always)]
    pub(crate) fn log2(x: f64) -> f64 {
        let bits = x.to_bits();
        let mut e = (bits >> 52) as i64 - 1023;
        let mut m = f64::from_bits((bits & MANTISSA) | ONE);
        if m > std::f64::consts::SQRT_2 {
            m *= 0.5;
            e += 1;
        }
        let t = (m - 1.0) / (m + 1.0);
        let t2 = t * t;
        let p = L[0] + t2 * (L[1] + t2 * (L[2] + t2 * (L[3] + t2 * (L[4] + t2 * L[5]))));
        e as f64 + t * p
    }

    /// `2^y` for `|y| ≤ 64` (saturating at `2^±64` outside; not for NaN): `y = n/4 + f`
    /// with `f` in `[0, 1/4)`, the Taylor polynomial of `2^f` to `f^7` (truncation below
    /// 2e-11), times `2^(n/4)`.
    #[inline(always)]
    pub(crate) fn exp2(y: f64) -> f64 {
        // u = 4y + 256 in [0, 512]: its integer part n is floor(4y) + 256, exactly, and
        // u − n its fraction, exactly (Sterbenz).
        let u = 4.0 * y.clamp(-Y_MAX, Y_MAX) + 4.0 * Y_MAX;
        let n = u as i64;
        let f = (u - n as f64) * 0.25;
        let r = E[0] + f * (E[1] + f * (E[2] + f * (E[3] + f * (E[4] + f * (E[5] + f * (E[6] + f * E[7]))))));
        let scale = f64::from_bits((((n >> 2) + 1023 - 64) as u64) << 52);
        r * QUARTERS[(n & 3) as usize] * scale
    }

    /// `x^p` for a positive normal `x` and `p > 0` (saturating at `2^±64`), as
    /// `2^(p log2 x)`.
    #[inline(always)]
    pub(crate) fn powf(x: f64, p: f64) -> f64 {
        exp2(p * log2(x))
    }
}

/// Hairer's starting-step heuristic (`hinit` of `dopri5`/`dop853`) for a method of order
/// `order`: from `‖y‖`, `‖f‖` and one explicit-Euler probe of `‖y''‖`, the step with
/// `h^order · max(‖f‖, ‖y''‖) = 0.01`, at most 100× the first guess and `h_max`. One probe,
/// no loop. The norms are RMS norms (divided by `N`, as in the book; `dop853.f` uses sums).
pub(crate) fn initial_step<const N: usize, R: Rhs<N>>(
    order: i32,
    settings: &Settings,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    rhs: &mut R,
    stats: &mut Stats,
) -> Result<f64, OdeError> {
    let Settings {
        rtol, atol, h_max, ..
    } = *settings;
    let n = N.max(1) as f64;
    let mut d0 = 0.0;
    let mut d1 = 0.0;
    for i in 0..N {
        let sk = atol + rtol * y[i].abs();
        d0 += (y[i] / sk).powi(2);
        d1 += (f[i] / sk).powi(2);
    }
    d0 = (d0 / n).sqrt();
    d1 = (d1 / n).sqrt();
    let mut h = if d0 < 1e-10 || d1 < 1e-10 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h = h.min(h_max);
    let mut y1 = [0.0; N];
    for i in 0..N {
        y1[i] = y[i] + h * f[i];
    }
    let mut f1 = [0.0; N];
    rhs.eval(t + h, &y1, &mut f1);
    stats.rhs_evals += 1;
    if f1.iter().any(|v| !v.is_finite()) {
        return Err(OdeError::NonFinite { t: t + h });
    }
    let mut d2 = 0.0;
    for i in 0..N {
        let sk = atol + rtol * y[i].abs();
        d2 += ((f1[i] - f[i]) / sk).powi(2);
    }
    d2 = (d2 / n).sqrt() / h;
    let der = d1.max(d2);
    let h1 = if der <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der).powf(1.0 / f64::from(order))
    };
    Ok((100.0 * h).min(h1).min(h_max))
}

/// A one-step integrator with dense output, as the flight loop drives it: start, take one
/// accepted step at a time (never past `t_end`), go back to the start of a step.
/// Implemented by [`Rk`] for every tableau ([`Dopri5`], the default, and [`Dop853`]).
pub trait Stepper<const N: usize>: Sized {
    /// The interpolant of one accepted step.
    type Dense: Interpolant<N>;
    /// Start at `(t, y)` with `f0 = f(t, y)`.
    fn start<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut R,
    ) -> Result<Self, OdeError>;
    /// Start at `(t, y)` with `f0 = f(t, y)` and the first step `h` carried from the last
    /// integrator ([`Stepper::proposal`], across a breakpoint): no starting-step estimate.
    /// A stepper that does not carry steps starts afresh.
    fn resume<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        h: f64,
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        let _ = h;
        Self::start(settings, t, y, f0, rhs)
    }
    /// The step size this stepper would try next, to carry into the next one (`None`: none).
    fn proposal(&self) -> Option<f64> {
        None
    }
    /// One accepted step, never past `t_end`; the last lands on `t_end` exactly. After it the
    /// last [`Rhs::eval_step_end`] call was at the step's end.
    fn step<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<Self::Dense, OdeError>;
    /// Go back to an earlier accepted point `(t, y)` with `f = f(t, y)`.
    fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]);
    /// Current time, state and derivative.
    fn point(&self) -> (f64, [f64; N], [f64; N]);
    /// Work done so far.
    fn work(&self) -> Stats;
}

/// The dense output of one step.
pub trait Interpolant<const N: usize>: Copy {
    /// Start and end of the step.
    fn span(&self) -> (f64, f64);
    /// The interpolated state at `t`.
    fn at(&self, t: f64) -> [f64; N];
    /// One component of it.
    fn component(&self, t: f64, i: usize) -> f64;
}

impl<T: Tableau<N>, const N: usize> Stepper<N> for Rk<T, N> {
    type Dense = DenseOutput<T, N>;
    #[inline]
    fn start<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        Self::with_derivative(settings, t, y, f0, rhs)
    }
    #[inline]
    fn resume<R: Rhs<N>>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        h: f64,
        rhs: &mut R,
    ) -> Result<Self, OdeError> {
        if h.is_finite() && h > 0.0 {
            Self::with_step(settings, t, y, f0, h)
        } else {
            Self::with_derivative(settings, t, y, f0, rhs)
        }
    }
    #[inline]
    fn proposal(&self) -> Option<f64> {
        Some(self.h)
    }
    #[inline]
    fn step<R: Rhs<N>>(&mut self, t_end: f64, rhs: &mut R) -> Result<Self::Dense, OdeError> {
        Rk::step(self, t_end, rhs)
    }
    #[inline]
    fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        Rk::rewind(self, t, y, f);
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

impl<T: Tableau<N>, const N: usize> Interpolant<N> for DenseOutput<T, N> {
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
pub(crate) mod tests {
    use super::*;
    use crate::dop853::DormandPrince853;
    use crate::dopri5::DormandPrince54;
    use crate::roots::brent;
    use crate::tsit5::Tsitouras54;

    /// The oscillator `y'' = −y` from `(0, 1)` integrated adaptively to `t_end` at
    /// `rtol = atol = tol`.
    pub(crate) fn osc_to<T: Tableau<2>>(tol: f64, t_end: f64) -> Rk<T, 2> {
        let settings = Settings {
            rtol: tol,
            atol: tol,
            ..Settings::default()
        };
        let mut rhs = osc;
        let mut s = Rk::<T, 2>::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
        s.integrate_to(t_end, &mut rhs).unwrap();
        assert_eq!(s.t, t_end);
        s
    }

    /// `max |y − (sin t, cos t)|` at the integrator's time.
    pub(crate) fn osc_error<T: Tableau<2>>(s: &Rk<T, 2>) -> f64 {
        (s.y[0] - s.t.sin()).abs().max((s.y[1] - s.t.cos()).abs())
    }

    /// The next float above `x` (`f64::next_up` is newer than the crate's MSRV).
    fn next_up(x: f64) -> f64 {
        if x == 0.0 {
            f64::from_bits(1)
        } else if x > 0.0 {
            f64::from_bits(x.to_bits() + 1)
        } else {
            f64::from_bits(x.to_bits() - 1)
        }
    }

    /// `2^k` exactly, subnormals included.
    fn pow2(k: i32) -> f64 {
        if k >= -1022 {
            f64::from_bits(((k + 1023) as u64) << 52)
        } else {
            f64::from_bits(1 << (k + 1074))
        }
    }

    /// The controllers' powers agree with libm to 1e-10 (relative) over their ranges, and
    /// are exact where they must be (`log2 1 = 0`, `2^0 = 1`, `log2 2^k = k`).
    #[test]
    fn monopow_is_accurate() {
        let mut worst: [f64; 3] = [0.0; 3];
        // Log-spaced points over the normal range, and their neighbours.
        for j in 0..=20_000 {
            let x = 10f64.powf(-307.0 + 615.0 * f64::from(j) / 20_000.0);
            for x in [x, next_up(x)] {
                let (l, exact) = (monopow::log2(x), x.log2());
                worst[0] = worst[0].max((l - exact).abs() / exact.abs().max(1.0));
                // Within the saturation bounds 2^±64 for every exponent.
                if x > 1e-90 && x < 1e90 {
                    for p in [0.17, 0.2, 0.125] {
                        let exact = x.powf(p);
                        worst[2] = worst[2].max((monopow::powf(x, p) - exact).abs() / exact);
                    }
                }
            }
        }
        for j in 0..=20_000 {
            let y = -64.0 + 128.0 * f64::from(j) / 20_000.0 + 1e-3 * f64::from(j % 7);
            let exact = y.min(64.0).exp2();
            worst[1] = worst[1].max((monopow::exp2(y) - exact).abs() / exact);
        }
        assert!(worst.iter().all(|&w| w < 1e-10), "relative errors {worst:?}");
        assert_eq!(monopow::log2(1.0), 0.0);
        assert_eq!(monopow::exp2(0.0), 1.0);
        for k in -1022..1024 {
            assert_eq!(monopow::log2(pow2(k)), f64::from(k), "2^{k}");
        }
        for k in -64..=64 {
            assert_eq!(monopow::exp2(f64::from(k)), pow2(k), "2^{k}");
        }
        assert_eq!(monopow::exp2(1e300), pow2(64));
        assert_eq!(monopow::exp2(-1e300), pow2(-64));
    }

    /// `log2`, `exp2` and `x^p` never step down from one float to the next, checked float by
    /// float across every place where their pieces join (`log2`: the binade ends and the
    /// split at `√2`, down to 0 and up to ∞; `exp2`: every multiple of 1/4 and the
    /// saturation at ±64) and on a grid over the whole range.
    #[test]
    fn monopow_is_monotone() {
        fn run(mut x: f64, n: usize, f: impl Fn(f64) -> f64) {
            let mut last = f(x);
            for _ in 0..n {
                x = next_up(x);
                let v = f(x);
                assert!(v >= last, "f({x:e}) = {v:e} < {last:e}");
                last = v;
            }
        }
        let pow = |x| monopow::powf(x, 0.17);
        // 300 floats below a joint to 300 above.
        let around = |x: f64| next_n(x, -300);
        for k in -1022..1024 {
            let b = pow2(k);
            for start in [b, b * std::f64::consts::SQRT_2] {
                run(around(start), 600, monopow::log2);
                run(around(start), 600, pow);
            }
        }
        run(0.0, 600, monopow::log2);
        run(next_n(f64::INFINITY, -600), 600, monopow::log2);
        for j in -256..=256 {
            run(around(f64::from(j) / 4.0), 600, monopow::exp2);
        }
        let mut last = [f64::NEG_INFINITY; 3];
        for j in 0..=200_000 {
            let x = 10f64.powf(-300.0 + 600.0 * f64::from(j) / 200_000.0);
            let y = -70.0 + 140.0 * f64::from(j) / 200_000.0;
            let v = [monopow::log2(x), monopow::exp2(y), pow(x)];
            for i in 0..3 {
                assert!(v[i] >= last[i], "grid point {j}, function {i}");
            }
            last = v;
        }
    }

    /// `n` floats up from `x` (down for `n < 0`).
    fn next_n(mut x: f64, n: i32) -> f64 {
        for _ in 0..n.unsigned_abs() {
            x = if n > 0 { next_up(x) } else { -next_up(-x) };
        }
        x
    }

    /// Row sums of `A` equal the nodes, nothing on or above the diagonal, and the weights
    /// satisfy the quadrature conditions `b·c^(q−1) = 1/q` up to the order.
    #[test]
    fn tableaux_are_consistent() {
        fn check<T: Tableau<1>>() {
            for s in 1..=T::STAGES {
                let row: f64 = T::A[s].iter().sum();
                assert!((row - T::C[s]).abs() < 1e-14, "row {s}: {row} vs {}", T::C[s]);
                assert!(
                    T::A[s].iter().skip(s).all(|&a| a == 0.0),
                    "row {s} is not explicit"
                );
            }
            for s in T::STAGES + 1..T::C.len() {
                let row: f64 = T::A[s].iter().sum();
                assert!(
                    (row - T::C[s]).abs() < 1e-14,
                    "dense row {s}: {row} vs {}",
                    T::C[s]
                );
            }
            for q in 1..=T::ORDER {
                let b = T::A[T::STAGES];
                let sum: f64 = b.iter().zip(T::C).map(|(b, c)| b * c.powi(q - 1)).sum();
                assert!((sum - 1.0 / f64::from(q)).abs() < 1e-14, "q = {q}: {sum}");
            }
        }
        check::<DormandPrince54>();
        check::<Tsitouras54>();
        check::<DormandPrince853>();
    }

    #[test]
    fn adaptive_meets_tolerance() {
        fn check<T: Tableau<2>>(tols: &[f64]) {
            for &tol in tols {
                // Global error over ~3 periods stays within a small multiple of the tolerance.
                let err = osc_error(&osc_to::<T>(tol, 20.0));
                assert!(err < 50.0 * tol, "tol {tol}: err {err}");
            }
        }
        check::<DormandPrince54>(&[1e-6, 1e-8, 1e-10]);
        check::<Tsitouras54>(&[1e-6, 1e-8, 1e-10]);
        check::<DormandPrince853>(&[1e-6, 1e-8, 1e-10, 1e-12]);
    }

    /// The interpolant's error at interior points shrinks like `h^(q+1)` for a continuous
    /// extension of order `q`; its ends reproduce the step (`y0` exactly, `y1` to rounding).
    #[test]
    fn dense_output_is_of_its_order() {
        fn check<T: Tableau<2>>(hs: &[f64], order: f64) {
            let mut errs = Vec::new();
            for &h in hs {
                let settings = Settings {
                    rtol: 1e3,
                    atol: 1e3,
                    h_max: h,
                    ..Settings::default()
                };
                let mut rhs = osc;
                let mut s = Rk::<T, 2>::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
                let d = s.step(10.0, &mut rhs).unwrap();
                assert_eq!(d.h, h);
                let mut worst: f64 = 0.0;
                for j in 1..10 {
                    let t = d.t0 + d.h * f64::from(j) / 10.0;
                    let y = d.eval(t);
                    worst = worst.max((y[0] - t.sin()).abs()).max((y[1] - t.cos()).abs());
                    assert_eq!([d.eval_component(t, 0), d.eval_component(t, 1)], y);
                }
                errs.push(worst);
            }
            for w in errs.windows(2) {
                let p = (w[0] / w[1]).log2();
                assert!(p > order + 0.5, "dense-output local order {p} ({errs:?})");
            }
            let mut rhs = osc;
            let settings = Settings {
                rtol: 1e-9,
                atol: 1e-9,
                ..Settings::default()
            };
            let mut s = Rk::<T, 2>::new(settings, 0.0, [0.3, 1.0], &mut rhs).unwrap();
            for _ in 0..5 {
                let y0 = s.y;
                let d = s.step(10.0, &mut rhs).unwrap();
                assert_eq!(d.eval(d.t0), y0);
                let y1 = d.eval(d.t1());
                for i in 0..2 {
                    let scale = s.y[i].abs().max(y0[i].abs());
                    assert!(
                        (y1[i] - s.y[i]).abs() <= 2.0 * f64::EPSILON * scale,
                        "{} vs {}",
                        y1[i],
                        s.y[i]
                    );
                }
                assert_eq!(d.t1(), s.t);
            }
        }
        check::<DormandPrince54>(&[0.2, 0.1], 4.0);
        check::<Tsitouras54>(&[0.2, 0.1], 4.0);
        check::<DormandPrince853>(&[0.4, 0.2, 0.1], 7.0);
    }

    #[test]
    fn event_located_on_dense_output() {
        // Vacuum fall from h0 = 100 m: h(t) = h0 − g t²/2, impact at sqrt(2 h0/g).
        fn impact<T: Tableau<2>>() -> f64 {
            let mut rhs = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
                dy[0] = y[1];
                dy[1] = -9.80665;
            };
            let settings = Settings {
                rtol: 1e-10,
                atol: 1e-10,
                ..Settings::default()
            };
            let mut s = Rk::<T, 2>::new(settings, 0.0, [100.0, 0.0], &mut rhs).unwrap();
            for _ in 0..10_000 {
                let h_old = s.y[0];
                let d = s.step(100.0, &mut rhs).unwrap();
                if s.y[0] <= 0.0 {
                    return brent(
                        |t| d.eval_component(t, 0),
                        d.t0,
                        d.t1(),
                        h_old,
                        s.y[0],
                        1e-13,
                        100,
                    );
                }
            }
            f64::NAN
        }
        let exact = (2.0 * 100.0 / 9.80665f64).sqrt();
        for t in [
            impact::<DormandPrince54>(),
            impact::<Tsitouras54>(),
            impact::<DormandPrince853>(),
        ] {
            assert!((t - exact).abs() < 1e-11, "{t} vs {exact}");
        }
    }

    #[test]
    fn collapse_is_an_error() {
        // y' = 1/(1 − t) blows up at t = 1: the step size must collapse with an error, not hang.
        fn check<T: Tableau<1>>() {
            let mut rhs = |t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = 1.0 / (1.0 - t);
            let settings = Settings {
                rtol: 1e-10,
                atol: 1e-10,
                ..Settings::default()
            };
            let mut s = Rk::<T, 1>::new(settings, 0.0, [0.0], &mut rhs).unwrap();
            let e = s.integrate_to(2.0, &mut rhs).unwrap_err();
            assert!(matches!(e, OdeError::StepSizeTooSmall { .. }), "{e:?}");
            assert!(s.t < 1.0);
        }
        check::<DormandPrince54>();
        check::<Tsitouras54>();
        check::<DormandPrince853>();
    }

    #[test]
    fn non_finite_and_misuse_are_errors() {
        fn check<T: Tableau<1>>() {
            let settings = Settings::default();
            // f(y0) not finite.
            let mut bad = |_t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = f64::NAN;
            let e = Rk::<T, 1>::new(settings, 0.0, [1.0], &mut bad).unwrap_err();
            assert!(matches!(e, OdeError::NonFinite { .. }), "{e:?}");
            // y = (1 + t/2)^2 for y' = sqrt(y), y(0) = 1.
            let mut rhs = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0].sqrt();
            let mut s = Rk::<T, 1>::new(settings, 0.0, [1.0], &mut rhs).unwrap();
            s.integrate_to(1.0, &mut rhs).unwrap();
            assert_eq!(s.t, 1.0);
            assert!((s.y[0] - 2.25).abs() < 1e-7, "{}", s.y[0]);
            // Stepping to where we already are, or back.
            for t_end in [1.0, 0.5, f64::NAN] {
                let e = s.step(t_end, &mut rhs).unwrap_err();
                assert!(matches!(e, OdeError::StepSizeTooSmall { .. }), "{e:?}");
            }
        }
        check::<DormandPrince54>();
        check::<Tsitouras54>();
        check::<DormandPrince853>();
    }

    /// A stage that is not finite rejects the attempt whichever stage it is, those the
    /// propagated solution or the dense output weights by zero (skipped in their sums)
    /// included: the first attempt's stage `j` is NaN, the step is retried and the accepted
    /// step is the one from a fresh, finite attempt. The right-hand side maps a state that is
    /// not finite to the exact solution's derivative, so that the NaN reaches neither the
    /// solution nor the error estimate through the later stages (which stay accurate).
    #[test]
    fn a_non_finite_stage_rejects_the_attempt_whatever_its_weight() {
        fn check<T: Tableau<1>>() {
            let settings = Settings {
                rtol: 1e-6,
                atol: 1e-6,
                ..Settings::default()
            };
            let stages = T::stages().as_ref().len();
            for j in 1..stages {
                // Calls 1 and 2 are `f(t0, y0)` and the starting-step probe; the first
                // attempt evaluates stage `s` in call `2 + s` (its dense-output stages last).
                let mut calls = 0;
                let mut rhs = |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| {
                    calls += 1;
                    dy[0] = if calls == 2 + j {
                        f64::NAN
                    } else if y[0].is_finite() {
                        -y[0]
                    } else {
                        -(-t).exp()
                    };
                };
                let mut s = Rk::<T, 1>::new(settings, 0.0, [1.0], &mut rhs).unwrap();
                let d = s.step(1.0, &mut rhs).unwrap();
                assert_eq!(s.stats.rejected, 1, "stage {j} of {stages}");
                assert!(s.y[0].is_finite() && d.eval(0.5 * (d.t0 + d.t1()))[0].is_finite());
                assert!((s.y[0] - (-s.t).exp()).abs() < 1e-6, "stage {j}: {}", s.y[0]);
            }
        }
        check::<DormandPrince54>();
        check::<Tsitouras54>();
        check::<DormandPrince853>();
    }

    pub(crate) fn decay(_t: f64, y: &[f64; 1], dy: &mut [f64; 1]) {
        dy[0] = -y[0];
    }

    pub(crate) fn osc(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    /// Steps of exactly `h` (the tolerance is off): `max |y(t_end) − exact|`.
    fn fixed_step_error<T: Tableau<N>, const N: usize>(
        rhs: fn(f64, &[f64; N], &mut [f64; N]),
        y0: [f64; N],
        exact: [f64; N],
        h: f64,
        t_end: f64,
    ) -> f64 {
        let settings = Settings {
            rtol: 1e3,
            atol: 1e3,
            h_max: h,
            ..Settings::default()
        };
        let mut rhs = rhs;
        let mut s = Rk::<T, N>::new(settings, 0.0, y0, &mut rhs).unwrap();
        s.integrate_to(t_end, &mut rhs).unwrap();
        assert_eq!(s.stats.rejected, 0);
        (0..N).map(|i| (s.y[i] - exact[i]).abs()).fold(0.0, f64::max)
    }

    /// The observed orders `log2(e(h)/e(h/2))` of two halvings from `h`.
    pub(crate) fn observed_orders<T: Tableau<N>, const N: usize>(
        rhs: fn(f64, &[f64; N], &mut [f64; N]),
        y0: [f64; N],
        exact: [f64; N],
        h: f64,
    ) -> [f64; 2] {
        let e: Vec<f64> = [h, h / 2.0, h / 4.0]
            .iter()
            .map(|&h| fixed_step_error::<T, N>(rhs, y0, exact, h, 10.0))
            .collect();
        [(e[0] / e[1]).log2(), (e[1] / e[2]).log2()]
    }

    /// Both tableaux solve `y' = −y` (exact `e^−t`) and `y'' = −y` (exact `(sin t, cos t)`)
    /// to their order: halving the step divides the global error by `2^ORDER`.
    #[test]
    fn each_tableau_solves_decay_and_oscillator_to_its_order() {
        let t = 10.0f64;
        let decay_exact = [(-t).exp()];
        let osc_exact = [t.sin(), t.cos()];
        let p5 = observed_orders::<DormandPrince54, 1>(decay, [1.0], decay_exact, 0.2);
        let q5 = observed_orders::<DormandPrince54, 2>(osc, [0.0, 1.0], osc_exact, 0.2);
        let p8 = observed_orders::<DormandPrince853, 1>(decay, [1.0], decay_exact, 1.0);
        let q8 = observed_orders::<DormandPrince853, 2>(osc, [0.0, 1.0], osc_exact, 0.8);
        for (what, p, order) in [
            ("dp5 decay", p5, 5.0),
            ("dp5 osc", q5, 5.0),
            ("dop853 decay", p8, 8.0),
            ("dop853 osc", q8, 8.0),
        ] {
            assert!((p[1] - order).abs() < 0.5, "{what}: observed orders {p:?}");
            assert!((p[0] - order).abs() < 1.0, "{what}: observed orders {p:?}");
        }
    }

    /// Halving the tolerance roughly halves the global error (the step-size control keeps the
    /// local error per step at the tolerance: error ∝ tol for both pairs).
    #[test]
    fn halving_the_tolerance_halves_the_error() {
        fn err_at<T: Tableau<2>>(tol: f64) -> f64 {
            osc_error(&osc_to::<T>(tol, 20.0))
        }
        for (what, e) in [
            (
                "dp5",
                [
                    err_at::<DormandPrince54>(1e-8),
                    err_at::<DormandPrince54>(5e-9),
                    err_at::<DormandPrince54>(2.5e-9),
                ],
            ),
            (
                "dop853",
                [
                    err_at::<DormandPrince853>(1e-8),
                    err_at::<DormandPrince853>(5e-9),
                    err_at::<DormandPrince853>(2.5e-9),
                ],
            ),
        ] {
            let ratio = (e[0] / e[2]).sqrt();
            assert!(
                (1.4..3.0).contains(&ratio),
                "{what}: errors {e:?}, ratio per halving {ratio}"
            );
        }
    }

    /// A right-hand side that is not finite anywhere after the start rejects every attempt:
    /// with no step-size floor (`h_min_rel = 0` at `t = 0`) it ends in `TooManyRejections`.
    fn rejected_forever<T: Tableau<1>>() {
        let settings = Settings {
            h_min_rel: 0.0,
            max_rejections: 50,
            ..Settings::default()
        };
        let mut rhs =
            |t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = if t == 0.0 { 1.0 } else { f64::NAN };
        let mut s = Rk::<T, 1>::with_step(settings, 0.0, [0.0], [1.0], 1.0).unwrap();
        let e = s.step(1.0, &mut rhs).unwrap_err();
        assert!(
            matches!(e, OdeError::TooManyRejections { rejections: 50, .. }),
            "{e:?}"
        );
        assert_eq!((s.stats.steps, s.stats.rejected), (0, 50));
        // A finite right-hand side whose error estimate is enormous at every step size
        // (stages alternate ±1e300) takes the other branch, the error-driven shrink.
        let mut calls = 0u64;
        let mut wild = |_t: f64, _y: &[f64; 1], dy: &mut [f64; 1]| {
            calls += 1;
            dy[0] = if calls % 2 == 0 { 1e300 } else { -1e300 };
        };
        let mut s = Rk::<T, 1>::with_step(settings, 0.0, [0.0], [0.0], 1.0).unwrap();
        let e = s.step(1.0, &mut wild).unwrap_err();
        assert!(
            matches!(e, OdeError::TooManyRejections { rejections: 50, .. }),
            "{e:?}"
        );
    }

    #[test]
    fn endless_rejections_end_in_an_error() {
        rejected_forever::<DormandPrince54>();
        rejected_forever::<Tsitouras54>();
        rejected_forever::<DormandPrince853>();
    }

    #[test]
    fn the_step_count_is_bounded() {
        fn limited<T: Tableau<1>>() {
            let settings = Settings {
                rtol: 1e3,
                atol: 1e3,
                h_max: 0.1,
                max_steps: 5,
                ..Settings::default()
            };
            let mut rhs = decay;
            let mut s = Rk::<T, 1>::with_step(settings, 0.0, [1.0], [-1.0], 0.1).unwrap();
            let e = s.integrate_to(100.0, &mut rhs).unwrap_err();
            assert!(matches!(e, OdeError::StepLimit { limit: 5, .. }), "{e:?}");
            assert_eq!(s.stats.steps, 5);
            assert!((s.t - 0.5).abs() < 1e-12, "{}", s.t);
        }
        limited::<DormandPrince54>();
        limited::<Tsitouras54>();
        limited::<DormandPrince853>();
    }

    /// Records where `eval_step_end` was last called, and where it was when a step was
    /// accepted.
    struct Recorder {
        last_end: (f64, [f64; 2]),
        end_calls: usize,
        accepted_at: Vec<(f64, [f64; 2])>,
    }

    impl Rhs<2> for Recorder {
        fn eval(&mut self, t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
            osc(t, y, dy);
        }
        fn eval_step_end(&mut self, t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
            self.last_end = (t, *y);
            self.end_calls += 1;
            osc(t, y, dy);
        }
        fn step_accepted(&mut self) {
            self.accepted_at.push(self.last_end);
        }
    }

    /// After every accepted step the last `eval_step_end` was at the step's end; it is called
    /// once per attempt by Dormand–Prince 5(4), once per accepted step by DOP853.
    #[test]
    fn eval_step_end_is_the_last_call_at_the_new_point() {
        fn check<T: Tableau<2>>(per_attempt: bool) {
            let settings = Settings {
                rtol: 1e-9,
                atol: 1e-9,
                ..Settings::default()
            };
            let mut rhs = Recorder {
                last_end: (f64::NAN, [0.0; 2]),
                end_calls: 0,
                accepted_at: Vec::new(),
            };
            // A first step of 5 s (a fifth of a period of the oscillator at 1e-9) is rejected.
            let mut s = Rk::<T, 2>::with_step(settings, 0.0, [0.0, 1.0], [1.0, 0.0], 5.0).unwrap();
            for _ in 0..1000 {
                if s.t >= 10.0 {
                    break;
                }
                s.step(10.0, &mut rhs).unwrap();
                let (t, y) = rhs.last_end;
                assert!((t - s.t).abs() <= 4.0 * f64::EPSILON * s.t, "{t} vs {}", s.t);
                assert_eq!(y, s.y);
                // `step_accepted` came once, after the step's last `eval_step_end`.
                assert_eq!(rhs.accepted_at.len(), s.stats.steps);
                assert_eq!(rhs.accepted_at.last(), Some(&rhs.last_end));
            }
            assert_eq!(s.t, 10.0);
            assert!(s.stats.rejected > 0, "the first step is rejected");
            let expected = if per_attempt {
                s.stats.steps + s.stats.rejected
            } else {
                s.stats.steps
            };
            assert_eq!(rhs.end_calls, expected);
        }
        check::<DormandPrince54>(true);
        check::<Tsitouras54>(true);
        check::<DormandPrince853>(false);
    }

    /// A caller that carries the last proposal into a new integrator skips the starting-step
    /// heuristic; DOP853's control has no memory, so its steps are those of one integrator.
    #[test]
    fn a_carried_step_size_continues_the_same_steps() {
        let settings = Settings {
            rtol: 1e-9,
            atol: 1e-9,
            ..Settings::default()
        };
        let mut rhs = osc;
        let mut one = Rk::<DormandPrince853, 2>::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
        for _ in 0..3 {
            one.step(10.0, &mut rhs).unwrap();
        }
        let mut two =
            Rk::<DormandPrince853, 2>::with_step(settings, one.t, one.y, one.f, one.proposal()).unwrap();
        assert_eq!(two.stats.rhs_evals, 0);
        for _ in 0..5 {
            let a = one.step(10.0, &mut rhs).unwrap();
            let b = two.step(10.0, &mut rhs).unwrap();
            assert_eq!(a, b);
            assert_eq!((one.t, one.y), (two.t, two.y));
        }
        assert!(Rk::<DormandPrince54, 2>::with_step(settings, 0.0, [0.0; 2], [f64::NAN, 0.0], 0.1).is_err());
    }
}
