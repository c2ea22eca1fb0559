//! The flight: the equations of motion of `docs/model.md` integrated piecewise between
//! breakpoints, with events, ground impact and height triggers located by root finding on
//! the dense output, and the peaks (opening loads, load factor, jerk) taken as suprema.
//!
//! The loop is: apply everything due at the current instant (events, fill starts, fill ends,
//! impulse ends) → freeze the configuration → integrate to the next breakpoint or the first
//! root (ground, height trigger, wind-table knot, tropopause) → repeat. Each piece has a smooth
//! right-hand side, so the Runge–Kutta error control and its dense output stay accurate.
use crate::atmosphere::{Air, Atmosphere, Z_TOP};
use crate::canopy::{Canopy, Phase};
use crate::dop853::Dop853;
use crate::error::{Error, Result};
use crate::model::{Action, FillLaw, Model, Trigger, G};
use crate::model::{Method, Parachute};
use crate::ode::{self, Dopri5, Interpolant, Rhs, Settings, Stepper};
use crate::rosenbrock::StiffSwitch;
use crate::summary::*;
use crate::tsit5::{Tsit5, Tsitouras54};
use crate::wind::{Band, TrackWind, AT_ROW};

/// The state of a planar flight (model 1: no crossrange wind, time law): `[x, h, vx, vh]`.
const PLANAR: usize = 4;
/// The state of a 3-D flight: `[x, h, vx, vh, y, vy, σ]`, `σ` the air path flown since
/// release (`dσ/dt = Va`; the distance law's `s_k = σ − σ(t_k)`). The planar components keep
/// their indices, so the planar code reads both.
const SPATIAL: usize = 7;
/// Indices of `y`, `vy` and `σ` in a [`SPATIAL`] state.
const IY: usize = 4;
const IVY: usize = 5;
const IS: usize = 6;

/// What to record besides the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FlyOptions {
    /// Record the trajectory at `solver.output_interval` plus a row at each event.
    pub trajectory: bool,
}

/// Fly `model` from release to ground impact.
///
/// With a trajectory, the flight is first flown without one (cheap) and refused when its
/// trajectory would exceed [`crate::model::limits::TRAJECTORY_ROWS`] rows
/// ([`Model::check_trajectory_rows`]): the number of rows is bounded before they are recorded.
pub fn fly(model: &Model, options: FlyOptions) -> Result<Flight> {
    if options.trajectory {
        let probe = fly_once(model, FlyOptions { trajectory: false })?;
        model.check_trajectory_rows(probe.summary.impact.time)?;
    }
    fly_once(model, options)
}

/// A flight is planar — integrated with the 4-component state of model 1, bit for bit —
/// when no wind blows across the track and no canopy follows the distance law.
fn is_planar(model: &Model) -> bool {
    !model.wind.has_crossrange() && model.parachutes.iter().all(|p| p.law == FillLaw::Time)
}

fn fly_once(model: &Model, options: FlyOptions) -> Result<Flight> {
    let track = model.wind.track(model.release.heading);
    if is_planar(model) {
        Sim::<PLANAR>::new(model, &track, options).run()
    } else {
        Sim::<SPATIAL>::new(model, &track, options).run()
    }
}

/// Fly and also sample the dense output: `per_step + 1` points on every accepted step, its
/// ends included and evaluated with the piece's own configuration (so the left limit at each
/// breakpoint is a sample). For checking the reported peaks against a fine sampling.
pub fn fly_sampled(model: &Model, options: FlyOptions, per_step: usize) -> Result<(Flight, Vec<Sample>)> {
    let track = model.wind.track(model.release.heading);
    if is_planar(model) {
        let mut sim = Sim::<PLANAR>::new(model, &track, options);
        sim.sampling = per_step.max(1);
        sim.run_inner()
    } else {
        let mut sim = Sim::<SPATIAL>::new(model, &track, options);
        sim.sampling = per_step.max(1);
        sim.run_inner()
    }
}

/// Fly and return only the summary (the designer's hot path).
pub fn fly_summary(model: &Model) -> Result<Summary> {
    Ok(fly(model, FlyOptions::default())?.summary)
}

/// One parachute term of the right-hand side, frozen for a piece: one canopy of a cluster
/// of `count` in its current stage.
#[derive(Debug, Clone, Copy)]
struct Term {
    chute: usize,
    /// Canopies in the cluster, `N`.
    count: f64,
    /// One canopy's drag area is `cds_base + cds_span·S*`: `(CdS)_0·f_k` and `(CdS)_0·(r_k − f_k)`
    /// (for an unreefed canopy `0` and `(CdS)_0`, so `(CdS)_0·S*` exactly, as in model 1).
    cds_base: f64,
    cds_span: f64,
    k: f64,
    /// Time law: `t_k` and `1/t_f,k`. Distance law: `σ(t_k)` and `1/ℓ_k`.
    origin: f64,
    inv_scale: f64,
    law: FillLaw,
    /// The shape of the filling polynomial while the stage fills; `None` once it is full.
    filling: Option<Shape>,
    /// The constants of a full stage (`S* = 1`).
    full: FullStage,
}

/// The filling polynomial's `A`, `B` of a stage in progress.
#[derive(Debug, Clone, Copy)]
struct Shape {
    a: f64,
    b: f64,
    /// `B` when it is a small integer ([`crate::filling::integer_exponent`]).
    b_int: Option<i32>,
}

/// A full stage's drag area and its powers, the values [`term_values`]' filling formula
/// gives at `S* = 1`, `dS*/dτ = 0`: computed once per piece.
#[derive(Debug, Clone, Copy)]
struct FullStage {
    /// `cds_base + cds_span·1`.
    cds: f64,
    /// `cds^{3/2}` as `cds·√cds`.
    c32: f64,
    /// The rate part `1.5ρ√cds·(cds_span·0·dτ/dt)`: a zero with the sign of `cds_span`.
    zero: f64,
}

impl FullStage {
    fn new(cds_base: f64, cds_span: f64) -> Self {
        let cds = cds_base + cds_span * 1.0;
        Self {
            cds,
            c32: cds * cds.sqrt(),
            zero: cds_span * 0.0,
        }
    }

    /// [`term_values`] of the full stage with added-mass coefficient `k`.
    #[inline(always)]
    fn values(&self, k: f64, rho: f64, drho: f64, vh: f64) -> (f64, f64, f64) {
        // The filling formula with S* = 1, dS*/dτ = 0: its rate part is a signed zero.
        (
            self.cds,
            k * rho * self.c32,
            k * (drho * vh * self.c32 + self.zero),
        )
    }
}

/// The configuration of one piece: everything but the state.
#[derive(Debug, Clone, Default)]
struct Config {
    mass: f64,
    /// The weight `m·g`.
    weight: f64,
    cds_store: f64,
    terms: Vec<Term>,
    /// How [`rhs_core`] sums `terms`.
    sum: Sum,
    /// Σ F cos δ (along û) of the active impulses, and the acceleration `−Σ F sin δ / m`
    /// (along n̂).
    thrust_par: f64,
    thrust_perp_accel: f64,
    rate_term: bool,
}

/// How [`rhs_core`] sums the piece's terms, chosen once per piece: the same operations in the
/// same order as the loop over [`Config::terms`] (so the same numbers), with what is
/// constant over the piece done once and no loop for the common single term.
#[derive(Debug, Clone, Copy, Default)]
#[repr(u8)]
enum Sum {
    /// No term: the store's drag area alone, no added mass.
    #[default]
    Store,
    /// One full stage of `count` canopies: `total` is the drag area `(CdS)_s + N·(CdS)`,
    /// `k` and `full` the term's.
    OneFull {
        total: f64,
        count: f64,
        k: f64,
        full: FullStage,
    },
    /// One stage filling.
    OneFilling(Term),
    /// Any other: the loop over the terms.
    Terms,
}

impl Sum {
    fn of(cds_store: f64, terms: &[Term]) -> Self {
        match terms {
            [] => Self::Store,
            [t] => match t.filling {
                None => Self::OneFull {
                    total: cds_store + t.count * t.full.cds,
                    count: t.count,
                    k: t.k,
                    full: t.full,
                },
                Some(_) => Self::OneFilling(*t),
            },
            _ => Self::Terms,
        }
    }
}

/// Everything evaluated with the right-hand side at one point.
#[derive(Debug, Clone, Default)]
struct Aux {
    rho: f64,
    air_speed: f64,
    cds: f64,
    added_mass: f64,
    /// Load of each parachute by model index (0 when not in a term, 0 when slack).
    loads: Vec<f64>,
    /// The load formula where it is negative (the risers are slack), else 0.
    slack: Vec<f64>,
    load_factor: f64,
    ax: f64,
    ay: f64,
    ah: f64,
    out_of_atmosphere: bool,
}

struct Env<'a> {
    atm: &'a Atmosphere,
    /// `atm` resolved for the right-hand side.
    air: Air,
    /// The wind's height band the piece runs in ([`Band`]): the model-1 profile for a planar
    /// flight (its `w_y` unused), the track-frame profile for a 3-D one.
    band: Band,
    calm: bool,
}

/// `(w_x, w_y)` and their height derivatives at `h`: the model-1 profile for a planar state
/// (`w_y ≡ 0`), the track-frame components for a 3-D one.
#[inline(always)]
fn wind_at<const N: usize>(env: &Env, h: f64) -> ([f64; 2], [f64; 2]) {
    if env.calm {
        ([0.0; 2], [0.0; 2])
    } else if N == PLANAR {
        let (w, s) = env.band.at(h);
        ([w[0], 0.0], [s[0], 0.0])
    } else {
        env.band.at(h)
    }
}

/// The environment of a piece starting at state `y` ([`Sim::env`]).
fn env_at<'a, const N: usize>(m: &'a Model, track: &TrackWind, y: &[f64; N]) -> Env<'a> {
    let (h, vh) = (y[1], y[3]);
    Env {
        atm: &m.atmosphere,
        air: m.atmosphere.air(),
        band: if N == PLANAR {
            m.wind.band(h, vh)
        } else {
            track.band(h, vh)
        },
        calm: m.wind.is_calm(),
    }
}

/// The air speed `Va = |v − w|` of state `y`.
#[inline(always)]
fn air_speed<const N: usize>(env: &Env, y: &[f64; N]) -> f64 {
    let (w, _) = wind_at::<N>(env, y[1]);
    let ux = y[2] - w[0];
    if N == PLANAR {
        (ux.powi(2) + y[3] * y[3]).sqrt()
    } else {
        let uy = y[IVY] - w[1];
        (ux * ux + uy * uy + y[3] * y[3]).sqrt()
    }
}

/// The ground speed `|v|` of state `y`.
fn ground_speed<const N: usize>(y: &[f64; N]) -> f64 {
    if N == PLANAR {
        (y[2].powi(2) + y[3].powi(2)).sqrt()
    } else {
        (y[2] * y[2] + y[IVY] * y[IVY] + y[3] * y[3]).sqrt()
    }
}

/// The trajectory angle `θ = atan2(vh, σ·|(vx, vy)|)`, `σ = −1` when `vx < 0` (deg).
fn trajectory_angle<const N: usize>(y: &[f64; N]) -> f64 {
    if N == PLANAR {
        y[3].atan2(y[2]).to_degrees()
    } else {
        let sign = if y[2] < 0.0 { -1.0 } else { 1.0 };
        y[3].atan2(sign * y[2].hypot(y[IVY])).to_degrees()
    }
}

/// MODEL.md's normal `n̂`: `û` turned +90° in the vertical plane of `û`. With `û_y = 0` it
/// is model 1's `(−û_h, 0, û_x)` exactly.
#[inline(always)]
fn normal(ex: f64, ey: f64, eh: f64) -> [f64; 3] {
    if ey == 0.0 {
        return [-eh, 0.0, ex];
    }
    let a = (ex * ex + ey * ey).sqrt();
    let s = if ex < 0.0 { -1.0 } else { 1.0 };
    let (cx, cy) = (s * ex / a, s * ey / a);
    // n̂ = −û_h·ê + (û·ê)·ẑ, with û·ê = s·a.
    [-eh * cx, -eh * cy, s * a]
}

/// The right-hand side of MODEL.md's equations of motion, filling `aux`.
#[inline]
fn rhs<const N: usize>(cfg: &Config, env: &Env, t: f64, y: &[f64; N], dy: &mut [f64; N], aux: &mut Aux) {
    let p = rhs_core::<N>(cfg, env, t, y, dy, aux, false);
    loads_at::<N>(cfg, &p, aux);
}

/// The right-hand side only (no loads, no load factor): what the integrator's stages need.
#[inline]
fn rhs_light<const N: usize>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    aux: &mut Aux,
) {
    // Specialised as the integrator's stages are, with the general evaluation's way above
    // the top (the density at the top, `nan_above_top` false).
    (StageFns::<N>::of::<false>(cfg, env).eval)(cfg, env, t, y, dy, aux);
}

/// The integrator's stages light; at an attempt's new point (`Rhs::eval_step_end`) the loads
/// and the load factor are computed with the derivative, from the values in registers: the
/// last such call of an accepted step is at its end ([`Rhs::eval_step_end`]'s contract), so
/// after an accepted step `aux` holds the loads and load factor there. A rejected attempt's
/// loads (a few per flight) are overwritten; keeping the evaluation's point to compute them
/// only on acceptance (`Rhs::step_accepted`) cost more: 2.3 k instructions of a standard
/// flight's 199 k to store and reload the point at every attempt.
///
/// A stage above the atmosphere's top has a non-finite derivative, so the attempt is rejected
/// and retried smaller (a trial stage may probe there; an accepted state never lies there);
/// `aux.out_of_atmosphere` records that one did, so that a step that cannot avoid it (the
/// store climbs out) is reported as [`Error::OutOfAtmosphere`] ([`step_within_atmosphere`]).
///
/// The evaluations go through [`StageFns`]'s functions, specialised for the piece's kind.
struct StepRhs<'a, const N: usize> {
    cfg: &'a Config,
    env: &'a Env<'a>,
    aux: &'a mut Aux,
    stage: StageFns<N>,
}

impl<'a, const N: usize> StepRhs<'a, N> {
    fn new(cfg: &'a Config, env: &'a Env<'a>, aux: &'a mut Aux) -> Self {
        Self {
            cfg,
            env,
            aux,
            stage: StageFns::of::<true>(cfg, env),
        }
    }
}

impl<const N: usize> Rhs<N> for StepRhs<'_, N> {
    #[inline]
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        (self.stage.eval)(self.cfg, self.env, t, y, dy, self.aux);
    }
    #[inline]
    fn eval_step_end(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        (self.stage.end)(self.cfg, self.env, t, y, dy, self.aux);
    }
}

