//! The flight: the equations of motion of `shared/MODEL.md` integrated piecewise between
//! breakpoints, with events, ground impact and height triggers located by root finding on
//! the dense output, and the peaks (opening loads, load factor, jerk) taken as suprema.
//!
//! The loop is: apply everything due at the current instant (events, fill starts, fill ends,
//! impulse ends) → freeze the configuration → integrate to the next breakpoint or the first
//! root (ground, height trigger, wind-table knot, tropopause) → repeat. Each piece has a smooth
//! right-hand side, so the Runge–Kutta error control and its dense output stay accurate.
use crate::atmosphere::{Atmosphere, Z_TOP};
use crate::dop853::Dop853;
use crate::error::{Error, Result};
use crate::model::Method;
use crate::model::{Action, Model, Trigger, G};
use crate::ode::{self, Dopri5, Interpolant, Settings, Stepper};
use crate::summary::*;
use crate::wind::Wind;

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
        let probe = Sim::new(model, FlyOptions { trajectory: false }).run()?;
        model.check_trajectory_rows(probe.summary.impact.time)?;
    }
    Sim::new(model, options).run()
}

/// Fly and return only the summary (the designer's hot path).
pub fn fly_summary(model: &Model) -> Result<Summary> {
    Ok(fly(model, FlyOptions::default())?.summary)
}

/// One parachute term of the right-hand side, frozen for a piece.
#[derive(Debug, Clone, Copy)]
struct Term {
    chute: usize,
    /// `(CdS)_0` (m²).
    cds0: f64,
    k: f64,
    a: f64,
    b: f64,
    /// `B` when it is a small integer ([`crate::filling::integer_exponent`]).
    b_int: Option<i32>,
    t_s: f64,
    inv_tf: f64,
    filling: bool,
}

/// The configuration of one piece: everything but the state.
#[derive(Debug, Clone)]
struct Config {
    mass: f64,
    inv_mass: f64,
    cds_store: f64,
    terms: Vec<Term>,
    /// Σ F cos δ (along û) and −Σ F sin δ (along n̂) of the active impulses.
    thrust_par: f64,
    thrust_perp: f64,
    rate_term: bool,
}

/// Everything evaluated with the right-hand side at one point.
#[derive(Debug, Clone, Default)]
struct Aux {
    rho: f64,
    air_speed: f64,
    cds: f64,
    added_mass: f64,
    /// Load of each parachute by model index (0 when not in a term).
    loads: Vec<f64>,
    load_factor: f64,
    ax: f64,
    ah: f64,
    out_of_atmosphere: bool,
}

struct Env<'a> {
    atm: &'a Atmosphere,
    wind: &'a Wind,
    calm: bool,
}

/// The right-hand side `(ẋ, ḣ, v̇x, v̇h)` of MODEL.md's equations of motion, filling `aux`.
#[inline]
fn rhs(cfg: &Config, env: &Env, t: f64, y: &[f64; 4], dy: &mut [f64; 4], aux: &mut Aux) {
    rhs_impl::<true>(cfg, env, t, y, dy, aux);
}

/// The right-hand side only (no loads, no load factor): what the integrator's stages need.
#[inline]
fn rhs_light(cfg: &Config, env: &Env, t: f64, y: &[f64; 4], dy: &mut [f64; 4], aux: &mut Aux) {
    rhs_impl::<false>(cfg, env, t, y, dy, aux);
}

/// The integrator's stages light, its stage at the new point full (see `Stepper::step_marked`):
/// after an accepted step `aux` holds the loads and load factor at the step's end.
#[inline]
fn rhs_marked(cfg: &Config, env: &Env, t: f64, y: &[f64; 4], dy: &mut [f64; 4], aux: &mut Aux, at_end: bool) {
    if at_end {
        rhs_impl::<true>(cfg, env, t, y, dy, aux);
    } else {
        rhs_impl::<false>(cfg, env, t, y, dy, aux);
    }
}

