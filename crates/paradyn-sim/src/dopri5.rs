//! Dormand–Prince 5(4) with its 4th-order continuous extension: the tableau and the PI
//! step-size control of Hairer's `dopri5` (E. Hairer, S. P. Nørsett, G. Wanner, *Solving
//! Ordinary Differential Equations I*, 2nd ed., Springer 1993, §II.4–II.6), driven by
//! [`crate::ode::Rk`]. The default integrator of a flight.
//!
//! Cost: 6 right-hand-side evaluations per attempted step (stages 2–6 and `f` at the new
//! point, which is the next step's first stage), none extra for the dense output.

// Index loops over the state components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use crate::ode::{monopow, scale_max, AlignedStages, DenseOutput, Rk, Settings, StepControl, Tableau};

/// The Dormand–Prince 5(4) tableau (Dormand & Prince 1980; the coefficients of `dopri5`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DormandPrince54;

/// The Dormand–Prince 5(4) integrator.
pub type Dopri5<const N: usize> = Rk<DormandPrince54, N>;
/// Dense output of one Dormand–Prince 5(4) step: `y(t)` to 4th order.
pub type Dense5<const N: usize> = DenseOutput<DormandPrince54, N>;

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [&[f64]; 7] = [
    &[],
    &[1.0 / 5.0],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    // The 5th-order weights b (stage 7 is f at the new point: first same as last).
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Error coefficients: 5th-order weights minus 4th-order weights, on stages 1–7.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Continuous extension (Hairer, Nørsett & Wanner, `dopri5` CONTD5), on stages 1–7.
const D: [&[f64]; 1] = [&[
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
]];

/// What a seven-stage 5(4) pair with its new point evaluated in every attempt (first same
/// as last), one dense-output row over its seven stages and Hairer's PI control needs to be a
/// [`Tableau`]: its coefficients. Dormand–Prince 5(4) and Tsitouras 5(4)
/// ([`crate::tsit5`]) are such pairs; the error norm is the RMS norm of `h Σ E_j k_j` scaled
/// by `atol + rtol·max(|y|, |y_new|)`, as in `dopri5`.
pub trait Pair54: Copy + std::fmt::Debug + PartialEq {
    /// Nodes of stages 1–7 (stage 7 at the new point).
    const C: &'static [f64];
    /// Rows 1–7 of the Runge–Kutta matrix, row 7 the 5th-order weights.
    const A: &'static [&'static [f64]];
    /// The dense-output row, on stages 1–7.
    const D: &'static [&'static [f64]];
    /// Error weights (5th-order minus 4th-order weights), on stages 1–7.
    const E: &'static [f64];
}

impl Pair54 for DormandPrince54 {
    const C: &'static [f64] = &C;
    const A: &'static [&'static [f64]] = &A;
    const D: &'static [&'static [f64]] = &D;
    const E: &'static [f64] = &E;
}

impl<P: Pair54, const N: usize> Tableau<N> for P {
    const ORDER: i32 = 5;
    const STAGES: usize = 6;
    const FSAL_IN_ATTEMPT: bool = true;
    const C: &'static [f64] = <P as Pair54>::C;
    const A: &'static [&'static [f64]] = <P as Pair54>::A;
    const D: &'static [&'static [f64]] = <P as Pair54>::D;
    type Stages = AlignedStages<N, 7>;
    type Rows = [[f64; N]; 5];
    type Control = PiControl;

    #[inline]
    fn stages() -> Self::Stages {
        AlignedStages([[0.0; N]; 7])
    }

    #[inline]
    fn rows() -> Self::Rows {
        [[0.0; N]; 5]
    }

    /// The RMS norm of `h Σ E_j k_j` scaled by `atol + rtol·max(|y|, |y_new|)`.
    #[inline]
    fn error(settings: &Settings, h: f64, y: &[f64; N], y_new: &[f64; N], k: &[[f64; N]]) -> f64 {
        let Settings { rtol, atol, .. } = *settings;
        let mut he = [0.0; N];
        crate::ode::weighted(h, <P as Pair54>::E, k, &mut he);
        // The scaled squares component by component (vectorised), then summed in order.
        let mut q = [0.0; N];
        for i in 0..N {
            let sk = atol + rtol * scale_max(y[i].abs(), y_new[i].abs());
            let r = he[i] / sk;
            q[i] = r * r;
        }
        let err = q.iter().fold(0.0, |a, b| a + b);
        (err / N as f64).sqrt()
    }
}

/// Hairer's PI control for `dopri5`: `h_new = h · clamp(0.9 / (err^0.17 · err_old^-0.04),
/// 0.2, 10)`, at most `h` right after a rejection.
///
/// The factor `err^EXPO / err_old^BETA` is computed as `2^(EXPO log2 err − BETA log2 err_old)`
/// with `log2 err_old` kept from the previous step: one `log2` and one `exp2` per step, both
/// `crate::ode::monopow`'s polynomials (no libm call; monotone in `err`, relative error of
/// the factor below 1e-10; it saturates where the factor is clamped anyway).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiControl {
    /// `log2(max(err, 1e-4))` of the previous accepted step.
    log2_err_old: f64,
}

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
/// PI control (Hairer: 0.04 for dopri5).
const BETA: f64 = 0.04;
const EXPO: f64 = 0.2 - BETA * 0.75;
/// `log2(1e-4)`, the floor of `log2 err_old`.
const LOG2_ERR_OLD_MIN: f64 = -13.287712379549449;

impl StepControl for PiControl {
    fn initial() -> Self {
        Self {
            log2_err_old: LOG2_ERR_OLD_MIN,
        }
    }

    #[inline]
    fn accepted(&mut self, h: f64, err: f64, after_reject: bool) -> f64 {
        let log2_err = monopow::log2(err.max(1e-300));
        let fac = monopow::exp2(EXPO * log2_err - BETA * self.log2_err_old);
        let mut fac = (SAFETY / fac.max(1e-12)).clamp(FAC_MIN, FAC_MAX);
        if after_reject {
            fac = fac.min(1.0);
        }
        self.log2_err_old = log2_err.max(LOG2_ERR_OLD_MIN);
        h * fac
    }

    #[inline]
    fn rejected(&self, h: f64, err: f64) -> f64 {
        h * (SAFETY / monopow::powf(err, EXPO)).clamp(FAC_MIN, 1.0)
    }

    #[inline]
    fn failed(&self, h: f64) -> f64 {
        h * FAC_MIN
    }
}
