//! The designer's one error enum.

/// Everything paradyn-design can fail with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A design input is invalid (a field of the `design` section, a flag, a variable).
    /// `path` names it: `design.max_opening_load.main`, `--vary`, `--altitude-range`.
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    /// The model rejected a value (e.g. an altitude outside the atmosphere model).
    #[error("{what}: {source}")]
    Model {
        what: String,
        #[source]
        source: paradyn_sim::Error,
    },
    /// A flight failed; `at` says which design point (e.g. `release.altitude = 512.3 m`).
    #[error("the flight at {at} failed: {source}")]
    Flight {
        at: String,
        #[source]
        source: paradyn_sim::Error,
    },
    /// A search would exceed its flight budget.
    #[error(
        "{what}: the flight budget of {limit} flights is exhausted (raise the limit or coarsen the search)"
    )]
    Budget { what: String, limit: usize },
    /// The optimiser itself failed.
    #[error("optimiser: {0}")]
    Optimizer(String),
}

impl DesignError {
    /// True for bad input (exit 2), false for a failed computation (exit 1).
    pub fn is_input(&self) -> bool {
        match self {
            Self::Invalid { .. } => true,
            Self::Model { source, .. } => source.is_input(),
            _ => false,
        }
    }

    pub(crate) fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, DesignError>;