#[inline(always)]
fn rhs_impl<const FULL: bool>(
    cfg: &Config,
    env: &Env,
    t: f64,
    y: &[f64; 4],
    dy: &mut [f64; 4],
    aux: &mut Aux,
) {
    let (h, vx, vh) = (y[1], y[2], y[3]);
    let (rho, drho) = match env.atm.density(h) {
        Some(d) => d,
        None => {
            aux.out_of_atmosphere = true;
            env.atm
                .density(Z_TOP - env.atm.ground_elevation())
                .unwrap_or((1e-3, 0.0))
        }
    };
    let (w, dwdh) = if env.calm { (0.0, 0.0) } else { env.wind.at(h) };
    let ux = vx - w;
    let uh = vh;
    let va = (ux * ux + uh * uh).sqrt();
    let (ex, eh) = if va > 0.0 {
        let inv = 1.0 / va;
        (ux * inv, uh * inv)
    } else {
        (1.0, 0.0)
    };
    let (nx, nh) = (-eh, ex);
    let mut cds = cfg.cds_store;
    let mut ma = 0.0;
    let mut mdot = 0.0;
    for term in &cfg.terms {
        let (cdsi, ma_i, mdot_i) = term_values(term, t, rho, drho, vh);
        cds += cdsi;
        ma += ma_i;
        mdot += mdot_i;
    }
    let q = 0.5 * rho * va * va;
    let drag = q * cds;
    let wdot = dwdh * vh;
    let rate = if cfg.rate_term { mdot * va } else { 0.0 };
    let m = cfg.mass;
    let a_par = (cfg.thrust_par - drag - m * G * eh - rate + ma * wdot * ex) / (m + ma);
    let a_perp = cfg.thrust_perp * cfg.inv_mass - G * ex;
    let ax = a_par * ex + a_perp * nx;
    let ah = a_par * eh + a_perp * nh;
    dy[0] = vx;
    dy[1] = vh;
    dy[2] = ax;
    dy[3] = ah;
    if !FULL {
        return;
    }
    // Loads (eq. 5): F_i = ½ρVa²(CdS)_i + ṁ_a,i·Va + m_a,i·(a∥ − ẇ û_x).
    for term in &cfg.terms {
        let (cdsi, ma_i, mdot_i) = term_values(term, t, rho, drho, vh);
        let rate_i = if cfg.rate_term { mdot_i * va } else { 0.0 };
        aux.loads[term.chute] = q * cdsi + rate_i + ma_i * (a_par - wdot * ex);
    }
    aux.rho = rho;
    aux.air_speed = va;
    aux.cds = cds;
    aux.added_mass = ma;
    aux.ax = ax;
    aux.ah = ah;
    aux.load_factor = (ax * ax + (ah + G) * (ah + G)).sqrt() / G;
}

/// Drag area `(CdS)_i`, added mass `m_a,i` and its rate `ṁ_a,i` of one canopy at `t`.
#[inline(always)]
fn term_values(term: &Term, t: f64, rho: f64, drho: f64, vh: f64) -> (f64, f64, f64) {
    let (s, ds) = if term.filling {
        // S* = Aτ^B + (1−A)τ², dS*/dτ = A B τ^(B−1) + 2(1−A)τ (eq. 13).
        crate::filling::polynomial_and_rate(term.a, term.b, term.b_int, (t - term.t_s) * term.inv_tf)
    } else {
        (1.0, 0.0)
    };
    let cdsi = term.cds0 * s;
    let dcds = term.cds0 * ds * term.inv_tf;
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
struct Buffers {
    heights: Vec<(usize, f64)>,
    hist: Vec<[f64; 2]>,
    end_samples: Vec<f64>,
    scratch: Aux,
}

/// Run-time state of a parachute.
#[derive(Debug, Clone, Default)]
struct ChuteState {
    attached: bool,
    deploy_time: Option<f64>,
    /// Scheduled or actual start of filling.
    fill_start: Option<f64>,
    fill_started: bool,
    fill_start_altitude: Option<f64>,
    v0: Option<f64>,
    t_f: Option<f64>,
    open: bool,
    full_open_time: Option<f64>,
    full_open_altitude: Option<f64>,
    release_time: Option<f64>,
    peak: Option<(f64, f64, f64)>,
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
}

/// A tracked supremum with its local-maximum detector.
#[derive(Debug, Clone, Copy)]
struct Peak {
    value: f64,
    time: f64,
}

struct Sim<'a> {
    m: &'a Model,
    opts: FlyOptions,
    t: f64,
    y: [f64; 4],
    chutes: Vec<ChuteState>,
    events: Vec<EventState>,
    impulses: Vec<ActiveImpulse>,
    stages: Vec<Stage>,
    /// (parachute, deployed) of the attached canopies of each stage.
    stage_parts: Vec<Vec<(usize, bool)>>,
    stats: ode::Stats,
    segments: usize,
    peak_n: Peak,
    peak_jerk: Peak,
    rows: Vec<Row>,
    next_output: f64,
    knots: Vec<f64>,
    buf: Buffers,
}

