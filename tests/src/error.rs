//! The error of the harnesses that run whole cases (the tanks, the channel, the drop).

use crate::PropertyFailure;

/// Why a validation harness could not give its report, or which bound its report broke.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// An input the core rejects: a wall model, an equation of state, particles.
    #[error(transparent)]
    Input(#[from] sph_core::Error),
    /// A simulation that could not be built or that stopped; a blow-up names the step, the
    /// time and the particle.
    #[error(transparent)]
    Run(#[from] sph_schemes::Error),
    /// A reference table that cannot be read.
    #[error("{source}; set SPH_REFERENCE_DIR to the folder holding {name}")]
    Reference {
        /// The table's file name.
        name: String,
        /// What reading it said.
        source: sph_io::Error,
    },
    /// A lookup a reference table cannot answer (a column it lacks, a value off its range).
    #[error(transparent)]
    Table(#[from] sph_io::Error),
    /// A measured value beyond its bound, with the whole report in the detail.
    #[error(transparent)]
    Property(#[from] PropertyFailure),
}