/// The integrator's evaluations of a piece ([`StepRhs`]): [`rhs_core`] with
/// `nan_above_top`, as functions specialised for the piece's kind of sum ([`Sum`]) and its
/// wind (calm or not), chosen once per step. A specialised function does not dispatch on
/// the configuration at each evaluation, calls nothing (the general function takes over,
/// as a tail call, where the density is not the table's: [`Air::density_tabled`]), and so
/// saves no registers either. It is [`rhs_core`] with the branches the piece does not
/// take removed at compile time: the same operations, the same numbers.
#[derive(Clone, Copy)]
struct StageFns<const N: usize> {
    eval: EvalFn<N>,
    end: EndFn<N>,
}

/// A stage's evaluation: the derivative only.
type EvalFn<const N: usize> = fn(&Config, &Env, f64, &[f64; N], &mut [f64; N], &mut Aux);
/// The evaluation at an attempt's new point: the derivative, and the loads and the load
/// factor into `aux` ([`loads_at`], from the point in registers).
type EndFn<const N: usize> = EvalFn<N>;

/// [`rhs_at`]'s specialisations (its `SUM` and `WIND`): read the configuration at run time.
const ANY: u8 = 0;
/// `SUM`: [`Sum::Store`].
const STORE: u8 = 1;
/// `SUM`: [`Sum::OneFull`].
const FULL: u8 = 2;
/// `SUM`: [`Sum::OneFilling`] with `B` = 1, 2 or 3 ([`crate::filling::polynomial_and_rate_low`]).
const FILLING: u8 = 3;
/// `WIND`: calm ([`Env::calm`]).
const CALM: u8 = 1;
/// `WIND`: not calm.
const WINDY: u8 = 2;

impl<const N: usize> StageFns<N> {
    /// The functions for the piece of `cfg` in `env`; `eval` with [`rhs_core`]'s
    /// `nan_above_top` `TOP_NAN` (true for the integrator's stages, false for [`rhs_light`]).
    fn of<const TOP_NAN: bool>(cfg: &Config, env: &Env) -> Self {
        match (sum_kind(cfg), env.calm) {
            (STORE, true) => Self::kind::<STORE, CALM, TOP_NAN>(),
            (STORE, false) => Self::kind::<STORE, WINDY, TOP_NAN>(),
            (FULL, true) => Self::kind::<FULL, CALM, TOP_NAN>(),
            (FULL, false) => Self::kind::<FULL, WINDY, TOP_NAN>(),
            (FILLING, true) => Self::kind::<FILLING, CALM, TOP_NAN>(),
            (FILLING, false) => Self::kind::<FILLING, WINDY, TOP_NAN>(),
            _ => Self {
                eval: general_stage::<N, TOP_NAN>,
                end: general_end::<N>,
            },
        }
    }

    fn kind<const SUM: u8, const WIND: u8, const TOP_NAN: bool>() -> Self {
        Self {
            eval: stage::<N, SUM, WIND, TOP_NAN>,
            end: stage_end::<N, SUM, WIND>,
        }
    }
}

/// The `SUM` the stage functions of `cfg`'s piece are specialised for ([`StageFns`]).
fn sum_kind(cfg: &Config) -> u8 {
    match &cfg.sum {
        Sum::Store => STORE,
        Sum::OneFull { .. } => FULL,
        Sum::OneFilling(Term {
            filling: Some(Shape {
                b_int: Some(1..=3), ..
            }),
            ..
        }) => FILLING,
        Sum::OneFilling(_) | Sum::Terms => ANY,
    }
}

/// [`EvalFn`] specialised ([`StageFns`]), [`rhs_core`]'s `nan_above_top` `TOP_NAN`.
fn stage<const N: usize, const SUM: u8, const WIND: u8, const TOP_NAN: bool>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    aux: &mut Aux,
) {
    if let Some((rho, drho)) = env.air.density_tabled(y[1]) {
        if rhs_at::<N, SUM, WIND>(cfg, env, t, y, dy, rho, drho).is_some() {
            return;
        }
    }
    general_stage::<N, TOP_NAN>(cfg, env, t, y, dy, aux);
}

/// [`EndFn`] specialised ([`StageFns`]).
fn stage_end<const N: usize, const SUM: u8, const WIND: u8>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    aux: &mut Aux,
) {
    if let Some((rho, drho)) = env.air.density_tabled(y[1]) {
        if let Some(p) = rhs_at::<N, SUM, WIND>(cfg, env, t, y, dy, rho, drho) {
            loads_at::<N>(cfg, &p, aux);
            return;
        }
    }
    general_end::<N>(cfg, env, t, y, dy, aux);
}

/// [`EvalFn`] for any piece ([`rhs_core`] with `nan_above_top` `TOP_NAN`).
#[inline(never)]
fn general_stage<const N: usize, const TOP_NAN: bool>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    aux: &mut Aux,
) {
    rhs_core::<N>(cfg, env, t, y, dy, aux, TOP_NAN);
}

/// [`EndFn`] for any piece ([`rhs_core`]).
#[inline(never)]
fn general_end<const N: usize>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    aux: &mut Aux,
) {
    let p = rhs_core::<N>(cfg, env, t, y, dy, aux, true);
    loads_at::<N>(cfg, &p, aux);
}

/// What the loads (eq. 5) and the load factor need from one evaluation of the right-hand
/// side, beside its derivative.
#[derive(Debug, Clone, Copy, Default)]
struct Point {
    t: f64,
    /// The air path `σ` (0 for a planar state).
    path: f64,
    rho: f64,
    drho: f64,
    vh: f64,
    va: f64,
    /// `½ρVa²`.
    q: f64,
    cds: f64,
    added_mass: f64,
    /// The acceleration along `û`.
    a_par: f64,
    /// `ẇ·û`.
    wdot_u: f64,
    ax: f64,
    ay: f64,
    ah: f64,
    /// [`term_values`] of the piece's single term (a [`Sum::OneFull`] or
    /// [`Sum::OneFilling`] piece), computed with the derivative.
    one: (f64, f64, f64),
}

/// `(ẋ, ḣ, v̇x, v̇h)` of the planar state, `(ẋ, ḣ, v̇x, v̇h, ẏ, v̇y, σ̇)` of the 3-D one. For the
/// planar state every operation is model 1's (the crossrange terms are not formed). Sets
/// `aux.out_of_atmosphere` above the atmosphere's top, where it evaluates with the density
/// at the top, or (`nan_above_top`, an integrator's stage) a NaN density, which makes the
/// derivative NaN and the attempt rejected. Returns what [`loads_at`] needs.
#[inline(always)]
fn rhs_core<const N: usize>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    aux: &mut Aux,
    nan_above_top: bool,
) -> Point {
    let (rho, drho) = match env.air.density(y[1]) {
        Some(d) => d,
        None => {
            aux.out_of_atmosphere = true;
            if nan_above_top {
                (f64::NAN, f64::NAN)
            } else {
                env.air
                    .density(Z_TOP - env.atm.ground_elevation())
                    .unwrap_or((1e-3, 0.0))
            }
        }
    };
    match rhs_at::<N, ANY, ANY>(cfg, env, t, y, dy, rho, drho) {
        Some(p) => p,
        None => unreachable!("the general evaluation takes every state"),
    }
}

/// [`rhs_core`] with the density `rho`, `drho` at `y`'s height; specialised for a piece
/// whose sum is `SUM` and wind `WIND` ([`StageFns`]) or not (`ANY`). A specialised one
/// leaves still air (`Va` zero or NaN: `û` is then a fixed choice) to the general one: `None`
/// there, before anything is written.
#[inline(always)]
fn rhs_at<const N: usize, const SUM: u8, const WIND: u8>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    dy: &mut [f64; N],
    rho: f64,
    drho: f64,
) -> Option<Point> {
    let (vx, vh) = (y[2], y[3]);
    let h = y[1];
    let calm = match WIND {
        CALM => true,
        WINDY => false,
        _ => env.calm,
    };
    debug_assert_eq!(calm, env.calm, "a stage specialised for another wind");
    // Calm: `w = 0`, `dw/dh = 0`, and `ẇ` is not formed. `v − 0` is `v` exactly, and adding
    // the zero `m_a·ẇ·û` leaves `along` as it is: `along` is never −0 (its first operand,
    // the thrust sum, starts from +0, and a difference is −0 only from a −0 minuend).
    let (ux, uy, wind_rate) = if calm {
        (vx, if N == PLANAR { 0.0 } else { y[IVY] }, None)
    } else {
        let (w, dwdh) = wind_at::<N>(env, h);
        let uy = if N == PLANAR { 0.0 } else { y[IVY] - w[1] };
        // ẇ = (dw/dh)·vh.
        (vx - w[0], uy, Some((dwdh[0] * vh, dwdh[1] * vh)))
    };
    let uh = vh;
    let va = if N == PLANAR {
        (ux * ux + uh * uh).sqrt()
    } else {
        (ux * ux + uy * uy + uh * uh).sqrt()
    };
    let (ex, ey, eh) = if va > 0.0 {
        let inv = 1.0 / va;
        // Planar: û_y is 0 by construction (and `normal` then folds to model 1's).
        let ey = if N == PLANAR { 0.0 } else { uy * inv };
        (ux * inv, ey, uh * inv)
    } else if SUM != ANY {
        return None;
    } else {
        (1.0, 0.0, 0.0)
    };
    let [nx, ny, nh] = normal(ex, ey, eh);
    let path = if N == PLANAR { 0.0 } else { y[IS] };
    // The single term's values are kept for its load ([`Point::one`]).
    let mut one = (0.0, 0.0, 0.0);
    let any = SUM == ANY;
    let (cds, ma, mdot) = match &cfg.sum {
        Sum::Store if any || SUM == STORE => (cfg.cds_store, 0.0, 0.0),
        Sum::OneFull {
            total,
            count,
            k,
            full,
        } if any || SUM == FULL => {
            // Summed as the loop does.
            one = full.values(*k, rho, drho, vh);
            (*total, 0.0 + count * one.1, 0.0 + count * one.2)
        }
        Sum::OneFilling(term) if any || SUM == FILLING => {
            one = term_values::<N, SUM>(term, t, path, va, rho, drho, vh);
            let mut acc = (cfg.cds_store, 0.0, 0.0);
            add_term(&mut acc, term.count, one);
            acc
        }
        Sum::Terms if any => sum_terms::<N>(cfg, t, path, va, rho, drho, vh),
        // [`StageFns::of`] chooses the specialisation from the configuration.
        _ => unreachable!("a stage specialised for another kind of piece"),
    };
    let q = 0.5 * rho * va * va;
    let drag = q * cds;
    let rate = if cfg.rate_term { mdot * va } else { 0.0 };
    let m = cfg.mass;
    let mut along = cfg.thrust_par - drag - cfg.weight * eh - rate;
    if let Some((wdx, wdy)) = wind_rate {
        along += ma * wdx * ex;
        if N != PLANAR {
            along += ma * wdy * ey;
        }
    }
    let a_par = along / (m + ma);
    let a_perp = cfg.thrust_perp_accel - G * nh;
    let ax = a_par * ex + a_perp * nx;
    let ah = a_par * eh + a_perp * nh;
    let ay = a_par * ey + a_perp * ny;
    dy[0] = vx;
    dy[1] = vh;
    dy[2] = ax;
    dy[3] = ah;
    if N != PLANAR {
        dy[IY] = y[IVY];
        dy[IVY] = ay;
        dy[IS] = va;
    }
    // ẇ·û (calm: the zero `(0·vh)·û`, as the profile's zero slope gives).
    let (wdx, wdy) = wind_rate.unwrap_or((0.0 * vh, 0.0 * vh));
    let wdot_u = if N == PLANAR {
        wdx * ex
    } else {
        wdx * ex + wdy * ey
    };
    Some(Point {
        t,
        path,
        rho,
        drho,
        vh,
        va,
        q,
        cds,
        added_mass: ma,
        a_par,
        wdot_u,
        ax,
        ay,
        ah,
        one,
    })
}

/// The loads (eq. 5) of every term, the load factor and the point's other by-products into
/// `aux`, from the evaluation `p` of [`rhs_core`].
#[inline(always)]
fn loads_at<const N: usize>(cfg: &Config, p: &Point, aux: &mut Aux) {
    match (&cfg.sum, cfg.terms.as_slice()) {
        // A single term's values came with the point: no loop (whose general terms would
        // keep registers saved in the specialised end-point functions, [`StageFns`]).
        (Sum::OneFull { .. } | Sum::OneFilling(_), [term]) => set_load::<N>(cfg, term, p, aux),
        (_, terms) => loads_of_terms::<N>(cfg, terms, p, aux),
    }
    aux.rho = p.rho;
    aux.air_speed = p.va;
    aux.cds = p.cds;
    aux.added_mass = p.added_mass;
    aux.ax = p.ax;
    aux.ay = p.ay;
    aux.ah = p.ah;
    aux.load_factor = load_factor::<N>(p);
}

/// [`loads_at`]'s loop over the terms of a piece with several; out of line.
#[inline(never)]
fn loads_of_terms<const N: usize>(cfg: &Config, terms: &[Term], p: &Point, aux: &mut Aux) {
    for term in terms {
        set_load::<N>(cfg, term, p, aux);
    }
}

/// The load of one canopy of `term` at `p` and its slack-riser value into `aux`.
#[inline(always)]
fn set_load<const N: usize>(cfg: &Config, term: &Term, p: &Point, aux: &mut Aux) {
    let f = term_load::<N>(cfg, term, p);
    aux.loads[term.chute] = f.max(0.0);
    aux.slack[term.chute] = f.min(0.0);
}

/// The load formula of one canopy of `term` at `p` (eq. 5):
/// `F_i = ½ρVa²(CdS)_i + ṁ_a,i·Va + m_a,i·(a∥ − ẇ·û)`; negative when the risers are slack.
#[inline(always)]
fn term_load<const N: usize>(cfg: &Config, term: &Term, p: &Point) -> f64 {
    let (cdsi, ma_i, mdot_i) = match cfg.sum {
        Sum::Terms => term_values::<N, ANY>(term, p.t, p.path, p.va, p.rho, p.drho, p.vh),
        // `term` is the piece's only one: its values came with the point.
        _ => p.one,
    };
    let rate_i = if cfg.rate_term { mdot_i * p.va } else { 0.0 };
    p.q * cdsi + rate_i + ma_i * (p.a_par - p.wdot_u)
}

/// The load factor `|a + g ẑ|/g` at `p`.
#[inline(always)]
fn load_factor<const N: usize>(p: &Point) -> f64 {
    let (ax, ay, ah) = (p.ax, p.ay, p.ah);
    if N == PLANAR {
        (ax * ax + (ah + G) * (ah + G)).sqrt() / G
    } else {
        (ax * ax + ay * ay + (ah + G) * (ah + G)).sqrt() / G
    }
}