/// Tolerance for "due at this instant" comparisons of breakpoint times.
fn due(at: f64, t: f64) -> bool {
    at <= t + 1e-12 * t.abs().max(1.0)
}

impl<'a> Sim<'a> {
    fn new(m: &'a Model, opts: FlyOptions) -> Self {
        let r = &m.release;
        let y = [0.0, r.altitude, r.speed * r.angle.cos(), r.speed * r.angle.sin()];
        let mut knots = m.wind.knots();
        knots.extend(m.atmosphere.kinks());
        knots.retain(|k| *k > 0.0);
        // Sorted, so that a step looks only at the knots between its end heights.
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        let chutes = vec![
            ChuteState {
                attached: true,
                ..Default::default()
            };
            m.parachutes.len()
        ];
        let events = m
            .events
            .iter()
            .map(|e| match e.trigger {
                Trigger::Time(t) => EventState {
                    scheduled: Some(t),
                    ..Default::default()
                },
                Trigger::HeightBelow(h) => EventState {
                    armed_height: Some(h),
                    ..Default::default()
                },
                Trigger::After { .. } => EventState::default(),
            })
            .collect();
        Self {
            m,
            opts,
            t: 0.0,
            y,
            chutes,
            events,
            impulses: Vec::new(),
            stages: Vec::new(),
            stage_parts: Vec::new(),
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
        }
    }

