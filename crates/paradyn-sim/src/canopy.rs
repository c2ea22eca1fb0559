//! The opening of one parachute as a state machine (MODEL.md, *Opening of a parachute, with
//! reefing*): packed → deployed (line stretch pending) → filling stage `k` → stage `k` full
//! (reefed, waiting for its cutter, or the last: fully open) → released. Each phase carries
//! exactly the data it needs; what the summary reports afterwards is kept in [`Record`].
use crate::filling::{integer_exponent, FillingConstants};
use crate::model::{FillLaw, Parachute};

/// One stage's fill toward its drag-area ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fill {
    /// Stage number `k` (0 = first).
    pub stage: usize,
    /// `t_k` (s).
    pub start_time: f64,
    /// `f_k`, the open fraction the stage starts from.
    pub start_fraction: f64,
    /// `r_k`, the fraction it fills toward.
    pub ratio: f64,
    /// `V_k`, the air speed at `t_k` (m/s).
    pub start_speed: f64,
    /// Air path flown since release at `t_k` (m; the distance law's origin of `s_k`).
    pub start_path: f64,
    /// `ℓ_k = C_k √S (√r_k − √f_k)` (m).
    pub length: f64,
    /// `t_f,k = ℓ_k / V_k` (s; the time law's fill time).
    pub fill_time: f64,
    /// The stage's filling constants `A_k`, `B_k`, `C_k`.
    pub constants: FillingConstants,
    /// `B_k` as a small integer ([`integer_exponent`]).
    pub b_int: Option<i32>,
    /// Time or distance law.
    pub law: FillLaw,
}

impl Fill {
    /// Stage `k` of `p` starting at `t` from fraction `f`, at air speed `va` and air path `path`.
    pub fn start(p: &Parachute, k: usize, t: f64, f: f64, va: f64, path: f64) -> Self {
        let constants = p.stage_filling(k);
        let ratio = p.stage_ratio(k);
        let length = constants.c * p.area.sqrt() * (ratio.sqrt() - f.sqrt());
        Self {
            stage: k,
            start_time: t,
            start_fraction: f,
            ratio,
            start_speed: va,
            start_path: path,
            length,
            fill_time: length / va,
            constants,
            b_int: integer_exponent(constants.b),
            law: p.law,
        }
    }

    /// `τ` and `dτ/dt` at time `t`, air path `path` and air speed `va`.
    #[inline(always)]
    pub fn tau(&self, t: f64, path: f64, va: f64) -> (f64, f64) {
        match self.law {
            FillLaw::Time => {
                let inv = 1.0 / self.fill_time;
                ((t - self.start_time) * inv, inv)
            }
            FillLaw::Distance => {
                let inv = 1.0 / self.length;
                ((path - self.start_path) * inv, va * inv)
            }
        }
    }

    /// The open fraction `f = f_k + (r_k − f_k)·S*(τ)` at `(t, path)`.
    pub fn fraction(&self, t: f64, path: f64) -> f64 {
        let (tau, _) = self.tau(t, path, 0.0);
        self.start_fraction + (self.ratio - self.start_fraction) * self.constants.s_star(tau)
    }

    /// The time-law instant the stage is full, `t_k + t_f,k` (`None` under the distance law,
    /// whose full is a root of `s_k = ℓ_k`).
    pub fn full_at(&self) -> Option<f64> {
        (self.law == FillLaw::Time).then_some(self.start_time + self.fill_time)
    }
}

/// Where a canopy is in its opening.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Phase {
    /// Attached, not deployed: its mass counts, it has no drag.
    Packed,
    /// Deployed; its fill starts at `line_stretch`, or — when line stretch came at an air
    /// speed too low to inflate it — when the air speed reaches the airflow threshold.
    Deployed {
        /// When the lines stretch (s).
        line_stretch: f64,
        /// Line stretch came below the airflow threshold: the fill waits for air speed.
        waiting_for_air: bool,
    },
    /// Filling stage `k`.
    Filling(Fill),
    /// Stage `k` is full: reefed (waiting for its cutter) or the last (fully open).
    Full(Fill),
    /// Gone: no mass, drag or added mass.
    Released,
}

impl Phase {
    /// Still attached to the store (anything but released): its mass counts.
    pub fn attached(&self) -> bool {
        !matches!(self, Phase::Released)
    }

    /// The stage in progress (filling or full).
    pub fn fill(&self) -> Option<&Fill> {
        match self {
            Phase::Filling(f) | Phase::Full(f) => Some(f),
            _ => None,
        }
    }
}

/// A peak of one canopy's load with its time and the system mass then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LoadPeak {
    /// The load (N).
    pub value: f64,
    /// When (s).
    pub time: f64,
    /// The system mass then (kg).
    pub mass: f64,
}

/// Where the risers went slack: first and last sample, most negative formula value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SlackSpan {
    /// First slack sample (s).
    pub first: f64,
    /// Last slack sample (s).
    pub last: f64,
    /// The most negative value of the load formula (N).
    pub lowest: f64,
}