/// One quantity the peaks track at the evaluation `p` ([`rhs_core`]'s): the load factor
/// (`q = 0`) or the load of parachute `q − 1` (a term of `cfg`); the same value as [`rhs`]
/// leaves in `aux`, without the other loads.
fn quantity_of<const N: usize>(cfg: &Config, p: &Point, q: usize) -> f64 {
    if q == 0 {
        return load_factor::<N>(p);
    }
    cfg.terms
        .iter()
        .find(|term| term.chute == q - 1)
        .map_or(0.0, |term| term_load::<N>(cfg, term, p).max(0.0))
}

/// The refinements' evaluations in the current step: each dense-output time evaluated, its
/// state and [`rhs_core`]'s point there. The refinements of several quantities (and the
/// jerk's) over the same step often probe the same times — a quantity rising into a piece's
/// end sends Brent's method down the same golden sections for each — and a time is evaluated
/// once: the same state and point as evaluating it again, bit for bit. Cleared at each step
/// (the steps' ring changes).
#[derive(Debug, Default)]
struct Evals<const N: usize> {
    /// The evaluation's by-products (only its `out_of_atmosphere` flag is set: no loads).
    aux: Aux,
    points: Vec<(f64, [f64; N], Point)>,
    /// Where the next time is looked for first: after the last one found (a refinement
    /// repeating an earlier one's times asks for them in the same order).
    next: usize,
}

impl<const N: usize> Evals<N> {
    /// Forget the last step's evaluations.
    fn clear(&mut self) {
        self.points.clear();
        self.next = 0;
    }

    /// The index in `points` of the state at `t` on the dense output of `steps` and the
    /// evaluation there.
    fn at<D: Interpolant<N>>(&mut self, cfg: &Config, env: &Env, steps: &[Option<&D>; 3], t: f64) -> usize {
        let same = |e: &(f64, [f64; N], Point)| e.0.to_bits() == t.to_bits();
        let found = match self.points.get(self.next) {
            Some(e) if same(e) => Some(self.next),
            _ => self.points.iter().position(same),
        };
        if let Some(i) = found {
            self.next = i + 1;
            return i;
        }
        let y = state_at(steps, t);
        let mut dy = [0.0; N];
        let p = rhs_core::<N>(cfg, env, t, &y, &mut dy, &mut self.aux, false);
        self.points.push((t, y, p));
        self.next = self.points.len();
        self.points.len() - 1
    }
}

/// `f(t, y)` from [`rhs_core`]'s point `p` at `(t, y)`: the derivative it wrote, component by
/// component.
fn flow<const N: usize>(y: &[f64; N], p: &Point) -> [f64; N] {
    rate(y, [p.ax, p.ah, p.ay], p.va)
}

/// The loop over the terms of a piece with several ([`Sum::Terms`]); out of line, so that
/// the common pieces' evaluation stays small.
#[inline(never)]
fn sum_terms<const N: usize>(
    cfg: &Config,
    t: f64,
    path: f64,
    va: f64,
    rho: f64,
    drho: f64,
    vh: f64,
) -> (f64, f64, f64) {
    let mut acc = (cfg.cds_store, 0.0, 0.0);
    for term in &cfg.terms {
        let values = term_values::<N, ANY>(term, t, path, va, rho, drho, vh);
        add_term(&mut acc, term.count, values);
    }
    acc
}

/// Adds one term's `N·(CdS)_i`, `N·m_a,i`, `N·ṁ_a,i` (`count` = `N`, `values` from
/// [`term_values`]) to `acc` (drag area, added mass, rate).
#[inline(always)]
fn add_term(acc: &mut (f64, f64, f64), count: f64, values: (f64, f64, f64)) {
    acc.0 += count * values.0;
    acc.1 += count * values.1;
    acc.2 += count * values.2;
}

/// Drag area `(CdS)_i`, added mass `m_a,i` and its rate `ṁ_a,i` of one canopy at `t`, air
/// path `path` and air speed `va`. A planar flight has only time-law terms. A full stage's
/// drag area and its powers are the piece's constants ([`Term::full`]). `SUM` is
/// [`FILLING`] in the stage specialised for a single filling stage with `B` = 1, 2 or 3
/// (which calls no power function), else [`ANY`].
#[inline(always)]
fn term_values<const N: usize, const SUM: u8>(
    term: &Term,
    t: f64,
    path: f64,
    va: f64,
    rho: f64,
    drho: f64,
    vh: f64,
) -> (f64, f64, f64) {
    let Some(fill) = &term.filling else {
        return term.full.values(term.k, rho, drho, vh);
    };
    // τ and dτ/dt: (t − t_k)/t_f,k and 1/t_f,k (time law), (σ − σ_k)/ℓ_k and Va/ℓ_k (distance).
    let distance = N != PLANAR && term.law == FillLaw::Distance;
    let dtau = if distance {
        va * term.inv_scale
    } else {
        term.inv_scale
    };
    let tau = if distance {
        (path - term.origin) * term.inv_scale
    } else {
        (t - term.origin) * term.inv_scale
    };
    // S* = Aτ^B + (1−A)τ², dS*/dτ = A B τ^(B−1) + 2(1−A)τ (eq. 13).
    let (s, ds) = if SUM == FILLING {
        crate::filling::polynomial_and_rate_low(fill.a, fill.b, fill.b_int, tau)
    } else {
        crate::filling::polynomial_and_rate(fill.a, fill.b, fill.b_int, tau)
    };
    let cdsi = term.cds_base + term.cds_span * s;
    let dcds = term.cds_span * ds * dtau;
    let sq = cdsi.sqrt();
    let c32 = cdsi * sq;
    // Eq. (8): m_a = k ρ (CdS)^{3/2}; ṁ_a = k [(dρ/dh) vh (CdS)^{3/2} + (3/2) ρ (CdS)^{1/2} d(CdS)/dt].
    (
        cdsi,
        term.k * rho * c32,
        term.k * (drho * vh * c32 + 1.5 * rho * sq * dcds),
    )
}

/// Vectors a piece needs, kept across pieces so that a flight allocates them once.
#[derive(Debug, Default)]
struct Buffers<const N: usize> {
    /// The armed height triggers: event index and height.
    heights: Vec<(usize, f64)>,
    /// Each quantity the peaks can track (0: load factor, `1 + i`: load `i`): whether it is
    /// tracked in this piece and its last two samples.
    tracked: Vec<Tracked>,
    /// The refinements' evaluations in the current step.
    evals: Evals<N>,
    /// The events to fire at one instant.
    fire_list: Vec<usize>,
}

/// One quantity the peaks can track ([`Buffers::tracked`]).
#[derive(Debug, Clone, Copy)]
struct Tracked {
    /// Tracked in this piece (the load factor always; a load while its canopy is a term).
    on: bool,
    /// The last two samples (the older `−∞` at the piece's start).
    hist: [f64; 2],
}

#[derive(Debug, Clone, Copy)]
struct ActiveImpulse {
    force: f64,
    angle: f64,
    end: f64,
}

#[derive(Debug, Clone, Default)]
struct EventState {
    scheduled: Option<f64>,
    fired: Option<(f64, f64, f64)>,
    armed_height: Option<f64>,
}

/// Why a piece ended.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stop {
    Breakpoint,
    Ground,
    Height(usize),
    Knot,
    /// Parachute `i`'s stage got full under the distance law (`s_k = ℓ_k`).
    StageFull(usize),
    /// The air speed fell to the stall threshold under a backward thrust above the weight.
    Stall,
    /// The air speed rose to [`AIRFLOW_START`] while a canopy waits for airflow.
    Airflow,
}

/// A tracked supremum with its local-maximum detector.
#[derive(Debug, Clone, Copy)]
struct Peak {
    value: f64,
    time: f64,
}

struct Sim<'a, const N: usize> {
    m: &'a Model,
    opts: FlyOptions,
    t: f64,
    y: [f64; N],
    chutes: Vec<Canopy>,
    /// The wind in the track frame (used by 3-D flights).
    track: &'a TrackWind,
    events: Vec<EventState>,
    impulses: Vec<ActiveImpulse>,
    stages: Vec<Stage>,
    /// The attached canopies of every stage, each with the index of its stage in `stages`
    /// (in stage order: one vector for the flight).
    stage_parts: Vec<(usize, StagePart)>,
    stats: ode::Stats,
    segments: usize,
    peak_n: Peak,
    peak_jerk: Peak,
    rows: Vec<Row>,
    next_output: f64,
    knots: Vec<f64>,
    buf: Buffers<N>,
    /// Dense-output samples per step (0: none) and the samples taken.
    sampling: usize,
    samples: Vec<Sample>,
    /// Intervals in which the store moved with the air (a backward thrust held Va = 0).
    hovers: Vec<(f64, f64)>,
    /// The last piece's next step-size proposal, the next piece's first step.
    carried_step: Option<f64>,
}

/// Tolerance for "due at this instant" comparisons of breakpoint times.
fn due(at: f64, t: f64) -> bool {
    at <= t + 1e-12 * t.abs().max(1.0)
}

/// One attached parachute in a stage's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StagePart {
    chute: usize,
    deployed: bool,
    /// The reefed ratio it is held at, if reefed.
    reefed: Option<f64>,
}

impl<'a, const N: usize> Sim<'a, N> {
    fn new(m: &'a Model, track: &'a TrackWind, opts: FlyOptions) -> Self {
        let r = &m.release;
        let mut y = [0.0; N];
        y[1] = r.altitude;
        y[2] = r.speed * r.angle.cos();
        y[3] = r.speed * r.angle.sin();
        // The atmosphere's kinks first: a calm flight's knots are that vector alone.
        let mut knots = m.atmosphere.kinks();
        knots.extend(m.wind.knots());
        knots.retain(|k| *k > 0.0);
        // Sorted, so that a step looks only at the knots between its end heights.
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        let chutes = vec![Canopy::packed(); m.parachutes.len()];
        let events = m
            .events
            .iter()
            .map(|e| match e.trigger {
                Trigger::Time(t) => EventState {
                    // `+ 0.0` turns a −0 into +0: the firing order sorts with total_cmp.
                    scheduled: Some(t + 0.0),
                    ..Default::default()
                },
                Trigger::HeightBelow(h) => EventState {
                    armed_height: Some(h),
                    ..Default::default()
                },
                Trigger::After { .. } => EventState::default(),
            })
            .collect();
        // A stage starts at the release and at each deploy, release and disreef (the
        // vectors of the stages are sized once).
        let stages = 1
            + m.events.iter().map(|e| e.actions.len()).sum::<usize>()
            + m.parachutes.iter().map(|p| p.reefing.len()).sum::<usize>();
        Self {
            m,
            opts,
            t: 0.0,
            y,
            chutes,
            track,
            events,
            impulses: Vec::new(),
            stages: Vec::with_capacity(stages),
            stage_parts: Vec::with_capacity(stages * m.parachutes.len()),
            stats: ode::Stats::default(),
            segments: 0,
            peak_n: Peak {
                value: f64::NEG_INFINITY,
                time: 0.0,
            },
            peak_jerk: Peak {
                value: 0.0,
                time: 0.0,
            },
            rows: Vec::new(),
            next_output: 0.0,
            knots,
            buf: Buffers::default(),
            sampling: 0,
            samples: Vec::new(),
            hovers: Vec::new(),
            carried_step: None,
        }
    }

