//! Dormand–Prince 5(4) with dense output, PI step-size control and Brent root finding.
//!
//! No ODE crate is used because their event location falls short here (events only at step
//! ends, or roots left metres from zero). This module is the whole integrator: an explicit
//! embedded Runge–Kutta pair (Dormand & Prince 1980, the coefficients of Hairer's `dopri5`),
//! its 4th-order continuous extension, and Brent's method on that interpolant. The flight
//! loop drives it one accepted step at a time and never lets a step cross a breakpoint.

// Index loops over the state components read like the tableau they implement.
#![allow(clippy::needless_range_loop)]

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
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-8,
            h_max: f64::INFINITY,
            h_min_rel: 1e-13,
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
    #[error("step size collapsed to {h:e} s at t = {t} s")]
    StepSizeTooSmall { t: f64, h: f64 },
    #[error("the right-hand side is not finite at t = {t} s")]
    NonFinite { t: f64 },
}

// Dormand–Prince 5(4) tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients: 5th-order weights minus 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension (Hairer, Nørsett & Wanner, `dopri5` CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dense output of one accepted step: `y(t)` for `t` in `[t0, t0 + h]` to 4th order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dense<const N: usize> {
    pub t0: f64,
    pub h: f64,
    r: [[f64; N]; 5],
}

impl<const N: usize> Dense<N> {
    /// End of the step.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// The interpolated state at `t` (extrapolates outside the step).
    #[inline]
    pub fn eval(&self, t: f64) -> [f64; N] {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let mut y = [0.0; N];
        for (i, yi) in y.iter_mut().enumerate() {
            let r = &self.r;
            *yi = r[0][i] + s * (r[1][i] + s1 * (r[2][i] + s * (r[3][i] + s1 * r[4][i])));
        }
        y
    }

    /// One component of the interpolated state.
    #[inline]
    pub fn eval_component(&self, t: f64, i: usize) -> f64 {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let r = &self.r;
        r[0][i] + s * (r[1][i] + s1 * (r[2][i] + s * (r[3][i] + s1 * r[4][i])))
    }
}

/// The integrator's state between steps.
#[derive(Debug, Clone)]
pub struct Dopri5<const N: usize> {
    pub settings: Settings,
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: [f64; N],
    /// `f(t, y)` (first-same-as-last).
    pub f: [f64; N],
    /// Proposed next step.
    h: f64,
    /// `ln(err_old)` of the previous accepted step (PI control).
    ln_err_old: f64,
    pub stats: Stats,
}

