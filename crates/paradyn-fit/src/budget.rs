//! The fit's bound on work: a wall-clock limit and a limit on inner solves, checked at every
//! evaluation of the outer search and at every profile point, so that a fit always ends —
//! with its answer or with [`FitError::TimeLimit`] / [`FitError::IterationLimit`].
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::error::FitError;

/// Shared by the search and the profile threads.
#[derive(Debug)]
pub struct Budget {
    start: Instant,
    limit: Duration,
    max_evaluations: u64,
    evaluations: AtomicU64,
}

impl Budget {
    /// A budget of `limit` wall-clock time and `max_evaluations` inner solves from now.
    pub fn new(limit: Duration, max_evaluations: u64) -> Self {
        Self {
            start: Instant::now(),
            limit,
            max_evaluations,
            evaluations: AtomicU64::new(0),
        }
    }

    /// Count one inner solve of `stage`; an error once either limit is passed.
    pub fn charge(&self, stage: &str) -> Result<(), FitError> {
        let n = self.evaluations.fetch_add(1, Ordering::Relaxed) + 1;
        if n > self.max_evaluations {
            return Err(FitError::IterationLimit {
                stage: format!("{stage} (inner solves of the whole fit)"),
                limit: self.max_evaluations,
            });
        }
        self.check_time(stage)
    }

    /// An error once the time limit is passed.
    pub fn check_time(&self, stage: &str) -> Result<(), FitError> {
        if self.start.elapsed() > self.limit {
            return Err(FitError::TimeLimit {
                stage: stage.into(),
                limit_s: self.limit.as_secs_f64(),
            });
        }
        Ok(())
    }

    /// Inner solves so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_end_in_errors() {
        let b = Budget::new(Duration::from_secs(3600), 2);
        assert!(b.charge("x").is_ok() && b.charge("x").is_ok());
        assert!(matches!(
            b.charge("x"),
            Err(FitError::IterationLimit { limit: 2, .. })
        ));
        let b = Budget::new(Duration::ZERO, 10);
        std::thread::sleep(Duration::from_millis(2));
        assert!(matches!(b.charge("grid"), Err(FitError::TimeLimit { .. })));
    }
}