    /// The environment of a piece starting at the current state: the wind band it runs in
    /// is the one the store moves into from its height ([`Band`]).
    fn env(&self) -> Env<'a> {
        env_at::<N>(self.m, self.track, &self.y)
    }

    fn air_speed(&self, y: &[f64; N]) -> f64 {
        air_speed::<N>(&self.env(), y)
    }

    /// The wind `(w_x, w_y)` at height `h` (the profile as tabulated, calm or not).
    fn wind_here(&self, h: f64) -> [f64; 2] {
        if N == PLANAR {
            [self.m.wind.at(h).0, 0.0]
        } else {
            self.track.at(h).0
        }
    }

    /// The air path flown since release (0 for a planar state, which does not carry it).
    fn path(&self) -> f64 {
        if N == PLANAR {
            0.0
        } else {
            self.y[IS]
        }
    }

    /// The configuration now, into `cfg` (its vector reused: no allocation after the first
    /// piece).
    fn config_into(&self, cfg: &mut Config) {
        let m = self.m;
        let mut mass = m.store.mass;
        cfg.terms.clear();
        for (i, (c, p)) in self.chutes.iter().zip(&m.parachutes).enumerate() {
            if !c.phase.attached() {
                continue;
            }
            mass += p.count * p.mass;
            let (fill, filling) = match &c.phase {
                Phase::Filling(f) => (f, true),
                Phase::Full(f) => (f, false),
                _ => continue,
            };
            let (origin, inv_scale) = match fill.law {
                FillLaw::Time => (fill.start_time, 1.0 / fill.fill_time),
                FillLaw::Distance => (fill.start_path, 1.0 / fill.length),
            };
            let cds_base = p.full_drag_area() * fill.start_fraction;
            let cds_span = p.full_drag_area() * (fill.ratio - fill.start_fraction);
            cfg.terms.push(Term {
                chute: i,
                count: p.count,
                cds_base,
                cds_span,
                k: p.k,
                origin,
                inv_scale,
                law: fill.law,
                filling: filling.then_some(Shape {
                    a: fill.constants.a,
                    b: fill.constants.b,
                    b_int: fill.b_int,
                }),
                full: FullStage::new(cds_base, cds_span),
            });
        }
        let mut thrust_par = 0.0;
        let mut thrust_perp = 0.0;
        for imp in &self.impulses {
            thrust_par += imp.force * imp.angle.cos();
            thrust_perp -= imp.force * imp.angle.sin();
        }
        cfg.mass = mass;
        cfg.weight = mass * G;
        cfg.cds_store = m.store.cd * m.store.area;
        cfg.sum = Sum::of(cfg.cds_store, &cfg.terms);
        cfg.thrust_par = thrust_par;
        cfg.thrust_perp_accel = thrust_perp * (1.0 / mass);
        cfg.rate_term = m.added_mass_rate_term;
    }

    fn new_aux(&self) -> Aux {
        Aux {
            loads: vec![0.0; self.m.parachutes.len()],
            slack: vec![0.0; self.m.parachutes.len()],
            ..Default::default()
        }
    }

    /// `aux` as [`Sim::new_aux`] makes it, its vectors reused.
    fn reset_aux(&self, aux: &mut Aux) {
        let (mut loads, mut slack) = (std::mem::take(&mut aux.loads), std::mem::take(&mut aux.slack));
        loads.clear();
        loads.resize(self.m.parachutes.len(), 0.0);
        slack.clear();
        slack.resize(self.m.parachutes.len(), 0.0);
        *aux = Aux {
            loads,
            slack,
            ..Default::default()
        };
    }

    /// Fire every event due now and apply stage fulls, disreefs, fill starts and impulse
    /// ends, until nothing more is due at this instant. `full` is a canopy whose stage was
    /// found full by root finding (the distance law). True when the configuration of the
    /// stage table changed (a deploy, a release or a disreef).
    fn apply_instant(&mut self, forced: Option<usize>, full: Option<usize>) -> Result<bool> {
        let t = self.t;
        let mut config_changed = false;
        let mut fire_list = std::mem::take(&mut self.buf.fire_list);
        fire_list.clear();
        fire_list.extend(forced);
        if let Some(i) = full {
            self.chutes[i].stage_full(&self.m.parachutes[i], t, self.y[1]);
        }
        for _round in 0..=self.m.events.len() + 1 {
            // Stage fulls, disreefs and impulse ends first (they belong to the piece that
            // just ended).
            config_changed |= self.advance_stages();
            self.impulses.retain(|imp| !due(imp.end, t));
            // Events due, in (time, sequence) order.
            for (i, e) in self.events.iter().enumerate() {
                if e.fired.is_none() && !fire_list.contains(&i) {
                    if let Some(s) = e.scheduled {
                        if due(s, t) {
                            fire_list.push(i);
                        }
                    }
                    if let Some(h) = e.armed_height {
                        if self.y[1] <= h {
                            fire_list.push(i);
                        }
                    }
                }
            }
            fire_list.sort_by(|a, b| {
                let ta = self.events[*a].scheduled.unwrap_or(t);
                let tb = self.events[*b].scheduled.unwrap_or(t);
                ta.total_cmp(&tb).then(a.cmp(b))
            });
            let mut fired_any = false;
            for &i in &fire_list {
                config_changed |= self.fire(i)?;
                fired_any = true;
            }
            fire_list.clear();
            let started = self.start_fills();
            if !fired_any && !started {
                break;
            }
        }
        self.buf.fire_list = fire_list;
        Ok(config_changed)
    }

    /// Time-law stage fulls and disreefs due now. True when a disreef changed a stage.
    fn advance_stages(&mut self) -> bool {
        let (t, h, path) = (self.t, self.y[1], self.path());
        // The air speed a disreef starts its stage with (the environment only then: most
        // instants have none).
        let (m, track, y) = (self.m, self.track, self.y);
        let va = || air_speed::<N>(&env_at(m, track, &y), &y);
        let mut disreefed = false;
        for (c, p) in self.chutes.iter_mut().zip(&self.m.parachutes) {
            if let Phase::Filling(fill) = c.phase {
                if fill.full_at().is_some_and(|at| due(at, t)) {
                    c.stage_full(p, t, h);
                }
            }
            if c.disreef_time(p).is_some_and(|at| due(at, t)) {
                // The cutter fires: the next stage starts from the fraction reached so far.
                let Some(fill) = c.phase.fill().copied() else {
                    continue;
                };
                let f = match c.phase {
                    Phase::Full(_) => fill.ratio,
                    _ => fill.fraction(t, path),
                };
                c.start_stage(p, fill.stage + 1, t, f, va(), path);
                disreefed = true;
            }
        }
        disreefed
    }

    /// Fill starts (line stretch) due now. True when one started.
    fn start_fills(&mut self) -> bool {
        let t = self.t;
        let mut started = false;
        // The air speed, formed when a line stretch is due (most instants have none).
        let (m, track, y) = (self.m, self.track, self.y);
        let mut air_speed_now = None;
        let (h, path) = (self.y[1], self.path());
        for (c, p) in self.chutes.iter_mut().zip(&self.m.parachutes) {
            let Phase::Deployed {
                line_stretch,
                waiting_for_air,
            } = c.phase
            else {
                continue;
            };
            if !due(line_stretch, t) {
                continue;
            }
            let va = *air_speed_now.get_or_insert_with(|| air_speed::<N>(&env_at(m, track, &y), &y));
            if va < AIRFLOW_START * (1.0 - 1e-4) {
                // No airflow to inflate it (t_f = C√S/V0 would be unbounded): it waits
                // until the air speed reaches AIRFLOW_START.
                c.record.late_stretch.get_or_insert((t, va));
                c.phase = Phase::Deployed {
                    line_stretch,
                    waiting_for_air: true,
                };
                continue;
            }
            let ts = if waiting_for_air { t } else { line_stretch };
            c.record.fill_start = Some(ts);
            c.record.fill_start_altitude = Some(h);
            c.start_stage(p, 0, ts, 0.0, va, path);
            started = true;
        }
        started
    }

    /// Fire event `i` now. Returns true when it deployed or released something.
    fn fire(&mut self, i: usize) -> Result<bool> {
        let t = self.t;
        let speed = ground_speed::<N>(&self.y);
        self.events[i].fired = Some((t, self.y[1], speed));
        self.events[i].armed_height = None;
        let mut changed = false;
        for act in &self.m.events[i].actions {
            match *act {
                Action::Deploy {
                    parachute,
                    line_stretch_delay,
                } => {
                    let c = &mut self.chutes[parachute];
                    if !c.phase.attached() {
                        return Err(Error::DeployDetached {
                            time: t,
                            event: self.m.events[i].name.clone(),
                            parachute: self.m.parachutes[parachute].name.clone(),
                            released: c.record.release_time.unwrap_or(f64::NAN),
                        });
                    }
                    c.record.deploy_time = Some(t);
                    c.phase = Phase::Deployed {
                        line_stretch: t + line_stretch_delay,
                        waiting_for_air: false,
                    };
                    changed = true;
                }
                Action::Release { parachute } => {
                    let c = &mut self.chutes[parachute];
                    c.phase = Phase::Released;
                    c.record.release_time = Some(t);
                    changed = true;
                }
                Action::Impulse {
                    force,
                    duration,
                    angle,
                } => {
                    self.impulses.push(ActiveImpulse {
                        force,
                        angle,
                        end: t + duration,
                    });
                }
            }
        }
        for (j, e) in self.m.events.iter().enumerate() {
            if let Trigger::After { event, delay } = e.trigger {
                if event == i && self.events[j].scheduled.is_none() {
                    self.events[j].scheduled = Some(t + delay + 0.0);
                }
            }
        }
        Ok(changed)
    }

    /// Next breakpoint time after now.
    fn next_breakpoint(&self) -> f64 {
        let mut next = self.m.solver.max_time;
        let mut consider = |s: f64| {
            if s > self.t && s < next {
                next = s;
            }
        };
        for e in &self.events {
            if e.fired.is_none() {
                if let Some(s) = e.scheduled {
                    consider(s);
                }
            }
        }
        for (c, p) in self.chutes.iter().zip(&self.m.parachutes) {
            match &c.phase {
                Phase::Deployed { line_stretch, .. } => consider(*line_stretch),
                Phase::Filling(fill) => {
                    if let Some(at) = fill.full_at() {
                        consider(at);
                    }
                }
                _ => {}
            }
            if let Some(at) = c.disreef_time(p) {
                consider(at);
            }
        }
        for imp in &self.impulses {
            consider(imp.end);
        }
        next
    }

    /// Start a new stage if the configuration changed now (merging changes at one instant).
    fn note_stage(&mut self) {
        let m = self.m;
        // A change at the instant the last stage started replaces it (and its parts).
        let replace = self.stages.last().is_some_and(|last| last.start_time == self.t);
        let index = if replace {
            self.stages.len() - 1
        } else {
            self.stages.len()
        };
        if replace {
            self.stage_parts.retain(|(k, _)| *k != index);
        }
        // The attached canopies; the words are written at the end.
        let mut mass = m.store.mass;
        let mut cds = m.store.cd * m.store.area;
        for (i, (c, p)) in self.chutes.iter().zip(&m.parachutes).enumerate() {
            if !c.phase.attached() {
                continue;
            }
            mass += p.count * p.mass;
            let deployed = c.record.deploy_time.is_some();
            // A deployed canopy at its current stage's ratio (stage 0 until line stretch).
            let ratio = c.phase.fill().map_or(p.stage_ratio(0), |f| f.ratio);
            if deployed {
                cds += p.count * p.full_drag_area() * ratio;
            }
            self.stage_parts.push((
                index,
                StagePart {
                    chute: i,
                    deployed,
                    reefed: (ratio < 1.0).then_some(ratio),
                },
            ));
        }
        let vt = |h: f64| {
            let rho = m.atmosphere.density(h).map(|d| d.0).unwrap_or(f64::NAN);
            (2.0 * mass * G / (rho * cds)).sqrt()
        };
        let stage = Stage {
            number: self.stages.len() + 1,
            start_time: self.t,
            end_time: f64::NAN,
            start_altitude: self.y[1],
            configuration: String::new(),
            mass,
            drag_area: cds,
            terminal_velocity: vt(0.0),
            terminal_velocity_at_start: vt(self.y[1]),
        };
        if let Some(last) = self.stages.last_mut() {
            if replace {
                let number = last.number;
                *last = Stage { number, ..stage };
                return;
            }
            last.end_time = self.t;
        }
        self.stages.push(stage);
    }

    /// "pilot (deployed) + drag (packed) + store" for each stage; "drag (reefed 0.1)"; a
    /// cluster "3 × main (deployed)". One string per stage, written in place.
    fn describe_stages(&mut self) {
        use std::fmt::Write as _;
        for (k, st) in self.stages.iter_mut().enumerate() {
            let parts = || {
                self.stage_parts
                    .iter()
                    .filter(|(s, _)| *s == k)
                    .map(|(_, part)| part)
            };
            let words = &mut st.configuration;
            words.clear();
            // Room for the words (a name, a count and a ratio each), so the string is
            // allocated once.
            let room: usize = parts()
                .map(|part| self.m.parachutes[part.chute].name.len() + 48)
                .sum();
            words.reserve(room + "store".len());
            for part in parts() {
                let p = &self.m.parachutes[part.chute];
                if p.count > 1.0 {
                    let _ = write!(words, "{} × ", p.count);
                }
                let _ = match (part.deployed, part.reefed) {
                    (false, _) => write!(words, "{} (packed) + ", p.name),
                    (true, None) => write!(words, "{} (deployed) + ", p.name),
                    (true, Some(r)) => write!(words, "{} (reefed {r}) + ", p.name),
                };
            }
            words.push_str("store");
        }
    }

    /// Count the evaluation `aux` at `t` in the peaks of the load factor and of the loads of
    /// the piece's canopies with a stage in progress (filling or full): the terms of `cfg`, in
    /// canopy order ([`Sim::config_into`]; the phases do not change within a piece).
    fn update_peaks(&mut self, t: f64, aux: &Aux, cfg: &Config) {
        if aux.load_factor > self.peak_n.value {
            self.peak_n = Peak {
                value: aux.load_factor,
                time: t,
            };
        }
        let mass_now = cfg.mass;
        for term in &cfg.terms {
            let i = term.chute;
            let Some(c) = self.chutes.get_mut(i) else {
                continue;
            };
            c.record.sample(aux.loads[i], t, mass_now);
            let s = aux.slack[i];
            if s < 0.0 {
                c.record.slack_at(s, t);
            }
        }
    }

    fn row(&self, t: f64, y: &[f64; N], aux: &Aux, cfg: &Config, event: Option<String>) -> Row {
        let (cy, vy) = if N == PLANAR { (0.0, 0.0) } else { (y[IY], y[IVY]) };
        Row {
            time: t,
            x: y[0],
            y: cy,
            h: y[1],
            vx: y[2],
            vy,
            vh: y[3],
            speed: ground_speed::<N>(y),
            air_speed: aux.air_speed,
            angle_deg: trajectory_angle::<N>(y),
            density: aux.rho,
            mass: cfg.mass,
            drag_area: aux.cds,
            added_mass: aux.added_mass,
            loads: aux.loads.clone(),
            slack: aux.slack.iter().map(|s| *s < 0.0).collect(),
            load_factor: aux.load_factor,
            stage: self.stages.len(),
            event,
        }
    }

    fn run(self) -> Result<Flight> {
        Ok(self.run_inner()?.0)
    }

    fn run_inner(mut self) -> Result<(Flight, Vec<Sample>)> {
        let m = self.m;
        let settings = Settings {
            rtol: m.solver.rtol,
            atol: m.solver.atol,
            h_max: m.solver.max_step,
            h_min_rel: 1e-13,
            max_steps: m.solver.max_steps,
            ..Settings::default()
        };
        // The first stage: the configuration once the events at the release have fired.
        self.apply_instant(None, None)?;
        self.note_stage();
        // The labels of the trajectory's event rows (none without a trajectory).
        let mut last_event_names = if self.opts.trajectory {
            self.fired_now()
        } else {
            Vec::new()
        };
        let mut stop = Stop::Breakpoint;
        // The configuration and the evaluation are reused from piece to piece.
        let mut cfg = Config::default();
        let mut aux = Aux::default();
        // Every piece takes at least one accepted step, so the step limit bounds the pieces.
        for _piece in 0..=m.solver.max_steps {
            self.config_into(&mut cfg);
            let cfg = &cfg;
            let env = self.env();
            self.reset_aux(&mut aux);
            let t_next = self.next_breakpoint();
            // Right limit at the start of the piece.
            let mut dy = [0.0; N];
            rhs(cfg, &env, self.t, &self.y, &mut dy, &mut aux);
            self.check_aux(&aux)?;
            self.update_peaks(self.t, &aux, cfg);
            if self.opts.trajectory {
                self.piece_start_row(cfg, &aux, std::mem::take(&mut last_event_names));
            }
            if self.t > 0.0 && self.y[1] <= 0.0 {
                // An event root found within rounding of h = 0 (a height trigger at 1e-9 m):
                // the store is on the ground already, so this instant is the impact.
                if self.opts.trajectory {
                    let r = self.row(self.t, &self.y, &aux, cfg, Some("impact".into()));
                    self.rows.push(r);
                }
                stop = Stop::Ground;
                break;
            }
            self.segments += 1;
            let hover = is_retro(cfg) && self.air_speed(&self.y) <= stall_speed(m.solver.atol);
            let (t_stop, y_stop, why) = if hover {
                self.carried_step = None;
                self.hover(cfg, &env, t_next, &aux)
            } else {
                match m.solver.method {
                    // Issue 12 item 2, the stiffness hook: the last piece (fully open, nothing
                    // scheduled before the time limit), when it lasts long, runs DP5 watched for
                    // stiffness, and goes on with the stiffly stable Rosenbrock method once
                    // DP5's steps are limited by stability (`crate::rosenbrock`). Every other
                    // piece is DP5 alone.
                    Method::Dopri5 if t_next >= m.solver.max_time && long_descent(&self.y) => {
                        self.integrate_piece::<StiffSwitch<N>>(cfg, &env, settings, t_next, &mut aux)?
                    }
                    Method::Dopri5 => {
                        self.integrate_piece::<Dopri5<N>>(cfg, &env, settings, t_next, &mut aux)?
                    }
                    // Tsitouras 5(4) in place of DP5, the same hook included.
                    Method::Tsit5 if t_next >= m.solver.max_time && long_descent(&self.y) => {
                        self.integrate_piece::<StiffSwitch<N, Tsitouras54>>(
                            cfg, &env, settings, t_next, &mut aux,
                        )?
                    }
                    Method::Tsit5 => {
                        self.integrate_piece::<Tsit5<N>>(cfg, &env, settings, t_next, &mut aux)?
                    }
                    Method::Dop853 => {
                        self.integrate_piece::<Dop853<N>>(cfg, &env, settings, t_next, &mut aux)?
                    }
                }
            };
            self.t = t_stop;
            self.y = y_stop;
            stop = why;
            if why == Stop::Ground {
                break;
            }
            self.after_piece(why)?;
            if self.opts.trajectory {
                last_event_names = self.fired_now();
            }
        }
        if stop != Stop::Ground {
            return Err(Error::StepLimit {
                limit: m.solver.max_steps,
                time: self.t,
            });
        }
        let samples = std::mem::take(&mut self.samples);
        Ok((self.finish()?, samples))
    }

    /// The trajectory row at the start of a piece: at release, or labelled with the events
    /// that fired now (`names`); moves the next output time past now.
    fn piece_start_row(&mut self, cfg: &Config, aux: &Aux, names: Vec<String>) {
        let m = self.m;
        let label = if names.is_empty() {
            None
        } else {
            Some(names.join(","))
        };
        if label.is_some() || self.t == 0.0 {
            let r = self.row(self.t, &self.y, aux, cfg, label);
            self.rows.push(r);
        }
        if self.next_output <= self.t {
            self.next_output = (self.t / m.solver.output_interval).floor() * m.solver.output_interval
                + m.solver.output_interval;
        }
    }

    /// Apply what is due where a piece stopped (not at the ground).
    fn after_piece(&mut self, why: Stop) -> Result<()> {
        let m = self.m;
        let (forced, full) = match why {
            Stop::Ground | Stop::Knot => return Ok(()),
            Stop::Stall => {
                // Within the stall threshold of Va = 0: snap to the air's velocity; the
                // next piece hovers (the error is O(threshold²) in height).
                let w = self.wind_here(self.y[1]);
                self.y[2] = w[0];
                self.y[3] = 0.0;
                if N != PLANAR {
                    self.y[IVY] = w[1];
                }
                return Ok(());
            }
            Stop::Airflow => (None, None),
            Stop::Height(e) => (Some(e), None),
            Stop::StageFull(i) => (None, Some(i)),
            Stop::Breakpoint => {
                if self.t >= m.solver.max_time {
                    return Err(Error::TimeLimit {
                        limit: m.solver.max_time,
                        height: self.y[1],
                    });
                }
                (None, None)
            }
        };
        if self.apply_instant(forced, full)? {
            self.note_stage();
        }
        Ok(())
    }

    /// A piece at `Va = 0` under a backward thrust stronger than the weight (MODEL.md's û
    /// flips as soon as the store moves, so the thrust always opposes the motion): the
    /// Filippov solution is `Va ≡ 0` — the store moves with the air, `a = 0`, loads 0, load
    /// factor 1 — until the next breakpoint (the impulse's end at the latest).
    fn hover(&mut self, cfg: &Config, env: &Env, t_next: f64, aux: &Aux) -> (f64, [f64; N], Stop) {
        let (t0, y0) = (self.t, self.y);
        let w = self.wind_here(y0[1]);
        let _ = env;
        let at = |t: f64| {
            let mut y = y0;
            y[0] = y0[0] + w[0] * (t - t0);
            y[2] = w[0];
            y[3] = 0.0;
            if N != PLANAR {
                y[IY] = y0[IY] + w[1] * (t - t0);
                y[IVY] = w[1];
            }
            y
        };
        let mut still = aux.clone();
        still.ax = 0.0;
        still.ay = 0.0;
        still.ah = 0.0;
        still.air_speed = 0.0;
        still.load_factor = 1.0;
        still.loads.iter_mut().for_each(|l| *l = 0.0);
        still.slack.iter_mut().for_each(|l| *l = 0.0);
        self.update_peaks(t0, &still, cfg);
        self.update_peaks(t_next, &still, cfg);
        if self.opts.trajectory {
            let dt = self.m.solver.output_interval;
            let mut guard = 0usize;
            while self.next_output <= t_next && guard < 10_000_000 {
                let to = self.next_output;
                if to > t0 {
                    let r = self.row(to, &at(to), &still, cfg, None);
                    self.rows.push(r);
                }
                self.next_output += dt;
                guard += 1;
            }
        }
        match self.hovers.last_mut() {
            Some(last) if last.1 == t0 => last.1 = t_next,
            _ => self.hovers.push((t0, t_next)),
        }
        (t_next, at(t_next), Stop::Breakpoint)
    }

    /// Names of the events that fired at the current instant.
    fn fired_now(&self) -> Vec<String> {
        self.events
            .iter()
            .zip(&self.m.events)
            .filter(|(s, _)| s.fired.is_some_and(|f| f.0 == self.t))
            .map(|(_, e)| e.name.clone())
            .collect()
    }

    fn check_aux(&self, aux: &Aux) -> Result<()> {
        if aux.out_of_atmosphere {
            return Err(Error::OutOfAtmosphere {
                time: self.t,
                altitude: self.y[1] + self.m.atmosphere.ground_elevation(),
            });
        }
        Ok(())
    }

    /// Integrate one piece with a frozen configuration; return where and why it stopped.
    /// `aux` comes in holding the full evaluation at the start of the piece.
    #[inline(always)]
    fn integrate_piece<S: Stepper<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        settings: Settings,
        t_next: f64,
        aux: &mut Aux,
    ) -> Result<(f64, [f64; N], Stop)> {
        let m = self.m;
        let mut ode = self.start_integrator::<S>(cfg, env, settings, aux)?;
        // The per-piece vectors reuse the flight's buffers (no allocation after the first piece).
        let mut b = std::mem::take(&mut self.buf);
        self.prepare_buffers(cfg, aux, &mut b);
        let mut track = self.start_tracking(cfg, env, t_next, aux, &mut b.evals.aux);
        let grading = self.graded_start(settings.rtol);
        loop {
            if self.stats.steps + ode.work().steps >= m.solver.max_steps {
                return Err(Error::StepLimit {
                    limit: m.solver.max_steps,
                    time: ode.point().0,
                });
            }
            let (t_old, y_old, f_old) = ode.point();
            let t_step = grading.map_or(t_next, |g| g.step_end(t_old).min(t_next));
            // The step's dense output goes straight into the ring of the piece's steps (one
            // copy of it per step); aux is filled below at the point where this step ends (step
            // end or root).
            let dense = step_onto(&mut ode, t_step, cfg, env, aux, &mut track.steps)?;
            let (t_new, y_new, _) = ode.point();
            let root = self.earliest_root(
                cfg,
                env,
                &track.roots,
                &b.heights,
                dense,
                (t_old, &y_old),
                (t_new, &y_new),
            );
            let (t_end, y_end, stop) = match root {
                Some(root) => {
                    let start = (t_old, y_old, f_old);
                    let (tr, yr) =
                        land_on_root(&mut ode, cfg, env, aux, root, start, t_next, &mut track.steps)?;
                    (tr, yr, Some(root.1))
                }
                // `aux` already holds the full evaluation at (t_new, y_new).
                None => (t_new, y_new, (t_new >= t_next).then_some(Stop::Breakpoint)),
            };
            let last = stop.is_some();
            self.step_peaks(cfg, env, &mut b, &mut track, (t_old, t_end), last, aux);
            self.step_jerk(
                cfg,
                env,
                &mut track,
                (t_old, t_end),
                (&y_end, aux),
                last,
                &mut b.evals,
            );
            if self.sampling > 0 {
                self.sample_step(cfg, env, &b, &track, (t_old, &y_old), (t_end, &y_end));
            }
            if self.opts.trajectory {
                self.step_rows(cfg, env, &track.steps, t_old, (t_end, &y_end), stop, aux);
            }
            if let Some(why) = stop {
                self.stats = add(self.stats, ode.work());
                self.carried_step = ode.proposal();
                self.buf = b;
                return Ok((t_end, y_end, why));
            }
        }
    }

    /// The graded start of the fills in progress whose exponent `B` is not an integer, if
    /// any (see [`Grading`]): from the latest such stage start, its first step
    /// `t_f·rtol^(1/B)` (the smallest over those stages).
    fn graded_start(&self, rtol: f64) -> Option<Grading> {
        let mut g: Option<Grading> = None;
        for c in &self.chutes {
            let Phase::Filling(f) = &c.phase else { continue };
            if f.b_int.is_some() {
                continue;
            }
            let first = f.fill_time * rtol.powf(1.0 / f.constants.b);
            g = Some(match g {
                None => Grading {
                    start: f.start_time,
                    first,
                },
                Some(o) => Grading {
                    start: o.start.max(f.start_time),
                    first: o.first.min(first),
                },
            });
        }
        g
    }

    /// The integrator for a piece from the current point, whose `f(t, y)` is the caller's
    /// full evaluation in `aux` (same configuration); its stages are light.
    fn start_integrator<S: Stepper<N>>(
        &self,
        cfg: &Config,
        env: &Env,
        settings: Settings,
        aux: &mut Aux,
    ) -> Result<S> {
        let f0 = derivative(&self.y, aux);
        let mut probe = |t, y: &[f64; N], dy: &mut [f64; N]| rhs_light(cfg, env, t, y, dy, aux);
        // A stage filling from this instant changes the loads faster than the last piece's
        // steps saw: its piece estimates its first step afresh.
        let filling = cfg.terms.iter().any(|term| term.filling.is_some());
        let ode = match self.carried_step.filter(|_| !filling) {
            Some(h) => S::resume(settings, self.t, self.y, f0, h, &mut probe)?,
            None => S::start(settings, self.t, self.y, f0, &mut probe)?,
        };
        // A starting-step probe above the top only sizes the first step (with the density
        // at the top); the steps themselves reject such stages ([`StepRhs`]).
        aux.out_of_atmosphere = false;
        Ok(ode)
    }

    /// Fill the piece's buffers: the armed height triggers and the tracked quantities with
    /// their first samples (from `aux`, the full evaluation at the piece's start).
    fn prepare_buffers(&self, cfg: &Config, aux: &Aux, b: &mut Buffers<N>) {
        b.heights.clear();
        b.heights
            .extend(self.events.iter().enumerate().filter_map(|(i, e)| {
                if e.fired.is_none() {
                    e.armed_height.map(|h| (i, h))
                } else {
                    None
                }
            }));
        let nq = 1 + self.m.parachutes.len();
        b.tracked.clear();
        b.tracked.extend((0..nq).map(|q| Tracked {
            on: q == 0,
            hist: [f64::NEG_INFINITY, tracked_sample(aux, q)],
        }));
        for term in &cfg.terms {
            b.tracked[1 + term.chute].on = true;
        }
        // Room for a step's refinements (a few tens of times), allocated once per flight.
        b.evals.clear();
        b.evals.points.reserve(48);
    }

    /// What the step loop of a piece starting now carries; counts the jerk's right limit at
    /// the piece's start (a true value, not a chord).
    fn start_tracking<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        t_next: f64,
        aux: &Aux,
        scratch: &mut Aux,
    ) -> PieceTrack<D, N> {
        let t_piece = self.t;
        let f0 = derivative(&self.y, aux);
        let j0 = jerk_with(cfg, env, t_piece, &self.y, &f0, t_piece, t_next, scratch);
        if j0 > self.peak_jerk.value {
            self.peak_jerk = Peak {
                value: j0,
                time: t_piece,
            };
        }
        PieceTrack {
            t_piece,
            roots: PieceRoots {
                y_start: self.y,
                retro: is_retro(cfg),
                awaiting_air: self.chutes.iter().any(|c| {
                    matches!(
                        c.phase,
                        Phase::Deployed {
                            waiting_for_air: true,
                            ..
                        }
                    )
                }),
                stall: stall_speed(self.m.solver.atol),
            },
            steps: Ring::default(),
            prev_acc: [aux.ax, aux.ah, aux.ay],
            jhist: [f64::NEG_INFINITY, j0],
            chord: 0.0,
        }
    }

    /// The earliest root in the step from `(t_old, y_old)` to `(t_new, y_new)` with
    /// interpolant `dense`: the ground, the armed height triggers, the knots (either
    /// direction), distance-law stage fulls, the airflow and the stall thresholds. Returns its
    /// time, what it is and its level (a height or an air path; NaN for a speed).
    #[allow(clippy::too_many_arguments)]
    fn earliest_root<D: Interpolant<N>>(
        &self,
        cfg: &Config,
        env: &Env,
        track: &PieceRoots<N>,
        heights: &[(usize, f64)],
        dense: &D,
        (t_old, y_old): (f64, &[f64; N]),
        (t_new, y_new): (f64, &[f64; N]),
    ) -> Option<(f64, Stop, f64)> {
        let mut root: Option<(f64, Stop, f64)> = None;
        let mut consider = |g0: f64, g1: f64, comp: &dyn Fn(f64) -> f64, why: Stop, level: f64| {
            if (g0 > 0.0 && g1 <= 0.0) || (g0 < 0.0 && g1 >= 0.0) {
                let tr = ode::brent(comp, t_old, t_new, g0, g1, 1e-13 * t_new.abs().max(1.0), 200);
                if root.is_none_or(|(t0, _, _)| tr < t0) {
                    root = Some((tr, why, level));
                }
            }
        };
        consider(y_old[1], y_new[1], &|t| dense.component(t, 1), Stop::Ground, 0.0);
        for &(e, hk) in heights {
            consider(
                y_old[1] - hk,
                y_new[1] - hk,
                &|t| dense.component(t, 1) - hk,
                Stop::Height(e),
                hk,
            );
        }
        // Only a knot between the step's end heights (within 1 µm) can change sign over
        // it: found by binary search in the sorted knots, O(log n) per step.
        let (lo_h, hi_h) = (y_old[1].min(y_new[1]) - AT_ROW, y_old[1].max(y_new[1]) + AT_ROW);
        let lo = self.knots.partition_point(|&k| k < lo_h);
        let hi = self.knots.partition_point(|&k| k <= hi_h).max(lo);
        for &hk in &self.knots[lo..hi] {
            let g0 = if (y_old[1] - hk).abs() < AT_ROW {
                knot_side(&track.y_start, hk) * AT_ROW
            } else {
                y_old[1] - hk
            };
            consider(g0, y_new[1] - hk, &|t| dense.component(t, 1) - hk, Stop::Knot, hk);
        }
        let va = |y: &[f64; N]| air_speed::<N>(env, y);
        // Distance-law stages fill until σ − σ(t_k) = ℓ_k: (σ − σ_k)/ℓ_k − 1 crosses 0.
        if N != PLANAR {
            for term in cfg
                .terms
                .iter()
                .filter(|t| t.filling.is_some() && t.law == FillLaw::Distance)
            {
                let g = |s: f64| (s - term.origin) * term.inv_scale - 1.0;
                consider(
                    g(y_old[IS]),
                    g(y_new[IS]),
                    &|t| g(dense.component(t, IS)),
                    Stop::StageFull(term.chute),
                    term.origin + 1.0 / term.inv_scale,
                );
            }
        }
        // The airflow and stall thresholds, in that order (most pieces have neither: the
        // closure is formed only for those that have one).
        if track.awaiting_air || track.retro {
            let mut speed = |threshold: f64, why: Stop| {
                consider(
                    va(y_old) - threshold,
                    va(y_new) - threshold,
                    &|t| va(&dense.at(t)) - threshold,
                    why,
                    f64::NAN,
                );
            };
            if track.awaiting_air {
                speed(AIRFLOW_START, Stop::Airflow);
            }
            if track.retro {
                speed(track.stall, Stop::Stall);
            }
        }
        root
    }

    /// Count the step ending at `t_end` in the peaks of the loads and the load factor: the
    /// values at its end (in `aux`), then each local maximum of a quantity's samples, refined
    /// by Brent's method on the dense output of the steps beside it. The piece's ends count as
    /// neighbours of −∞, so a maximum inside the first or the last step is refined too.
    #[allow(clippy::too_many_arguments)]
    fn step_peaks<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        b: &mut Buffers<N>,
        track: &mut PieceTrack<D, N>,
        (t_old, t_end): (f64, f64),
        last: bool,
        aux: &Aux,
    ) {
        let mass = cfg.mass;
        self.update_peaks(t_end, aux, cfg);
        b.evals.clear();
        let prev = track.prev_acc;
        let da2 = (aux.ax - prev[0]).powi(2) + (aux.ah - prev[1]).powi(2);
        let da2 = if N == PLANAR {
            da2
        } else {
            da2 + (aux.ay - prev[2]).powi(2)
        };
        track.chord = da2.sqrt() / (t_end - t_old).max(1e-300);
        track.prev_acc = [aux.ax, aux.ah, aux.ay];
        // The step's dense output is the ring's newest already ([`step_onto`]).
        let steps = &track.steps;
        const NONE: f64 = f64::NEG_INFINITY;
        for (q, tracked) in b.tracked.iter_mut().enumerate() {
            if !tracked.on {
                continue;
            }
            let [a, c0] = tracked.hist;
            let c = tracked_sample(aux, q);
            tracked.hist = [c0, c];
            // `c0` is the sample at t_old, between the previous step (if any) and this one.
            if is_local_max(a, c0, c) && c0 + spread(a, c0, c) >= self.running_peak(q) {
                let lo = steps.get(1).map_or(t_old, |d| d.span().0);
                self.refine_sample(cfg, env, steps, q, (lo, t_end), None, &mut b.evals, mass);
            }
            // `c`, the left limit at the piece's end, rising into it.
            if last && is_local_max(c0, c, NONE) && c + spread(c0, c, NONE) >= self.running_peak(q) {
                self.refine_sample(cfg, env, steps, q, (t_old, t_end), Some(c), &mut b.evals, mass);
            }
        }
    }

    /// Count the step in the jerk's peak: the chord `|Δa|/Δt` of each step is its sample (a
    /// lower bound of the jerk in the step, hence the wide gate); the previous step's chord,
    /// when a local maximum, is refined over that step and both neighbours; the piece's last
    /// step adds the true jerk at its end (its left limit).
    #[allow(clippy::too_many_arguments)]
    fn step_jerk<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        track: &mut PieceTrack<D, N>,
        (t_old, t_end): (f64, f64),
        (y_end, aux): (&[f64; N], &Aux),
        last: bool,
        evals: &mut Evals<N>,
    ) {
        const NONE: f64 = f64::NEG_INFINITY;
        let (steps, t_piece, chord) = (&track.steps, track.t_piece, track.chord);
        let [ja, jb] = track.jhist;
        let piece_lo = |d: Option<&D>| d.map_or(t_old, |d| d.span().0);
        if is_local_max(ja, jb, chord) && jb + 2.0 * spread(ja, jb, chord) >= self.peak_jerk.value {
            let lo = piece_lo(steps.get(0).or(steps.get(1)));
            self.refine_jerk(cfg, env, steps, (lo, t_end), None, t_piece, evals);
        }
        if last {
            let f_end = derivative(y_end, aux);
            let je = jerk_with(cfg, env, t_end, y_end, &f_end, t_piece, t_end, &mut evals.aux);
            if je > self.peak_jerk.value {
                self.peak_jerk = Peak {
                    value: je,
                    time: t_end,
                };
            }
            if is_local_max(jb, chord, je) && chord + 2.0 * spread(jb, chord, je) >= self.peak_jerk.value {
                let lo = piece_lo(steps.get(1));
                self.refine_jerk(cfg, env, steps, (lo, t_end), None, t_piece, evals);
            }
            if is_local_max(chord, je, NONE) && je + 2.0 * spread(chord, je, NONE) >= self.peak_jerk.value {
                self.refine_jerk(cfg, env, steps, (t_old, t_end), Some(je), t_piece, evals);
            }
        }
        track.jhist = [jb, chord];
    }

    /// The dense-output samples of one step ([`fly_sampled`]): `sampling + 1` points, its ends
    /// from the exact states.
    #[allow(clippy::too_many_arguments)]
    fn sample_step<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        b: &Buffers<N>,
        track: &PieceTrack<D, N>,
        (t_old, y_old): (f64, &[f64; N]),
        (t_end, y_end): (f64, &[f64; N]),
    ) {
        // The step's dense output: the ring's newest (after a step the ring is never empty).
        let Some(dense) = track.steps.newest() else {
            return;
        };
        let n = self.sampling;
        let mut scratch = self.new_aux();
        for j in 0..=n {
            let t = if j == n {
                t_end
            } else {
                t_old + (t_end - t_old) * j as f64 / n as f64
            };
            let y = match j {
                0 => *y_old,
                _ if j == n => *y_end,
                _ => dense.at(t),
            };
            let mut dy = [0.0; N];
            rhs(cfg, env, t, &y, &mut dy, &mut scratch);
            let loads = (0..self.m.parachutes.len())
                .map(|i| {
                    if b.tracked[1 + i].on {
                        scratch.loads[i]
                    } else {
                        0.0
                    }
                })
                .collect();
            let load_factor = scratch.load_factor;
            let jerk = jerk_at(cfg, env, t, &y, track.t_piece, t_end, &mut scratch);
            self.samples.push(Sample {
                time: t,
                loads,
                load_factor,
                jerk,
            });
        }
    }

    /// Trajectory rows at the output interval inside the step, and the impact row.
    #[allow(clippy::too_many_arguments)]
    fn step_rows<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        steps: &Ring<D>,
        t_old: f64,
        (t_end, y_end): (f64, &[f64; N]),
        stop: Option<Stop>,
        aux: &Aux,
    ) {
        let dt = self.m.solver.output_interval;
        let mut guard = 0usize;
        while self.next_output <= t_end && guard < 10_000_000 {
            let to = self.next_output;
            if to > t_old {
                // The step's dense output: the ring's newest (never empty after a step).
                let Some(yy) = steps.newest().map(|d| d.at(to)) else {
                    break;
                };
                let mut a2 = self.new_aux();
                let mut dy = [0.0; N];
                rhs(cfg, env, to, &yy, &mut dy, &mut a2);
                let r = self.row(to, &yy, &a2, cfg, None);
                self.rows.push(r);
            }
            self.next_output += dt;
            guard += 1;
        }
        if stop == Some(Stop::Ground) {
            let r = self.row(t_end, y_end, aux, cfg, Some("impact".into()));
            self.rows.push(r);
        }
    }

    /// The running peak of quantity `q` (0: load factor, `1 + i`: parachute `i`'s load).
    fn running_peak(&self, q: usize) -> f64 {
        if q == 0 {
            self.peak_n.value
        } else {
            // The stage's running peak: a stage's peak is a supremum too (for an unreefed
            // canopy it is the canopy's).
            self.chutes[q - 1]
                .record
                .stage_peak
                .map_or(f64::NEG_INFINITY, |p| p.value)
        }
    }

    /// Maximise quantity `q` on `[lo, hi]` over the dense output of `steps` and keep the
    /// maximum if it beats the running peak. The end points are samples already counted;
    /// `rising = Some(g(hi))` when the quantity rises into `hi` (the piece's end), whose
    /// maximum is then first looked for at that end ([`crate::roots::maximize_to_end`]).
    #[allow(clippy::too_many_arguments)]
    fn refine_sample<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        steps: &Ring<D>,
        q: usize,
        (lo, hi): (f64, f64),
        rising: Option<f64>,
        evals: &mut Evals<N>,
        mass: f64,
    ) {
        if hi <= lo {
            return;
        }
        let steps = steps.newest_first();
        let g = |t| {
            let i = evals.at(cfg, env, &steps, t);
            quantity_of::<N>(cfg, &evals.points[i].2, q)
        };
        // Near a smooth maximum the value's error is quadratic in the abscissa's: 1e-4 of the
        // interval leaves ~1e-8 relative.
        let (tq, vq) = maximize_in(g, (lo, hi), rising, 1e-4 * (hi - lo), 100);
        if q == 0 {
            if vq > self.peak_n.value {
                self.peak_n = Peak { value: vq, time: tq };
            }
        } else {
            self.chutes[q - 1].record.sample(vq, tq, mass);
        }
    }

    /// Maximise the jerk `|da/dt|` ([`jerk_at`]) inside `[lo, hi]` over the dense output of
    /// `steps`; `t_piece` is the start of the piece and `hi` never passes its end; `rising`
    /// as in [`Sim::refine_sample`] (the jerk's left limit at the piece's end).
    #[allow(clippy::too_many_arguments)]
    fn refine_jerk<D: Interpolant<N>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        steps: &Ring<D>,
        (lo, hi): (f64, f64),
        rising: Option<f64>,
        t_piece: f64,
        evals: &mut Evals<N>,
    ) {
        if hi <= lo {
            return;
        }
        // The piece's own ends are evaluated by the caller, from the exact states there (the
        // interpolant's state at a root may sit on the other side of a wind-table knot).
        let steps = steps.newest_first();
        // [`jerk_at`] with the state and `f(t, y)` from the step's evaluations.
        let j = |t: f64| {
            let i = evals.at(cfg, env, &steps, t);
            let (_, y, p) = &evals.points[i];
            let (y, f) = (*y, flow(y, p));
            jerk_with(cfg, env, t, &y, &f, t_piece, hi, &mut evals.aux)
        };
        // 1e-3 of the window: the value is off by ~1e-6 relative (quadratic near a maximum).
        let best = maximize_in(j, (lo, hi), rising, 1e-3 * (hi - lo), 60);
        if best.1 > self.peak_jerk.value {
            self.peak_jerk = Peak {
                value: best.1,
                time: best.0,
            };
        }
    }

    fn finish(mut self) -> Result<Flight> {
        let m = self.m;
        if let Some(last) = self.stages.last_mut() {
            last.end_time = self.t;
        }
        self.describe_stages();
        for c in &mut self.chutes {
            c.record.close_stage();
        }
        let impact = self.impact();
        let parachutes = self
            .chutes
            .iter()
            .zip(&m.parachutes)
            .map(|(c, p)| parachute_report(c, p))
            .collect();
        let events = self.event_reports();
        let notes = self.notes();
        let summary = Summary {
            name: m.name.clone(),
            release_altitude: m.release.altitude,
            impact,
            parachutes,
            peak_load_factor: self.peak_n.value,
            peak_load_factor_time: self.peak_n.time,
            peak_jerk: self.peak_jerk.value,
            peak_jerk_time: self.peak_jerk.time,
            events,
            stages: std::mem::take(&mut self.stages),
            solver: SolverReport::new(
                m.solver.method,
                &self.stats,
                self.segments,
                m.solver.rtol,
                m.solver.atol,
            ),
            notes,
        };
        let trajectory = if self.opts.trajectory {
            Some(Trajectory {
                parachute_names: m.parachutes.iter().map(|p| p.name.clone()).collect(),
                rows: std::mem::take(&mut self.rows),
            })
        } else {
            None
        };
        Ok(Flight { summary, trajectory })
    }

    /// What the summary says about each event: fired (when, where, how fast) or why not.
    fn event_reports(&self) -> Vec<EventReport> {
        let m = self.m;
        self.events
            .iter()
            .zip(&m.events)
            .enumerate()
            .map(|(i, (s, e))| EventReport {
                name: e.name.clone(),
                fired: s.fired.is_some(),
                time: s.fired.map(|f| f.0),
                altitude: s.fired.map(|f| f.1),
                velocity: s.fired.map(|f| f.2),
                not_fired_because: if s.fired.is_some() {
                    None
                } else {
                    Some(self.why_not(i))
                },
            })
            .collect()
    }

    /// The summary's notes: what the model leaves out, slack risers, an unbounded jerk, late
    /// line stretches, hovers, the rate term switched off.
    fn notes(&self) -> Vec<String> {
        let m = self.m;
        let mut notes = vec![
            "snatch force is not modelled: the model has no line elasticity".to_string(),
            "peak loads and load factor are suprema over the flight, left limits included".to_string(),
        ];
        for (c, p) in self.chutes.iter().zip(&m.parachutes) {
            if let Some(sp) = c.record.slack {
                let (t0, t1, lo) = (sp.first, sp.last, sp.lowest);
                notes.push(format!(
                    "{}: slack risers: the load formula (eq. 5) went negative, down to {lo:.1} N, \
                     between t = {t0:.4} s and {t1:.4} s; risers carry tension only, so the load is \
                     reported as 0 there (trajectory column slack_{})",
                    p.name, p.name
                ));
            }
        }
        for (c, p) in self.chutes.iter().zip(&m.parachutes) {
            for (k, st) in c.record.stages.iter().enumerate() {
                let f = p.stage_filling(k);
                if !stage_jerk_unbounded(st.start_fraction, f.a, f.b, m.added_mass_rate_term) {
                    continue;
                }
                let stage = if p.stage_count() > 1 {
                    format!(" (stage {k})")
                } else {
                    String::new()
                };
                notes.push(if st.start_fraction == 0.0 {
                    format!(
                        "peak_jerk: the jerk is unbounded at the start of filling of {}{stage} \
                         (B = {} < 4/3 with the added-mass rate term: d(ṁ_a·Va)/dt grows like \
                         τ^(3B/2 − 2)); peak_jerk is the largest value found, not a supremum",
                        p.name, f.b
                    )
                } else {
                    format!(
                        "peak_jerk: the jerk is unbounded at the start of stage {k} of {} \
                         (B = {} < 2 from an open fraction {:.4} with the added-mass rate term: \
                         d(ṁ_a·Va)/dt grows like τ^(B − 2)); peak_jerk is the largest value found, \
                         not a supremum",
                        p.name, f.b, st.start_fraction
                    )
                });
            }
        }
        for (c, p) in self.chutes.iter().zip(&m.parachutes) {
            if let Some((t0, v)) = c.record.late_stretch {
                notes.push(match c.record.fill_start {
                    Some(ts) => format!(
                        "{}: line stretch at t = {t0:.4} s came at an air speed of {v:.3} m/s: \
                         filling (t_f = C√S/V0) started when the air speed reached \
                         {AIRFLOW_START} m/s, at t = {ts:.4} s",
                        p.name
                    ),
                    _ => format!(
                        "{}: line stretch at t = {t0:.4} s came at an air speed of {v:.3} m/s; \
                         it never reached {AIRFLOW_START} m/s, so the canopy never filled",
                        p.name
                    ),
                });
            }
        }
        for &(t0, t1) in &self.hovers {
            notes.push(format!(
                "the air speed reached 0 at t = {t0:.4} s under a backward thrust stronger than the \
                 weight: the store moved with the air (û flips with any motion, so the thrust holds \
                 Va = 0) until t = {t1:.4} s"
            ));
        }
        if !m.added_mass_rate_term {
            notes.push("added-mass rate term off (the paper's eq. 10)".into());
        }
        notes
    }

    /// The touchdown: speeds, angle and the landing point in the track and the east/north
    /// frames (MODEL.md, *Frame and state*).
    fn impact(&self) -> Impact {
        let y = self.y;
        let (x, cy) = (y[0], if N == PLANAR { 0.0 } else { y[IY] });
        let psi = self.m.release.heading;
        let (east, north) = (x * psi.sin() + cy * psi.cos(), x * psi.cos() - cy * psi.sin());
        let range = x.hypot(cy);
        Impact {
            time: self.t,
            velocity: ground_speed::<N>(&y),
            vertical_velocity: y[3],
            descent_rate: -y[3],
            horizontal_velocity: y[2],
            air_speed: self.air_speed(&y),
            angle_deg: trajectory_angle::<N>(&y),
            range,
            downrange: x,
            crossrange: cy,
            east,
            north,
            bearing: (range > 0.0).then(|| east.atan2(north).to_degrees().rem_euclid(360.0)),
        }
    }

    fn why_not(&self, i: usize) -> String {
        let e = &self.m.events[i];
        match e.trigger {
            Trigger::Time(t) => format!("its time {t} s is after impact at {:.3} s", self.t),
            Trigger::HeightBelow(h) => format!("the store never descended to {h} m"),
            Trigger::After { event, delay } => match self.events[event].fired {
                Some((tp, _, _)) => format!(
                    "{delay} s after {:?} (t = {} s) is after impact at {:.3} s",
                    self.m.events[event].name,
                    tp + delay,
                    self.t
                ),
                None => format!("it waits for {:?}, which never fired", self.m.events[event].name),
            },
        }
    }
}