impl<const N: usize> Dopri5<N> {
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
            ln_err_old: 1e-4f64.ln(),
            stats: Stats::default(),
        };
        s.h = initial_step(5, &s.settings, t, &y, &f0, rhs, &mut s.stats)?;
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
    pub fn step<F>(&mut self, t_end: f64, rhs: &mut F) -> Result<Dense<N>, OdeError>
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N]),
    {
        self.step_marked(t_end, &mut |t, y: &[f64; N], dy: &mut [f64; N], _| rhs(t, y, dy))
    }

    /// [`Dopri5::step`] with a right-hand side told which call is at the new point: the
    /// last argument is `true` for the first-same-as-last stage `f(t + h, y_new)`, so that a
    /// caller can compute its by-products there (the last such call of an accepted step is
    /// at the step's end).
    pub fn step_marked<F>(&mut self, t_end: f64, rhs: &mut F) -> Result<Dense<N>, OdeError>
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N], bool),
    {
        const SAFETY: f64 = 0.9;
        const FAC_MIN: f64 = 0.2;
        const FAC_MAX: f64 = 10.0;
        const BETA: f64 = 0.04; // PI control (Hairer: 0.04 for dopri5)
        const EXPO: f64 = 0.2 - BETA * 0.75;
        let Settings { h_max, h_min_rel, .. } = self.settings;
        let mut reject = false;
        if t_end <= self.t {
            // Nothing to integrate: a zero-length step would divide by zero in the interpolant.
            return Err(OdeError::StepSizeTooSmall {
                t: self.t,
                h: t_end - self.t,
            });
        }
        loop {
            let remaining = t_end - self.t;
            let mut h = self.h.min(h_max).min(remaining);
            // Avoid a sliver of a last step: stretch to the end when within 1 %.
            let last = h >= remaining * 0.99;
            if last {
                h = remaining;
            }
            let h_min = h_min_rel * self.t.abs().max(1.0);
            if h < h_min && !last {
                return Err(OdeError::StepSizeTooSmall { t: self.t, h });
            }
            let (y_new, k, err) = self.try_step(h, rhs);
            self.stats.rhs_evals += 6;
            let finite = y_new.iter().all(|v| v.is_finite()) && err.is_finite();
            if !finite {
                // Treat as a failed step: shrink hard.
                self.stats.rejected += 1;
                self.h = h * FAC_MIN;
                reject = true;
                if self.h < h_min {
                    return Err(OdeError::NonFinite { t: self.t });
                }
                continue;
            }
            if err <= 1.0 {
                // fac = err^EXPO / err_old^BETA, in logarithms: one ln and one exp per step.
                let ln_err = err.max(1e-300).ln();
                let mut fac = (EXPO * ln_err - BETA * self.ln_err_old).exp();
                fac = (SAFETY / fac.max(1e-12)).clamp(FAC_MIN, FAC_MAX);
                if reject {
                    fac = fac.min(1.0);
                }
                self.ln_err_old = ln_err.max(1e-4f64.ln());
                let t0 = self.t;
                let mut r = [[0.0; N]; 5];
                for i in 0..N {
                    let dy = y_new[i] - self.y[i];
                    let bspl = h * k[0][i] - dy;
                    r[0][i] = self.y[i];
                    r[1][i] = dy;
                    r[2][i] = bspl;
                    r[3][i] = dy - h * k[6][i] - bspl;
                    r[4][i] = h
                        * (D1 * k[0][i]
                            + D3 * k[2][i]
                            + D4 * k[3][i]
                            + D5 * k[4][i]
                            + D6 * k[5][i]
                            + D7 * k[6][i]);
                }
                self.t = if last { t_end } else { t0 + h };
                self.y = y_new;
                self.f = k[6];
                self.h = h * fac;
                if last {
                    // Keep the proposal from the error estimate, not the clipped step.
                    self.h = self.h.max(h);
                }
                self.stats.steps += 1;
                return Ok(Dense { t0, h, r });
            }
            self.stats.rejected += 1;
            let fac = (SAFETY / err.powf(EXPO)).clamp(FAC_MIN, 1.0);
            self.h = h * fac;
            reject = true;
            if self.h < h_min {
                return Err(OdeError::StepSizeTooSmall { t: self.t, h: self.h });
            }
        }
    }

    /// One Dormand–Prince step of size `h` from the current point: new state, the seven
    /// stages (stage 7 is `f` at the new point) and the scaled RMS error norm.
    #[allow(clippy::needless_range_loop)]
    fn try_step<F>(&self, h: f64, rhs: &mut F) -> ([f64; N], [[f64; N]; 7], f64)
    where
        F: FnMut(f64, &[f64; N], &mut [f64; N], bool),
    {
        let t = self.t;
        let y = &self.y;
        let mut k = [[0.0; N]; 7];
        k[0] = self.f;
        let mut yt = [0.0; N];
        for i in 0..N {
            yt[i] = y[i] + h * A21 * k[0][i];
        }
        rhs(t + C2 * h, &yt, &mut k[1], false);
        for i in 0..N {
            yt[i] = y[i] + h * (A31 * k[0][i] + A32 * k[1][i]);
        }
        rhs(t + C3 * h, &yt, &mut k[2], false);
        for i in 0..N {
            yt[i] = y[i] + h * (A41 * k[0][i] + A42 * k[1][i] + A43 * k[2][i]);
        }
        rhs(t + C4 * h, &yt, &mut k[3], false);
        for i in 0..N {
            yt[i] = y[i] + h * (A51 * k[0][i] + A52 * k[1][i] + A53 * k[2][i] + A54 * k[3][i]);
        }
        rhs(t + C5 * h, &yt, &mut k[4], false);
        for i in 0..N {
            yt[i] =
                y[i] + h * (A61 * k[0][i] + A62 * k[1][i] + A63 * k[2][i] + A64 * k[3][i] + A65 * k[4][i]);
        }
        rhs(t + h, &yt, &mut k[5], false);
        let mut y_new = [0.0; N];
        for i in 0..N {
            y_new[i] =
                y[i] + h * (A71 * k[0][i] + A73 * k[2][i] + A74 * k[3][i] + A75 * k[4][i] + A76 * k[5][i]);
        }
        rhs(t + h, &y_new, &mut k[6], true);
        let Settings { rtol, atol, .. } = self.settings;
        let mut err = 0.0;
        for i in 0..N {
            let e =
                h * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i] + E6 * k[5][i] + E7 * k[6][i]);
            let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
            err += (e / sk) * (e / sk);
        }
        (y_new, k, (err / N as f64).sqrt())
    }
}

