//! One design point of the optimiser: the unit-cube coordinates mapped to the variables'
//! values, the settings they make on the base model (canopy masses scaled with the areas),
//! and the objective and constraints there.
use paradyn_sim::model::Param;
use paradyn_sim::Summary;

use super::{Objective, Variable};
use crate::constraints::Evaluation;
use crate::error::{DesignError, Result};
use crate::search::{min_altitude, min_altitude_warm, MinAltitudeOptions, WarmStart};
use crate::variant::{describe, Evaluator, Setting};

/// A fully evaluated design.
#[derive(Debug, Clone)]
pub(super) struct Point {
    pub objective: f64,
    pub eval: Evaluation,
    pub summary: Option<Summary>,
    pub flights: usize,
}

/// A canopy whose mass scales with its varied area.
struct Scaled {
    /// The canopy's mass parameter.
    mass: Param,
    /// Index of the variable that sets its area.
    var: usize,
    area0: f64,
    mass0: f64,
    label: String,
}

/// The optimiser's view of the design problem.
pub(super) struct Designer<'a> {
    pub ev: Evaluator<'a>,
    pub vars: &'a [Variable],
    pub objective: Objective,
    scaled: Vec<Scaled>,
}

impl<'a> Designer<'a> {
    /// With `fixed_mass` false, a canopy whose area varies and whose mass does not keeps its
    /// mass per area.
    pub fn new(
        ev: Evaluator<'a>,
        vars: &'a [Variable],
        objective: Objective,
        fixed_mass: bool,
    ) -> Result<Self> {
        let m = ev.model();
        let mut scaled = Vec::new();
        for (var, v) in vars.iter().enumerate() {
            let Some(mass) = m.canopy_mass_param(v.param).filter(|_| !fixed_mass) else {
                continue;
            };
            if vars.iter().any(|w| w.param == mass) {
                continue;
            }
            let name = m.param_parachute(mass).map_or("?", |c| c.name.as_str());
            let label = format!("parachutes.{name}.mass (scaled with the area)");
            scaled.push(Scaled {
                mass,
                var,
                area0: ev.value(&v.path, v.param)?,
                mass0: ev.value(&label, mass)?,
                label,
            });
        }
        Ok(Self {
            ev,
            vars,
            objective,
            scaled,
        })
    }

    /// The variables' values (SI) at unit-cube coordinates `u` (clamped to the cube).
    pub fn x_of(&self, u: &[f64]) -> Vec<f64> {
        self.vars
            .iter()
            .zip(u)
            .map(|(v, &ui)| v.lo + ui.clamp(0.0, 1.0) * (v.hi - v.lo))
            .collect()
    }

    /// The settings of design `x`: the variables in order, then the scaled canopy masses.
    fn settings(&self, x: &[f64]) -> Vec<Setting<'_>> {
        let mut s: Vec<Setting<'_>> = self
            .vars
            .iter()
            .zip(x)
            .map(|(v, &xi)| Setting::new(&v.path, v.param, xi))
            .collect();
        s.extend(
            self.scaled
                .iter()
                .map(|c| Setting::new(&c.label, c.mass, c.mass0 * x[c.var] / c.area0)),
        );
        s
    }

    /// Fly design `x` (with the inner search `inner` for [`Objective::MinAltitude`],
    /// warm-started from `warm` when given: the previous candidate of the same start).
    pub fn point(
        &self,
        x: &[f64],
        inner: &MinAltitudeOptions,
        warm: Option<&mut WarmStart>,
    ) -> Result<Point> {
        let settings = self.settings(x);
        let m = self.ev.variant(&settings)?;
        if self.objective == Objective::MinAltitude {
            let cons = self.ev.constraints();
            let r = match warm {
                Some(w) => min_altitude_warm(&m, cons, inner, w)?,
                None => min_altitude(&m, cons, inner)?,
            };
            let flights = r.search.flights;
            return match (r.min_altitude, r.search.evaluation, r.search.best_infeasible) {
                (Some(h), Some(eval), _) => Ok(Point {
                    objective: h,
                    eval,
                    summary: r.search.summary,
                    flights,
                }),
                (_, _, Some(b)) => Ok(Point {
                    objective: inner.range.1,
                    eval: b.evaluation,
                    summary: None,
                    flights,
                }),
                _ => Err(DesignError::Invariant {
                    what: "the inner search returned neither an answer nor a best point",
                }),
            };
        }
        let a = self.ev.assess(&m, || describe(&settings[..self.vars.len()]))?;
        let objective = match self.objective {
            Objective::CanopyArea => {
                let at = self.ev.for_variant(&m);
                let areas = self.vars.iter().filter(|v| v.param.is_canopy_area());
                areas.map(|v| at.value(&v.path, v.param)).sum::<Result<f64>>()?
            }
            Objective::ImpactVelocity => self.ev.constraints().impact_velocity.of(&a.summary),
            _ => a
                .summary
                .parachutes
                .iter()
                .filter_map(|p| p.peak_load)
                .fold(0.0, f64::max),
        };
        Ok(Point {
            objective,
            eval: a.evaluation,
            summary: Some(a.summary),
            flights: 1,
        })
    }
}