/// What a piece's step loop carries from step to step.
struct PieceTrack<D, const N: usize> {
    /// Start of the piece.
    t_piece: f64,
    /// What [`Sim::earliest_root`] needs besides the step (a field of its own, borrowed
    /// beside the ring that holds the step's dense output).
    roots: PieceRoots<N>,
    /// The dense outputs of the last three steps (the newest the current step's, from
    /// [`step_onto`]).
    steps: Ring<D>,
    /// `(ax, ah, ay)` at the last step end.
    prev_acc: [f64; 3],
    /// The jerk's last two samples (the piece's start value, then step chords).
    jhist: [f64; 2],
    /// The chord `|Δa|/Δt` of the last step.
    chord: f64,
}

/// The piece's constants of the root search ([`Sim::earliest_root`]).
struct PieceRoots<const N: usize> {
    /// State at the start of the piece.
    y_start: [f64; N],
    /// A backward thrust above the weight ([`is_retro`]): the stall threshold is a root.
    retro: bool,
    /// A canopy waits for airflow: the airflow threshold is a root.
    awaiting_air: bool,
    /// [`stall_speed`] of the solver's `atol`.
    stall: f64,
}

/// Quantity `q` of an evaluation: the load factor (`q = 0`) or parachute `q − 1`'s load.
fn tracked_sample(aux: &Aux, q: usize) -> f64 {
    if q == 0 {
        aux.load_factor
    } else {
        aux.loads[q - 1]
    }
}