/// What happened in one stage, for the summary.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StageRecord {
    /// The drag-area ratio `r_k` it fills toward.
    pub ratio: f64,
    /// `t_k` (s).
    pub start_time: f64,
    /// `f_k`, the open fraction it starts from.
    pub start_fraction: f64,
    /// `V_k`, the air speed at `t_k` (m/s).
    pub start_speed: f64,
    /// Time from the stage's start to its full, if it got full.
    pub fill_time: Option<f64>,
    /// When it got full (s), if it did.
    pub full_time: Option<f64>,
    /// Its peak load, once the stage is closed.
    pub peak: Option<LoadPeak>,
}

/// The history of one canopy, for the summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Record {
    /// When it was deployed (s).
    pub deploy_time: Option<f64>,
    /// Actual start of filling `t_s` (line stretch, or the airflow threshold).
    pub fill_start: Option<f64>,
    /// Height at `t_s` (m).
    pub fill_start_altitude: Option<f64>,
    /// When the last stage got full (s).
    pub full_open_time: Option<f64>,
    /// Height then (m).
    pub full_open_altitude: Option<f64>,
    /// When it was released (s).
    pub release_time: Option<f64>,
    /// The peak over the stages closed so far ([`Record::close_stage`]).
    pub peak: Option<LoadPeak>,
    /// The running peak of the stage in progress.
    pub stage_peak: Option<LoadPeak>,
    /// Line stretch came at an air speed below the airflow threshold: (time, air speed).
    pub late_stretch: Option<(f64, f64)>,
    /// Where its risers went slack, if they did.
    pub slack: Option<SlackSpan>,
    /// Its stages so far, in order.
    pub stages: Vec<StageRecord>,
}

impl Record {
    /// Count a load sample `f` at `t` (system mass `mass`) for the stage in progress.
    #[inline]
    pub fn sample(&mut self, f: f64, t: f64, mass: f64) {
        if self.stage_peak.is_none_or(|q| f > q.value) {
            self.stage_peak = Some(LoadPeak {
                value: f,
                time: t,
                mass,
            });
        }
    }

    /// The stage in progress is over (a cutter, or the end of the flight): its peak is
    /// recorded and counted in the canopy's (the earlier of equal peaks wins, as one running
    /// maximum over the flight would have it).
    pub fn close_stage(&mut self) {
        let Some(p) = self.stage_peak.take() else {
            return;
        };
        if let Some(st) = self.stages.last_mut() {
            st.peak = Some(p);
        }
        if self.peak.is_none_or(|q| p.value > q.value) {
            self.peak = Some(p);
        }
    }

    /// Count a slack-riser sample (a negative formula value `s` at `t`).
    pub fn slack_at(&mut self, s: f64, t: f64) {
        self.slack = Some(match self.slack {
            None => SlackSpan {
                first: t,
                last: t,
                lowest: s,
            },
            Some(sp) => SlackSpan {
                last: t,
                lowest: sp.lowest.min(s),
                ..sp
            },
        });
    }
}

/// One parachute's run-time state: its phase and its history.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Canopy {
    /// Where it is in its opening.
    pub phase: Phase,
    /// What happened so far.
    pub record: Record,
}

impl Canopy {
    /// A packed canopy with an empty history.
    pub fn packed() -> Self {
        Self {
            phase: Phase::Packed,
            record: Record::default(),
        }
    }

    /// Start stage `k` now (`t`, fraction so far `f`, air speed `va`, air path `path`).
    pub fn start_stage(&mut self, p: &Parachute, k: usize, t: f64, f: f64, va: f64, path: f64) {
        let fill = Fill::start(p, k, t, f, va, path);
        self.record.close_stage();
        self.record.stages.push(StageRecord {
            ratio: fill.ratio,
            start_time: t,
            start_fraction: f,
            start_speed: va,
            fill_time: None,
            full_time: None,
            peak: None,
        });
        self.phase = Phase::Filling(fill);
    }

    /// The stage in progress got full at `t` (height `h`); under the time law its full is
    /// reported at `t_k + t_f,k` exactly. The last stage full is the canopy fully open.
    pub fn stage_full(&mut self, p: &Parachute, t: f64, h: f64) {
        let Phase::Filling(fill) = self.phase else {
            return;
        };
        let at = fill.full_at().unwrap_or(t);
        if let Some(st) = self.record.stages.last_mut() {
            st.full_time = Some(at);
            st.fill_time = Some(match fill.law {
                FillLaw::Time => fill.fill_time,
                FillLaw::Distance => at - fill.start_time,
            });
        }
        if fill.stage + 1 == p.stage_count() {
            self.record.full_open_time = Some(at);
            self.record.full_open_altitude = Some(h);
        }
        self.phase = Phase::Full(fill);
    }

    /// When the cutter of the stage in progress fires (`t_s + d_k`), if it is a reefed stage.
    pub fn disreef_time(&self, p: &Parachute) -> Option<f64> {
        let k = self.phase.fill()?.stage;
        let ts = self.record.fill_start?;
        p.reefing.get(k).map(|r| ts + r.disreef_after)
    }
}