    fn env(&self) -> Env<'a> {
        Env {
            atm: &self.m.atmosphere,
            wind: &self.m.wind,
            calm: self.m.wind.is_calm(),
        }
    }

    fn air_speed(&self, y: &[f64; 4]) -> f64 {
        let (w, _) = self.m.wind.at(y[1]);
        ((y[2] - w).powi(2) + y[3].powi(2)).sqrt()
    }

    fn config(&self) -> Config {
        let m = self.m;
        let mut mass = m.store.mass;
        let mut terms = Vec::new();
        for (i, (c, p)) in self.chutes.iter().zip(&m.parachutes).enumerate() {
            if !c.attached {
                continue;
            }
            mass += p.mass;
            if c.fill_started {
                let b = p.filling.b;
                let b_int = crate::filling::integer_exponent(b);
                let t_f = c.t_f.unwrap_or(f64::INFINITY);
                terms.push(Term {
                    chute: i,
                    cds0: p.full_drag_area(),
                    k: p.k,
                    a: p.filling.a,
                    b,
                    b_int,
                    t_s: c.fill_start.unwrap_or(0.0),
                    inv_tf: 1.0 / t_f,
                    filling: !c.open,
                });
            }
        }
        let mut thrust_par = 0.0;
        let mut thrust_perp = 0.0;
        for imp in &self.impulses {
            thrust_par += imp.force * imp.angle.cos();
            thrust_perp -= imp.force * imp.angle.sin();
        }
        Config {
            mass,
            inv_mass: 1.0 / mass,
            cds_store: m.store.cd * m.store.area,
            terms,
            thrust_par,
            thrust_perp,
            rate_term: m.added_mass_rate_term,
        }
    }

    fn new_aux(&self) -> Aux {
        Aux {
            loads: vec![0.0; self.m.parachutes.len()],
            ..Default::default()
        }
    }

    /// Fire every event due now and apply fill starts, fill ends and impulse ends, until
    /// nothing more is due at this instant.
    fn apply_instant(&mut self, forced: Option<usize>) -> Result<bool> {
        let t = self.t;
        let mut config_changed = false;
        let mut fire_list: Vec<usize> = forced.into_iter().collect();
        for _round in 0..=self.m.events.len() + 1 {
            // Fill ends and impulse ends first (they belong to the piece that just ended).
            for c in self.chutes.iter_mut() {
                if c.attached && c.fill_started && !c.open {
                    if let (Some(ts), Some(tf)) = (c.fill_start, c.t_f) {
                        if due(ts + tf, t) {
                            c.open = true;
                            c.full_open_time = Some(ts + tf);
                            c.full_open_altitude = Some(self.y[1]);
                        }
                    }
                }
            }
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
            // Fill starts due now.
            let mut started = false;
            let va = self.air_speed(&self.y);
            for (i, c) in self.chutes.iter_mut().enumerate() {
                if c.attached && !c.fill_started {
                    if let Some(ts) = c.fill_start {
                        if due(ts, t) {
                            if va < 1e-9 {
                                return Err(Error::ZeroAirspeed {
                                    time: t,
                                    parachute: self.m.parachutes[i].name.clone(),
                                });
                            }
                            let p = &self.m.parachutes[i];
                            c.fill_started = true;
                            c.v0 = Some(va);
                            c.t_f = Some(p.filling.fill_time(p.area, va));
                            c.fill_start_altitude = Some(self.y[1]);
                            started = true;
                        }
                    }
                }
            }
            if !fired_any && !started {
                break;
            }
        }
        Ok(config_changed)
    }

    /// Fire event `i` now. Returns true when it deployed or released something.
    fn fire(&mut self, i: usize) -> Result<bool> {
        let t = self.t;
        let speed = (self.y[2].powi(2) + self.y[3].powi(2)).sqrt();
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
                    if !c.attached {
                        return Err(Error::DeployDetached {
                            time: t,
                            event: self.m.events[i].name.clone(),
                            parachute: self.m.parachutes[parachute].name.clone(),
                            released: c.release_time.unwrap_or(f64::NAN),
                        });
                    }
                    c.deploy_time = Some(t);
                    c.fill_start = Some(t + line_stretch_delay);
                    changed = true;
                }
                Action::Release { parachute } => {
                    let c = &mut self.chutes[parachute];
                    c.attached = false;
                    c.release_time = Some(t);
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
                    self.events[j].scheduled = Some(t + delay);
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
        for c in &self.chutes {
            if !c.attached {
                continue;
            }
            if let Some(ts) = c.fill_start {
                if !c.fill_started {
                    consider(ts);
                } else if !c.open {
                    if let Some(tf) = c.t_f {
                        consider(ts + tf);
                    }
                }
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
        // (parachute, deployed) of every attached canopy; the words are written at the end.
        let mut parts = Vec::new();
        let mut mass = m.store.mass;
        let mut cds = m.store.cd * m.store.area;
        for (i, (c, p)) in self.chutes.iter().zip(&m.parachutes).enumerate() {
            if !c.attached {
                continue;
            }
            mass += p.mass;
            let deployed = c.deploy_time.is_some();
            if deployed {
                cds += p.full_drag_area();
            }
            parts.push((i, deployed));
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
            if last.start_time == self.t {
                let number = last.number;
                *last = Stage { number, ..stage };
                if let Some(lp) = self.stage_parts.last_mut() {
                    *lp = parts;
                }
                return;
            }
            last.end_time = self.t;
        }
        self.stages.push(stage);
        self.stage_parts.push(parts);
    }

    /// "pilot (deployed) + drag (packed) + store" for each stage.
    fn describe_stages(&mut self) {
        for (st, parts) in self.stages.iter_mut().zip(&self.stage_parts) {
            let mut words: Vec<String> = parts
                .iter()
                .map(|&(i, deployed)| {
                    format!(
                        "{} ({})",
                        self.m.parachutes[i].name,
                        if deployed { "deployed" } else { "packed" }
                    )
                })
                .collect();
            words.push("store".into());
            st.configuration = words.join(" + ");
        }
    }

    fn update_peaks(&mut self, t: f64, aux: &Aux, mass_now: f64) {
        if aux.load_factor > self.peak_n.value {
            self.peak_n = Peak {
                value: aux.load_factor,
                time: t,
            };
        }
        for (i, c) in self.chutes.iter_mut().enumerate() {
            if !c.fill_started || !c.attached {
                continue;
            }
            let f = aux.loads[i];
            if c.peak.is_none_or(|p| f > p.0) {
                c.peak = Some((f, t, mass_now));
            }
        }
    }

    fn row(&self, t: f64, y: &[f64; 4], aux: &Aux, cfg: &Config, event: Option<String>) -> Row {
        let speed = (y[2] * y[2] + y[3] * y[3]).sqrt();
        Row {
            time: t,
            x: y[0],
            h: y[1],
            vx: y[2],
            vh: y[3],
            speed,
            air_speed: aux.air_speed,
            angle_deg: y[3].atan2(y[2]).to_degrees(),
            density: aux.rho,
            mass: cfg.mass,
            drag_area: aux.cds,
            added_mass: aux.added_mass,
            loads: aux.loads.clone(),
            load_factor: aux.load_factor,
            stage: self.stages.len(),
            event,
        }
    }

    fn run(mut self) -> Result<Flight> {
        let m = self.m;
        let settings = Settings {
            rtol: m.solver.rtol,
            atol: m.solver.atol,
            h_max: m.solver.max_step,
            h_min_rel: 1e-13,
        };
        self.note_stage();
        self.apply_instant(None)?;
        self.note_stage();
        let mut last_event_names: Vec<String> = self.fired_now();
        let mut stop = Stop::Breakpoint;
        // Every piece takes at least one accepted step, so the step limit bounds the pieces.
        for _piece in 0..=m.solver.max_steps {
            let cfg = self.config();
            let env = self.env();
            let mut aux = self.new_aux();
            let t_next = self.next_breakpoint();
            // Right limit at the start of the piece.
            let mut dy = [0.0; 4];
            rhs(&cfg, &env, self.t, &self.y, &mut dy, &mut aux);
            self.check_aux(&aux)?;
            self.update_peaks(self.t, &aux, cfg.mass);
            if self.opts.trajectory {
                let names = std::mem::take(&mut last_event_names);
                let label = if names.is_empty() {
                    None
                } else {
                    Some(names.join(","))
                };
                if label.is_some() || self.t == 0.0 {
                    let r = self.row(self.t, &self.y, &aux, &cfg, label);
                    self.rows.push(r);
                }
                if self.next_output <= self.t {
                    self.next_output = (self.t / m.solver.output_interval).floor() * m.solver.output_interval
                        + m.solver.output_interval;
                }
            }
            self.segments += 1;
            let (t_stop, y_stop, why) = match m.solver.method {
                Method::Dopri5 => {
                    self.integrate_piece::<Dopri5<4>>(&cfg, &env, settings, t_next, &mut aux)?
                }
                Method::Dop853 => {
                    self.integrate_piece::<Dop853<4>>(&cfg, &env, settings, t_next, &mut aux)?
                }
            };
            self.t = t_stop;
            self.y = y_stop;
            stop = why;
            match why {
                Stop::Ground => break,
                Stop::Knot => {}
                Stop::Height(e) => {
                    let changed = self.apply_instant(Some(e))?;
                    if changed {
                        self.note_stage();
                    }
                }
                Stop::Breakpoint => {
                    if self.t >= m.solver.max_time {
                        return Err(Error::TimeLimit {
                            limit: m.solver.max_time,
                            height: self.y[1],
                        });
                    }
                    let changed = self.apply_instant(None)?;
                    if changed {
                        self.note_stage();
                    }
                }
            }
            last_event_names = self.fired_now();
        }
        if stop != Stop::Ground {
            return Err(Error::StepLimit {
                limit: m.solver.max_steps,
                time: self.t,
            });
        }
        self.finish()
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
    fn integrate_piece<S: Stepper<4>>(
        &mut self,
        cfg: &Config,
        env: &Env,
        settings: Settings,
        t_next: f64,
        aux: &mut Aux,
    ) -> Result<(f64, [f64; 4], Stop)> {
        let m = self.m;
        // f(t, y) at the start is the caller's full evaluation (same configuration).
        let f0 = [self.y[2], self.y[3], aux.ax, aux.ah];
        // Light stages for the integrator; the full evaluation (loads, load factor) at the
        // new point of each step, which leaves `aux` holding the step end's values.
        let mut ode = S::start(
            settings,
            self.t,
            self.y,
            f0,
            &mut |t, y: &[f64; 4], dy: &mut [f64; 4]| rhs_light(cfg, env, t, y, dy, aux),
        )?;
        // Root functions: ground, armed height triggers, knots (either direction). The
        // per-piece vectors reuse the flight's buffers (no allocation after the first piece).
        let mut b = std::mem::take(&mut self.buf);
        b.heights.clear();
        b.heights
            .extend(self.events.iter().enumerate().filter_map(|(i, e)| {
                if e.fired.is_none() {
                    e.armed_height.map(|h| (i, h))
                } else {
                    None
                }
            }));
        let y_start = self.y;
        let knot_side = move |k: f64| {
            // Within 1 µm of a knot the store is on it (just stopped there): its side is
            // the one it is moving to, so the knot is not found again.
            let g = y_start[1] - k;
            if g.abs() < 1e-6 {
                if y_start[3] < 0.0 {
                    -1.0
                } else {
                    1.0
                }
            } else {
                g.signum()
            }
        };
        let Buffers {
            heights,
            hist,
            end_samples,
            scratch,
        } = &mut b;
        // Local-maximum detectors: previous two sample values per quantity.
        let nq = 1 + m.parachutes.len();
        let sample = |aux: &Aux, q: usize| if q == 0 { aux.load_factor } else { aux.loads[q - 1] };
        // `aux` holds the full evaluation at the start of the piece (made by the caller;
        // the integrator's light stages leave it alone).
        hist.clear();
        hist.extend((0..nq).map(|q| [f64::NAN, sample(aux, q)]));
        end_samples.clear();
        end_samples.resize(nq, 0.0);
        if scratch.loads.len() != m.parachutes.len() {
            *scratch = self.new_aux();
        }
        let mut prev_dense: Option<S::Dense> = None;
        let mut prev_acc = [aux.ax, aux.ah];
        let mut best_jerk_step: Option<S::Dense> = None;
        let mut best_jerk = self.peak_jerk.value;
        loop {
            if self.stats.steps + ode.work().steps >= m.solver.max_steps {
                return Err(Error::StepLimit {
                    limit: m.solver.max_steps,
                    time: ode.point().0,
                });
            }
            let (t_old, y_old, f_old) = ode.point();
            let dense = ode.step_marked(t_next, &mut |t, y: &[f64; 4], dy: &mut [f64; 4], e| {
                rhs_marked(cfg, env, t, y, dy, aux, e)
            })?;
            if aux.out_of_atmosphere {
                self.stats = add(self.stats, ode.work());
                let (t_fail, y_fail, _) = ode.point();
                return Err(Error::OutOfAtmosphere {
                    time: t_fail,
                    altitude: y_fail[1] + m.atmosphere.ground_elevation(),
                });
            }
            // aux is filled below at the point where this step ends (step end or root).
            let (t_new, y_new, _) = ode.point();
            // Earliest root in this step.
            let mut root: Option<(f64, Stop)> = None;
            let mut consider = |g0: f64, g1: f64, comp: &dyn Fn(f64) -> f64, why: Stop| {
                if (g0 > 0.0 && g1 <= 0.0) || (g0 < 0.0 && g1 >= 0.0) {
                    let tr = ode::brent(comp, t_old, t_new, g0, g1, 1e-13 * t_new.abs().max(1.0), 200);
                    if root.is_none_or(|(t0, _)| tr < t0) {
                        root = Some((tr, why));
                    }
                }
            };
            consider(y_old[1], y_new[1], &|t| dense.component(t, 1), Stop::Ground);
            for &(e, hk) in heights.iter() {
                consider(
                    y_old[1] - hk,
                    y_new[1] - hk,
                    &|t| dense.component(t, 1) - hk,
                    Stop::Height(e),
                );
            }
            // Only a knot between the step's end heights (within 1 µm) can change sign over
            // it: found by binary search in the sorted knots, O(log n) per step.
            let (lo_h, hi_h) = (y_old[1].min(y_new[1]) - 1e-6, y_old[1].max(y_new[1]) + 1e-6);
            let lo = self.knots.partition_point(|&k| k < lo_h);
            let hi = self.knots.partition_point(|&k| k <= hi_h).max(lo);
            for &hk in &self.knots[lo..hi] {
                let g0 = if (y_old[1] - hk).abs() < 1e-6 {
                    knot_side(hk) * 1e-6
                } else {
                    y_old[1] - hk
                };
                consider(g0, y_new[1] - hk, &|t| dense.component(t, 1) - hk, Stop::Knot);
            }
            let (t_end, y_end, stop) = match root {
                Some((tr, why)) => {
                    // Redo the step from its start to the root with the error-controlled
                    // 5th-order formula: the interpolant (4th order) locates the root, the
                    // step gives the state there (restarting from the interpolant would
                    // carry its larger error into the rest of the flight).
                    ode.rewind(t_old, y_old, f_old);
                    let mut redone = false;
                    for _ in 0..1000 {
                        if ode.point().0 >= tr {
                            break;
                        }
                        ode.step_marked(tr, &mut |t, y: &[f64; 4], dy: &mut [f64; 4], e| {
                            rhs_marked(cfg, env, t, y, dy, aux, e)
                        })?;
                        redone = true;
                    }
                    let yr = ode.point().1;
                    if !redone {
                        let mut dy = [0.0; 4];
                        rhs(cfg, env, tr, &yr, &mut dy, aux);
                    }
                    (tr, yr, Some(why))
                }
                None => (
                    t_new,
                    // `aux` already holds the full evaluation at (t_new, y_new).
                    y_new,
                    if t_new >= t_next {
                        Some(Stop::Breakpoint)
                    } else {
                        None
                    },
                ),
            };
            // Peaks: values at the end point, then refine interior local maxima.
            let mass = cfg.mass;
            self.update_peaks(t_end, aux, mass);
            for (q, es) in end_samples.iter_mut().enumerate() {
                *es = sample(aux, q);
            }
            let jerk = ((aux.ax - prev_acc[0]).powi(2) + (aux.ah - prev_acc[1]).powi(2)).sqrt()
                / (t_end - t_old).max(1e-300);
            if jerk > best_jerk {
                best_jerk = jerk;
                self.peak_jerk = Peak {
                    value: jerk,
                    time: 0.5 * (t_old + t_end),
                };
                best_jerk_step = Some(dense);
            }
            prev_acc = [aux.ax, aux.ah];
            if let Some(pd) = prev_dense {
                for q in 0..nq {
                    let [a, b] = hist[q];
                    let c = end_samples[q];
                    let running = if q == 0 {
                        self.peak_n.value
                    } else {
                        self.chutes[q - 1].peak.map_or(f64::NEG_INFINITY, |p| p.0)
                    };
                    if b >= a && b >= c && b >= running - 1e-9 * running.abs() && (b > a || b > c) {
                        let (pd_t0, tm) = pd.span();
                        let eval_q = |t: f64, aux: &mut Aux| {
                            let yy = if t <= tm { pd.at(t) } else { dense.at(t) };
                            let mut dy = [0.0; 4];
                            rhs(cfg, env, t, &yy, &mut dy, aux);
                            sample(aux, q)
                        };
                        let (tq, vq) = ode::maximize(
                            |t| eval_q(t, scratch),
                            pd_t0,
                            t_end,
                            // Near a smooth maximum the value's error is quadratic in
                            // the abscissa's: 1e-5 of the interval leaves ~1e-10 relative.
                            1e-5 * (t_end - pd_t0),
                            100,
                        );
                        if q == 0 {
                            if vq > self.peak_n.value {
                                self.peak_n = Peak { value: vq, time: tq };
                            }
                        } else {
                            let c = &mut self.chutes[q - 1];
                            if c.peak.is_none_or(|p| vq > p.0) {
                                c.peak = Some((vq, tq, mass));
                            }
                        }
                    }
                }
            }
            for q in 0..nq {
                hist[q] = [hist[q][1], end_samples[q]];
            }
            prev_dense = Some(dense);
            // Trajectory rows at the output interval.
            if self.opts.trajectory {
                let dt = m.solver.output_interval;
                let mut guard = 0usize;
                while self.next_output <= t_end && guard < 10_000_000 {
                    let to = self.next_output;
                    if to > t_old {
                        let yy = dense.at(to);
                        let mut a2 = self.new_aux();
                        let mut dy = [0.0; 4];
                        rhs(cfg, env, to, &yy, &mut dy, &mut a2);
                        let r = self.row(to, &yy, &a2, cfg, None);
                        self.rows.push(r);
                    }
                    self.next_output += dt;
                    guard += 1;
                }
                if stop == Some(Stop::Ground) {
                    let r = self.row(t_end, &y_end, aux, cfg, Some("impact".into()));
                    self.rows.push(r);
                }
            }
            if let Some(why) = stop {
                // Refine the jerk of the best step of this piece on a finer grid.
                if let Some(d) = best_jerk_step {
                    self.refine_jerk(cfg, env, &d, t_end);
                }
                self.stats = add(self.stats, ode.work());
                self.buf = b;
                return Ok((t_end, y_end, why));
            }
        }
    }

    /// Chord jerk on 8 sub-intervals of one step (the step's chord is a lower bound).
    fn refine_jerk(&mut self, cfg: &Config, env: &Env, d: &impl Interpolant<4>, t_cap: f64) {
        let mut aux = self.new_aux();
        let (t0, t1) = d.span();
        let t1 = t1.min(t_cap);
        let n = 8;
        let mut prev: Option<(f64, f64, f64)> = None;
        for j in 0..=n {
            let t = t0 + (t1 - t0) * f64::from(j) / f64::from(n);
            let y = d.at(t);
            let mut dy = [0.0; 4];
            rhs(cfg, env, t, &y, &mut dy, &mut aux);
            if let Some((tp, axp, ahp)) = prev {
                let jerk = ((aux.ax - axp).powi(2) + (aux.ah - ahp).powi(2)).sqrt() / (t - tp);
                if jerk > self.peak_jerk.value {
                    self.peak_jerk = Peak {
                        value: jerk,
                        time: 0.5 * (t + tp),
                    };
                }
            }
            prev = Some((t, aux.ax, aux.ah));
        }
    }

    fn finish(mut self) -> Result<Flight> {
        let m = self.m;
        if let Some(last) = self.stages.last_mut() {
            last.end_time = self.t;
        }
        self.describe_stages();
        let y = self.y;
        let speed = (y[2] * y[2] + y[3] * y[3]).sqrt();
        let impact = Impact {
            time: self.t,
            velocity: speed,
            vertical_velocity: y[3],
            descent_rate: -y[3],
            horizontal_velocity: y[2],
            air_speed: self.air_speed(&y),
            angle_deg: y[3].atan2(y[2]).to_degrees(),
            range: y[0],
        };
        let parachutes = self
            .chutes
            .iter()
            .zip(&m.parachutes)
            .map(|(c, p)| ParachuteReport {
                name: p.name.clone(),
                deploy_time: c.deploy_time,
                fill_start_time: if c.fill_started { c.fill_start } else { None },
                fill_start_altitude: c.fill_start_altitude,
                fill_start_velocity: c.v0,
                fill_time: c.t_f,
                full_open_time: c.full_open_time,
                full_open_altitude: c.full_open_altitude,
                peak_load: c.peak.map(|p| p.0),
                peak_load_time: c.peak.map(|p| p.1),
                peak_load_g: c.peak.map(|p| p.0 / (p.2 * G)),
                release_time: c.release_time,
            })
            .collect();
        let events = self
            .events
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
            .collect();
        let mut notes = vec![
            "snatch force is not modelled: the model has no line elasticity".to_string(),
            "peak loads and load factor are suprema over the flight, left limits included".to_string(),
        ];
        if !m.added_mass_rate_term {
            notes.push("added-mass rate term off (the paper's eq. 10)".into());
        }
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
            stages: self.stages.clone(),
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

fn add(a: ode::Stats, b: ode::Stats) -> ode::Stats {
    ode::Stats {
        steps: a.steps + b.steps,
        rejected: a.rejected + b.rejected,
        rhs_evals: a.rhs_evals + b.rhs_evals,
    }
}