/// The side of knot `k` the piece starting at `y_start` is on: within [`AT_ROW`] (1 µm) of a
/// knot the store is on it (just stopped there), and its side is the one it is moving to, so
/// the knot is not found again (the rule by which the piece's wind [`Band`] is chosen).
fn knot_side<const N: usize>(y_start: &[f64; N], k: f64) -> f64 {
    let g = y_start[1] - k;
    if g.abs() < AT_ROW {
        if y_start[3] < 0.0 {
            -1.0
        } else {
            1.0
        }
    } else {
        g.signum()
    }
}

/// One accepted step of `ode` to at most `t_end` with [`StepRhs`]. A step that fails after
/// its attempts probed above the atmosphere's top (shrinking did not keep them below it: the
/// store climbs out) is [`Error::OutOfAtmosphere`] at the last accepted point.
fn step_within_atmosphere<S: Stepper<N>, const N: usize>(
    ode: &mut S,
    t_end: f64,
    cfg: &Config,
    env: &Env,
    aux: &mut Aux,
) -> Result<S::Dense> {
    let step = ode.step(t_end, &mut StepRhs::new(cfg, env, aux));
    let outside = std::mem::take(&mut aux.out_of_atmosphere);
    step.map_err(|e| step_error(ode, env, e, outside))
}