/// Hairer's starting-step heuristic (`hinit` of `dopri5`/`dop853`) for a method of order
/// `order`: from `‖y‖`, `‖f‖` and one explicit-Euler probe of `‖y''‖`, the step with
/// `h^order · max(‖f‖, ‖y''‖) = 0.01`, at most 100× the first guess and `h_max`.
pub(crate) fn initial_step<const N: usize, F>(
    order: i32,
    settings: &Settings,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    rhs: &mut F,
    stats: &mut Stats,
) -> Result<f64, OdeError>
where
    F: FnMut(f64, &[f64; N], &mut [f64; N]),
{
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
    rhs(t + h, &y1, &mut f1);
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
/// Implemented by [`Dopri5`] (the default) and [`crate::dop853::Dop853`].
pub trait Stepper<const N: usize>: Sized {
    /// The interpolant of one accepted step.
    type Dense: Interpolant<N>;
    /// Start at `(t, y)` with `f0 = f(t, y)`.
    fn start<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        settings: Settings,
        t: f64,
        y: [f64; N],
        f0: [f64; N],
        rhs: &mut F,
    ) -> Result<Self, OdeError>;
    /// One accepted step, never past `t_end`; the last lands on `t_end` exactly.
    fn step<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        &mut self,
        t_end: f64,
        rhs: &mut F,
    ) -> Result<Self::Dense, OdeError>;
    /// [`Stepper::step`] with the right-hand side told (last argument `true`) which call is
    /// at the new point; after an accepted step the last such call was at the step's end.
    fn step_marked<F: FnMut(f64, &[f64; N], &mut [f64; N], bool)>(
        &mut self,
        t_end: f64,
        rhs: &mut F,
    ) -> Result<Self::Dense, OdeError>;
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