/// [`step_within_atmosphere`] into `ring`: the step's dense output is moved into the ring's
/// next slot straight from the stepper's result (not copied through the caller's frames) and
/// a reference to it returned.
#[inline(always)]
fn step_onto<'r, S: Stepper<N>, const N: usize>(
    ode: &mut S,
    t_end: f64,
    cfg: &Config,
    env: &Env,
    aux: &mut Aux,
    ring: &'r mut Ring<S::Dense>,
) -> Result<&'r S::Dense> {
    let step = ode.step(t_end, &mut StepRhs::new(cfg, env, aux));
    let outside = std::mem::take(&mut aux.out_of_atmosphere);
    match step {
        Ok(d) => Ok(ring.push(d)),
        Err(e) => Err(step_error(ode, env, e, outside)),
    }
}

/// The error of a failed step: [`Error::OutOfAtmosphere`] at the last accepted point when its
/// attempts probed above the atmosphere's top (`outside`), else the integrator's.
#[cold]
fn step_error<S: Stepper<N>, const N: usize>(ode: &S, env: &Env, e: ode::OdeError, outside: bool) -> Error {
    if outside {
        let (time, y, _) = ode.point();
        Error::OutOfAtmosphere {
            time,
            altitude: y[1] + env.atm.ground_elevation(),
        }
    } else {
        e.into()
    }
}

/// The graded start of a fill with a fractional exponent `B`.
///
/// The right-hand side holds `dS*/dτ = A·B·τ^(B−1) + …`, which for a fractional `B` is not
/// smooth at the stage's start `τ = 0` (for `1 < B < 2` its derivative is unbounded there).
/// An embedded Runge–Kutta pair's error estimate assumes a smooth right-hand side: on a step
/// from `τ = 0` both of its solutions carry an error of order `h^B`, and their difference
/// can understate it by orders of magnitude (a random sweep found a disreefed stage with
/// `B = 1.41` whose peak load came out 6e-5 from the reference at rtol 1e-6, where the
/// estimate had accepted the step). The remedy is the classical graded mesh: the first step
/// is `t_f·rtol^(1/B)`, so that its `h^B` error is of the order of the tolerance, and every
/// later step is at most the time since the stage started, so that the singular point lies
/// at least one step length behind each step and the estimate sees a smooth function
/// again (the error and its estimate then scale alike). The steps may double while the
/// controller allows; integer exponents (the paper's 2 and 3) are smooth and not graded.
#[derive(Debug, Clone, Copy)]
struct Grading {
    /// The latest start `t_k` of a graded stage (s).
    start: f64,
    /// The first step (s).
    first: f64,
}

impl Grading {
    /// Where a step from `t` may end at the latest.
    fn step_end(&self, t: f64) -> f64 {
        t + (t - self.start).max(self.first)
    }
}

/// Land on a root found in the step from `start = (t_old, y_old, f_old)`: redo the step from
/// its start to the root with the error-controlled 5th-order formula (the interpolant, 4th
/// order, locates the root; the step gives the state there — restarting from the interpolant
/// would carry its larger error into the rest of the flight). The interpolant's error leaves
/// the redone height off the level by up to its own error (µm to mm at loose tolerances):
/// Newton steps on `t` (`dh/dt = vh`), each a second-order Taylor step of the state over the
/// tiny correction, bring it within 1 nm. Leaves `aux` holding the full evaluation at the
/// returned point. A distance-law stage full lies inside a step that straddles the kink of
/// `S*` at `τ = 1`, whose interpolant is poor there: the redone step's replaces the step's
/// own in `steps` (the ring's newest).
#[allow(clippy::too_many_arguments)]
fn land_on_root<S: Stepper<N>, const N: usize>(
    ode: &mut S,
    cfg: &Config,
    env: &Env,
    aux: &mut Aux,
    (tr0, why, level): (f64, Stop, f64),
    (t_old, y_old, f_old): (f64, [f64; N], [f64; N]),
    t_next: f64,
    steps: &mut Ring<S::Dense>,
) -> Result<(f64, [f64; N])> {
    let mut tr = tr0;
    ode.rewind(t_old, y_old, f_old);
    let stage_full = matches!(why, Stop::StageFull(_));
    let mut redone = false;
    for _ in 0..1000 {
        if ode.point().0 >= tr {
            break;
        }
        let d = step_within_atmosphere(ode, tr, cfg, env, aux)?;
        if stage_full {
            // The redo may take several steps: the earlier ones join the ring (the first
            // replaces the step's own, the ring's newest).
            if d.span().0 > t_old {
                steps.push(d);
            } else {
                steps.replace_newest(d);
            }
        }
        redone = true;
    }
    let mut yr = ode.point().1;
    let mut polished = false;
    if level.is_finite() {
        // The level is a height, or (a distance-law stage full) an air path.
        let ic = if stage_full { IS } else { 1 };
        for _ in 0..4 {
            let g = yr[ic] - level;
            let rate = if ic == 1 { yr[3] } else { air_speed::<N>(env, &yr) };
            if g.abs() <= 1e-9 || rate == 0.0 {
                break;
            }
            let dt = -g / rate;
            if !(dt.abs() <= 1e-2 && tr + dt > t_old && tr + dt <= t_next) {
                break;
            }
            let mut f = [0.0; N];
            rhs_light(cfg, env, tr, &yr, &mut f, aux);
            yr = taylor(&yr, &f, dt);
            tr += dt;
            polished = true;
        }
    }
    if !redone || polished {
        let mut dy = [0.0; N];
        rhs(cfg, env, tr, &yr, &mut dy, aux);
    }
    Ok((tr, yr))
}

/// Whether a piece starting at `y` lasts at least [`crate::rosenbrock::LONG_PIECE`] before the
/// ground: the height over the descent rate, a lower bound while the descent slows (fully open).
fn long_descent<const N: usize>(y: &[f64; N]) -> bool {
    y[1] >= crate::rosenbrock::LONG_PIECE * y[3].abs()
}

/// The air speed a canopy needs to start filling (m/s). Below it the time law's
/// `t_f = C√S/V0` is unbounded (a release from rest with an immediate deploy): line stretch
/// then waits for this air speed, located by root finding.
pub const AIRFLOW_START: f64 = 1.0;

/// A backward thrust stronger than the weight: `Σ F cos δ < −m g`, so that at small `Va` the
/// air speed decreases whatever the direction `û` (a∥ < 0) and reaches 0 in finite time.
fn is_retro(cfg: &Config) -> bool {
    cfg.thrust_par < -cfg.mass * G
}

/// The air speed below which a retro piece counts as stopped: `√atol` m/s (1 mm/s at the
/// default), so that snapping to `Va = 0` moves the height by O(atol).
fn stall_speed(atol: f64) -> f64 {
    atol.sqrt().min(1e-2)
}

/// The jerk has no supremum when a canopy that started filling has `A > 0` and `1 ≤ B < 4/3`
/// and the rate term is on: `ṁ_a ∝ (CdS)^{1/2}·d(CdS)/dt ∝ τ^{3B/2 − 1}`, whose derivative
/// `∝ τ^{3B/2 − 2}` is unbounded as `τ → 0+`.
pub fn jerk_unbounded(fill_started: bool, a: f64, b: f64, rate_term: bool) -> bool {
    fill_started && stage_jerk_unbounded(0.0, a, b, rate_term)
}

/// [`jerk_unbounded`] for one stage that started from the open fraction `f_k`: from `f_k = 0`
/// the same `1 ≤ B < 4/3`; from `f_k > 0` (a disreefed stage) `(CdS)^{1/2}` no longer vanishes
/// at `τ = 0`, so `ṁ_a ∝ d(CdS)/dt ∝ τ^{B − 1}` and its derivative `∝ τ^{B − 2}` is unbounded
/// for `1 < B < 2` (a random sweep found the note missing there, and a finite sample of the
/// unbounded jerk reported as its supremum).
pub fn stage_jerk_unbounded(start_fraction: f64, a: f64, b: f64, rate_term: bool) -> bool {
    let rough = if start_fraction == 0.0 {
        (1.0..4.0 / 3.0).contains(&b)
    } else {
        b > 1.0 && b < 2.0
    };
    rate_term && a > 0.0 && rough
}

/// The maximum of `g` on `[lo, hi]`: Brent's method ([`ode::maximize`]), or, where `g` rises
/// into `hi` with the known value `rising = Some(g(hi))`, [`crate::roots::maximize_to_end`]
/// (the end first).
fn maximize_in<G: FnMut(f64) -> f64>(
    g: G,
    (lo, hi): (f64, f64),
    rising: Option<f64>,
    tol: f64,
    max_iter: usize,
) -> (f64, f64) {
    match rising {
        Some(g_hi) => crate::roots::maximize_to_end(g, lo, hi, g_hi, tol, max_iter),
        None => ode::maximize(g, lo, hi, tol, max_iter),
    }
}

/// `b` is a local maximum of the samples `a, b, c` (`−∞` stands for "no neighbour").
fn is_local_max(a: f64, b: f64, c: f64) -> bool {
    // The comparisons first (a rising or falling sequence fails one of them at once).
    b >= c && b >= a && (b > a || b > c) && b.is_finite()
}

/// How much the samples around `b` vary: a bound of how far a smooth maximum between them
/// can rise above `b`.
fn spread(a: f64, b: f64, c: f64) -> f64 {
    let d = |x: f64| if x.is_finite() { (b - x).abs() } else { 0.0 };
    d(a) + d(c)
}

/// The dense outputs of the last three steps of a piece, kept in place (a push overwrites
/// the oldest; nothing is shifted).
#[derive(Debug, Clone, Copy)]
struct Ring<D> {
    slots: [Option<D>; 3],
    /// The slot of the oldest entry, where the next push goes.
    head: usize,
}

impl<D> Default for Ring<D> {
    fn default() -> Self {
        Self {
            slots: [None, None, None],
            head: 0,
        }
    }
}

impl<D> Ring<D> {
    /// Add the newest step, dropping the oldest; returns it.
    #[inline(always)]
    fn push(&mut self, d: D) -> &D {
        let slot = &mut self.slots[self.head];
        self.head = if self.head == 2 { 0 } else { self.head + 1 };
        slot.insert(d)
    }

    /// Replace the newest step (none yet: add it).
    fn replace_newest(&mut self, d: D) {
        let newest = if self.head == 0 { 2 } else { self.head - 1 };
        match &mut self.slots[newest] {
            Some(slot) => *slot = d,
            None => {
                self.push(d);
            }
        }
    }

    /// The newest step.
    fn newest(&self) -> Option<&D> {
        self.get(2)
    }

    /// Entry `i`: 0 the oldest, 2 the newest.
    fn get(&self, i: usize) -> Option<&D> {
        self.slots[(self.head + i) % 3].as_ref()
    }

    /// The entries newest first (the empty slots last).
    fn newest_first(&self) -> [Option<&D>; 3] {
        let mut out = [None; 3];
        let mut n = 0;
        for i in (0..3).rev() {
            if let Some(d) = self.get(i) {
                out[n] = Some(d);
                n += 1;
            }
        }
        out
    }
}

/// The state at `t` from whichever of the steps' dense outputs covers it (newest first).
fn state_at<const N: usize, D: Interpolant<N>>(steps: &[Option<&D>; 3], t: f64) -> [f64; N] {
    let mut last = None;
    for d in steps.iter().flatten() {
        if t >= d.span().0 {
            return d.at(t);
        }
        last = Some(d);
    }
    last.map_or([f64::NAN; N], |d| d.at(t))
}

/// The jerk `|da/dt|` of the solution through `(t, y)`: the derivative of
/// `φ(s) = a(t + s, y + s·f(t, y))` at `s = 0` (φ′(0) is da/dt along the flow), by a central
/// difference, or a one-sided three-point one (the centre and two points on the piece's side)
/// within `δ` of the piece's ends `[lo, hi]`, so that only the piece's own smooth right-hand
/// side is used. `δ = 1e-6·max(1, |t|)` s.
fn jerk_at<const N: usize>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    lo: f64,
    hi: f64,
    aux: &mut Aux,
) -> f64 {
    let mut f = [0.0; N];
    rhs_light(cfg, env, t, y, &mut f, aux);
    jerk_with(cfg, env, t, y, &f, lo, hi, aux)
}

/// [`jerk_at`] with `f = f(t, y)` known (at a piece's ends, from its full evaluation).
#[allow(clippy::too_many_arguments)]
fn jerk_with<const N: usize>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    lo: f64,
    hi: f64,
    aux: &mut Aux,
) -> f64 {
    let d = (1e-6 * t.abs().max(1.0)).min((hi - lo) / 8.0);
    if d <= 0.0 {
        return 0.0;
    }
    let mut acc = |s: f64| {
        let ys: [f64; N] = std::array::from_fn(|i| y[i] + s * f[i]);
        let mut dy = [0.0; N];
        rhs_light(cfg, env, t + s, &ys, &mut dy, aux);
        if N == PLANAR {
            [dy[2], dy[3], 0.0]
        } else {
            [dy[2], dy[3], dy[IVY]]
        }
    };
    // One-sided: the quadratic through s = 0, ±d, ±2d. The centre's acceleration is `f`'s,
    // the piece's own right-hand side there (its wind band is the piece's, frozen, so a state
    // a rounding error past a wind-table knot at a root is still on the piece's side).
    let j: [f64; 3] = if t - d >= lo && t + d <= hi {
        let (p, m) = (acc(d), acc(-d));
        std::array::from_fn(|i| (p[i] - m[i]) / (2.0 * d))
    } else {
        let e = if t + 2.0 * d <= hi { d } else { -d };
        let a0 = [f[2], f[3], if N == PLANAR { 0.0 } else { f[IVY] }];
        let (p1, p2) = (acc(e), acc(2.0 * e));
        std::array::from_fn(|i| (-1.5 * a0[i] + 2.0 * p1[i] - 0.5 * p2[i]) / e)
    };
    if N == PLANAR {
        (j[0] * j[0] + j[1] * j[1]).sqrt()
    } else {
        (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt()
    }
}

/// `f(t, y)` from the evaluation `aux` at `(t, y)` (it holds the accelerations and `Va`).
fn derivative<const N: usize>(y: &[f64; N], aux: &Aux) -> [f64; N] {
    rate(y, [aux.ax, aux.ah, aux.ay], aux.air_speed)
}

/// `f(t, y)` of state `y` with accelerations `(ax, ah, ay)` and air speed `va`, as
/// [`rhs_core`] writes it.
fn rate<const N: usize>(y: &[f64; N], [ax, ah, ay]: [f64; 3], va: f64) -> [f64; N] {
    let mut f = [0.0; N];
    f[..4].copy_from_slice(&[y[2], y[3], ax, ah]);
    if N != PLANAR {
        f[IY] = y[IVY];
        f[IVY] = ay;
        f[IS] = va;
    }
    f
}

/// A second-order Taylor step of the state over `dt` with derivative `f`: positions by
/// `dt·v + ½dt²·a`, velocities by `dt·a`, the air path by `dt·Va`.
fn taylor<const N: usize>(y: &[f64; N], f: &[f64; N], dt: f64) -> [f64; N] {
    let mut out = *y;
    for (p, v) in [(0, 2), (1, 3), (IY, IVY)] {
        if v < N {
            out[p] = y[p] + dt * f[p] + 0.5 * dt * dt * f[v];
            out[v] = y[v] + dt * f[v];
        }
    }
    if IS < N {
        out[IS] = y[IS] + dt * f[IS];
    }
    out
}

fn add(a: ode::Stats, b: ode::Stats) -> ode::Stats {
    ode::Stats {
        steps: a.steps + b.steps,
        rejected: a.rejected + b.rejected,
        rhs_evals: a.rhs_evals + b.rhs_evals,
    }
}

/// What the summary says about one parachute.
fn parachute_report(c: &Canopy, p: &Parachute) -> ParachuteReport {
    let r = &c.record;
    let first = r.stages.first();
    // One stage under the time law: `t_f = C√S/V0`, known at line stretch (model 1);
    // otherwise from the start of filling to fully open.
    let fill_time = if p.reefing.is_empty() && p.law == FillLaw::Time {
        first.map(|s| p.filling.fill_time(p.area, s.start_speed))
    } else {
        r.full_open_time.zip(r.fill_start).map(|(o, s)| o - s)
    };
    let g = |pk: &crate::canopy::LoadPeak| pk.value / (pk.mass * G);
    ParachuteReport {
        name: p.name.clone(),
        count: p.count as u32,
        deploy_time: r.deploy_time,
        fill_start_time: r.fill_start,
        fill_start_altitude: r.fill_start_altitude,
        fill_start_velocity: first.map(|s| s.start_speed),
        fill_time,
        full_open_time: r.full_open_time,
        full_open_altitude: r.full_open_altitude,
        peak_load: r.peak.map(|pk| pk.value),
        peak_cluster_load: r.peak.filter(|_| p.count > 1.0).map(|pk| p.count * pk.value),
        peak_load_time: r.peak.map(|pk| pk.time),
        peak_load_g: r.peak.as_ref().map(g),
        release_time: r.release_time,
        stages: r
            .stages
            .iter()
            .enumerate()
            .map(|(k, st)| ChuteStage {
                number: k,
                drag_area_ratio: st.ratio,
                start_time: st.start_time,
                start_velocity: st.start_speed,
                fill_time: st.fill_time,
                full_time: st.full_time,
                peak_load: st.peak.map(|pk| pk.value),
                peak_load_time: st.peak.map(|pk| pk.time),
                peak_load_g: st.peak.as_ref().map(g),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stage of a piece's kind: two canopies of (CdS)_0 = 30 m², reefed to 10 %, filling
    /// from t = 12 s for 0.2 s (or along 9 m of air path), or full (`filling` None).
    fn term(filling: Option<(f64, f64)>, law: FillLaw) -> Term {
        Term {
            chute: 0,
            count: 2.0,
            cds_base: 3.0,
            cds_span: 27.0,
            k: 0.66,
            origin: if law == FillLaw::Time { 12.0 } else { 900.0 },
            inv_scale: if law == FillLaw::Time { 5.0 } else { 1.0 / 9.0 },
            law,
            filling: filling.map(|(a, b)| Shape {
                a,
                b,
                b_int: crate::filling::integer_exponent(b),
            }),
            full: FullStage::new(3.0, 27.0),
        }
    }

    fn config(terms: Vec<Term>, rate_term: bool) -> Config {
        let mut cfg = Config {
            mass: 74.1,
            weight: 74.1 * G,
            cds_store: 0.0074,
            terms,
            thrust_par: 200.0,
            thrust_perp_accel: -0.7,
            rate_term,
            ..Config::default()
        };
        cfg.sum = Sum::of(cfg.cds_store, &cfg.terms);
        cfg
    }

    /// Every piece kind the stage functions are specialised for, and two they are not.
    fn configs(law: FillLaw) -> Vec<(Config, u8)> {
        let mut out = Vec::new();
        for rate in [true, false] {
            out.push((config(vec![], rate), STORE));
            out.push((config(vec![term(None, law)], rate), FULL));
            for (a, b) in [(1.0, 1.0), (1.0, 2.0), (0.4, 3.0), (1.3, 3.0)] {
                out.push((config(vec![term(Some((a, b)), law)], rate), FILLING));
            }
            out.push((config(vec![term(Some((0.7, 2.5)), law)], rate), ANY));
            out.push((
                config(vec![term(None, law), term(Some((1.0, 3.0)), law)], rate),
                ANY,
            ));
        }
        out
    }

    fn model(atmosphere: serde_json::Value, wind: Option<serde_json::Value>) -> Model {
        let mut v: serde_json::Value =
            serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
        v["atmosphere"] = atmosphere;
        if let Some(w) = wind {
            v["wind"] = w;
        }
        Model::from_value(&v).unwrap()
    }

    /// The specialised stage functions give the general evaluation's numbers, bit for bit,
    /// for every kind of piece, atmosphere and wind, at heights in and out of the pressure
    /// table (and above the top), in still air and before, during and after a fill.
    fn check<const N: usize>(m: &Model, states: &[[f64; N]], law: FillLaw) {
        let track = m.wind.track(m.release.heading);
        for &(h0, vh0) in &[(300.0, -20.0), (6000.0, -50.0)] {
            let mut y0 = [0.0; N];
            (y0[1], y0[3]) = (h0, vh0);
            let env = env_at(m, &track, &y0);
            for (cfg, kind) in configs(law) {
                assert_eq!(sum_kind(&cfg), kind);
                let fns = StageFns::<N>::of::<true>(&cfg, &env);
                for y in states {
                    for t in [11.9, 12.0, 12.07, 12.19, 12.2, 12.6] {
                        let (mut a0, mut a1) = (Aux::default(), Aux::default());
                        let (mut d0, mut d1) = ([0.0; N], [0.0; N]);
                        general_stage::<N, true>(&cfg, &env, t, y, &mut d0, &mut a0);
                        (fns.eval)(&cfg, &env, t, y, &mut d1, &mut a1);
                        let bits = |d: &[f64; N]| d.map(f64::to_bits);
                        assert_eq!(bits(&d0), bits(&d1), "kind {kind} t {t} y {y:?}");
                        assert_eq!(a0.out_of_atmosphere, a1.out_of_atmosphere);
                        rhs_core::<N>(&cfg, &env, t, y, &mut d0, &mut a0, false);
                        rhs_light::<N>(&cfg, &env, t, y, &mut d1, &mut a1);
                        assert_eq!(bits(&d0), bits(&d1), "light: kind {kind} t {t} y {y:?}");
                        // The end point's loads and load factor into `aux` (one parachute).
                        let fresh = || Aux {
                            loads: vec![0.0],
                            slack: vec![0.0],
                            ..Aux::default()
                        };
                        let (mut a0, mut a1) = (fresh(), fresh());
                        general_end::<N>(&cfg, &env, t, y, &mut d0, &mut a0);
                        (fns.end)(&cfg, &env, t, y, &mut d1, &mut a1);
                        assert_eq!(bits(&d0), bits(&d1), "kind {kind} t {t} y {y:?}");
                        // Debug prints each number exactly (shortest round trip, signed zeros).
                        assert_eq!(format!("{a0:?}"), format!("{a1:?}"), "kind {kind} t {t} y {y:?}");
                    }
                }
            }
        }
    }

    /// Heights: below the pressure table (with the ground 400 m below sea level), at the
    /// ground, low, about the tropopause, just below and at the table's end (the top), above.
    const HEIGHTS: [f64; 10] = [
        -900.0, 0.0, 457.2, 10_999.5, 11_000.0, 11_003.7, 19_999.99, 20_000.0, 20_400.0, 400.0,
    ];

    #[test]
    fn specialised_stages_are_the_general_evaluation() {
        let isa = |e: &str, dt: &str| serde_json::json!({"model": "isa", "ground_elevation": e, "temperature_offset": dt});
        let along = serde_json::json!([
            {"height": "0 m", "speed": "4 m/s", "direction": "0 deg"},
            {"height": "300 m", "speed": "9 m/s", "direction": "0 deg"}
        ]);
        let across = serde_json::json!([
            {"height": "0 m", "speed": "4 m/s", "direction": "300 deg"},
            {"height": "500 m", "speed": "11 m/s", "direction": "350 deg"}
        ]);
        let atmospheres = [
            isa("0 m", "0 K"),
            isa("-400 m", "-20 K"),
            isa("1200 m", "15 K"),
            serde_json::json!({"model": "constant", "density": "1.1 kg/m3"}),
        ];
        let velocities = [(41.15, 0.0), (30.0, -20.0), (0.0, 0.0), (-5.0, 3.0), (9.0, -6.2)];
        for atm in atmospheres {
            for wind in [None, Some(along.clone())] {
                let m = model(atm.clone(), wind);
                let states: Vec<[f64; PLANAR]> = HEIGHTS
                    .iter()
                    .flat_map(|&h| velocities.map(|(vx, vh)| [10.0, h, vx, vh]))
                    .collect();
                check::<PLANAR>(&m, &states, FillLaw::Time);
            }
            for wind in [None, Some(across.clone())] {
                let m = model(atm.clone(), wind);
                let states: Vec<[f64; SPATIAL]> = HEIGHTS
                    .iter()
                    .flat_map(|&h| velocities.map(|(vx, vh)| [10.0, h, vx, vh, -3.0, 1.5, 902.0]))
                    .collect();
                for law in [FillLaw::Time, FillLaw::Distance] {
                    check::<SPATIAL>(&m, &states, law);
                }
            }
        }
    }
}