impl<const N: usize> Stepper<N> for Dopri5<N> {
    type Dense = Dense<N>;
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
    ) -> Result<Dense<N>, OdeError> {
        Dopri5::step(self, t_end, rhs)
    }
    #[inline]
    fn step_marked<F: FnMut(f64, &[f64; N], &mut [f64; N], bool)>(
        &mut self,
        t_end: f64,
        rhs: &mut F,
    ) -> Result<Dense<N>, OdeError> {
        Dopri5::step_marked(self, t_end, rhs)
    }
    #[inline]
    fn rewind(&mut self, t: f64, y: [f64; N], f: [f64; N]) {
        Dopri5::rewind(self, t, y, f);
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

impl<const N: usize> Interpolant<N> for Dense<N> {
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

/// Brent's method for a root of `g` in `[a, b]` where `g(a)` and `g(b)` differ in sign
/// (or one is zero). Stops when the bracket is below `tol` or after `max_iter` iterations.
pub fn brent<G: FnMut(f64) -> f64>(
    mut g: G,
    mut a: f64,
    mut b: f64,
    ga: f64,
    gb: f64,
    tol: f64,
    max_iter: usize,
) -> f64 {
    let (mut fa, mut fb) = (ga, gb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..max_iter {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = g(b);
    }
    b
}

/// Brent's method (golden section with parabolic steps, Brent's `fmin`) for the minimum of
/// `g` on `[a, b]`. It starts from `start = (x0, g(x0))` if given (a point inside the bracket
/// that is already known), else from the golden point. The abscissa tolerance is
/// `tol + 1e-12·|x|`. Returns `(x, g(x))`, or `None` if `max_iter` iterations did not converge.
pub fn minimize<G: FnMut(f64) -> f64>(
    mut g: G,
    mut a: f64,
    mut b: f64,
    start: Option<(f64, f64)>,
    tol: f64,
    max_iter: usize,
) -> Option<(f64, f64)> {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    let (mut x, mut fx) = match start {
        Some(p) => p,
        None => {
            let x = a + CGOLD * (b - a);
            (x, g(x))
        }
    };
    let (mut w, mut v) = (x, x);
    let (mut fw, mut fv) = (fx, fx);
    let mut d: f64 = 0.0;
    let mut e: f64 = 0.0;
    for _ in 0..max_iter {
        let xm = 0.5 * (a + b);
        let tol1 = tol + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            return Some((x, fx));
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = g(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, w, x) = (w, x, u);
            (fv, fw, fx) = (fw, fx, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, w) = (w, u);
                (fv, fw) = (fw, fu);
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    None
}

/// The maximum of `g` on `[a, b]` by [`minimize`] on `−g`; returns `(t, g(t))`. Where the
/// iterations run out (not seen: a smooth peak takes a few tens) the best point so far is
/// returned, a lower bound of the supremum.
pub fn maximize<G: FnMut(f64) -> f64>(mut g: G, a: f64, b: f64, tol: f64, max_iter: usize) -> (f64, f64) {
    let mut best = (a, f64::NEG_INFINITY);
    let mut f = |x: f64| {
        let v = g(x);
        if v > best.1 {
            best = (x, v);
        }
        -v
    };
    match minimize(&mut f, a, b, None, tol, max_iter) {
        Some((x, fx)) => (x, -fx),
        None => best,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator y'' = −y: exact solution (sin t, cos t).
    fn osc(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    /// Integrate the oscillator to `t_end` with fixed steps `h` (tolerance effectively off).
    fn fixed_step_error(h: f64, t_end: f64) -> f64 {
        let settings = Settings {
            rtol: 1e3,
            atol: 1e3,
            h_max: h,
            h_min_rel: 1e-14,
        };
        let mut rhs = osc;
        let mut s = Dopri5::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
        while s.t < t_end {
            s.step(t_end, &mut rhs).unwrap();
        }
        ((s.y[0] - t_end.sin()).powi(2) + (s.y[1] - t_end.cos()).powi(2)).sqrt()
    }

    #[test]
    fn order_of_convergence_is_five() {
        // Halving the step divides the global error by 2^5 = 32 for a 5th-order method.
        let e1 = fixed_step_error(0.2, 10.0);
        let e2 = fixed_step_error(0.1, 10.0);
        let e3 = fixed_step_error(0.05, 10.0);
        let p1 = (e1 / e2).log2();
        let p2 = (e2 / e3).log2();
        assert!((p1 - 5.0).abs() < 0.3, "observed order {p1}");
        assert!((p2 - 5.0).abs() < 0.3, "observed order {p2}");
    }

    #[test]
    fn adaptive_meets_tolerance() {
        for &tol in &[1e-6, 1e-8, 1e-10] {
            let settings = Settings {
                rtol: tol,
                atol: tol,
                ..Settings::default()
            };
            let mut rhs = osc;
            let mut s = Dopri5::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
            let t_end = 20.0;
            while s.t < t_end {
                s.step(t_end, &mut rhs).unwrap();
            }
            assert_eq!(s.t, t_end);
            let err = (s.y[0] - t_end.sin()).abs().max((s.y[1] - t_end.cos()).abs());
            // Global error over ~3 periods stays within a small multiple of the local tolerance.
            assert!(err < 50.0 * tol, "tol {tol}: err {err}");
        }
    }

    #[test]
    fn dense_output_is_fourth_order() {
        // Error of the interpolant at interior points shrinks like h^5 (local order 5).
        let mut errs = Vec::new();
        for &h in &[0.2, 0.1] {
            let settings = Settings {
                rtol: 1e3,
                atol: 1e3,
                h_max: h,
                h_min_rel: 1e-14,
            };
            let mut rhs = osc;
            let mut s = Dopri5::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
            let d = s.step(10.0, &mut rhs).unwrap();
            let mut worst: f64 = 0.0;
            for j in 1..10 {
                let t = d.t0 + d.h * f64::from(j) / 10.0;
                let y = d.eval(t);
                worst = worst.max((y[0] - t.sin()).abs()).max((y[1] - t.cos()).abs());
                assert_eq!(d.eval_component(t, 0), y[0]);
            }
            errs.push(worst);
        }
        let p = (errs[0] / errs[1]).log2();
        assert!(p > 4.5, "dense-output local order {p}");
        // Ends reproduce the step exactly.
        let settings = Settings {
            rtol: 1e-9,
            atol: 1e-9,
            ..Settings::default()
        };
        let mut rhs = osc;
        let mut s = Dopri5::new(settings, 0.0, [0.0, 1.0], &mut rhs).unwrap();
        let y0 = s.y;
        let d = s.step(10.0, &mut rhs).unwrap();
        assert_eq!(d.eval(d.t0), y0);
        let y1 = d.eval(d.t1());
        assert!((y1[0] - s.y[0]).abs() < 1e-15 && (y1[1] - s.y[1]).abs() < 1e-15);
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
        let mut s = Dopri5::new(settings, 0.0, [100.0, 0.0], &mut rhs).unwrap();
        let t_impact;
        loop {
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
    fn brent_root_and_maximize() {
        let r = brent(|x| x * x - 2.0, 0.0, 2.0, -2.0, 2.0, 1e-14, 100);
        assert!((r - 2f64.sqrt()).abs() < 1e-13);
        let mut calls = 0;
        let (x, v) = maximize(
            |x| {
                calls += 1;
                -(x - 0.3).powi(2) + 1.0
            },
            0.0,
            1.0,
            1e-10,
            200,
        );
        assert!((x - 0.3).abs() < 1e-8 && (v - 1.0).abs() < 1e-15);
        // Golden section alone would need ln(1e-10)/ln(0.618) ≈ 48 evaluations.
        assert!(
            calls < 45,
            "parabolic steps should beat golden section: {calls} calls"
        );
        // A non-parabolic peak still converges.
        let (x, _) = maximize(|x: f64| (-(x - 0.7).abs()).exp(), 0.0, 1.0, 1e-9, 200);
        assert!((x - 0.7).abs() < 1e-8);
    }

    #[test]
    fn a_step_to_the_present_is_an_error() {
        let mut rhs = osc;
        let mut s = Dopri5::new(Settings::default(), 1.0, [0.0, 1.0], &mut rhs).unwrap();
        assert!(matches!(
            s.step(1.0, &mut rhs),
            Err(OdeError::StepSizeTooSmall { .. })
        ));
        assert!(matches!(
            s.step(0.5, &mut rhs),
            Err(OdeError::StepSizeTooSmall { .. })
        ));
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
        let mut s = Dopri5::new(settings, 0.0, [0.0], &mut rhs).unwrap();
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
        assert!(result.is_err(), "reached t = {}", s.t);
    }
}
