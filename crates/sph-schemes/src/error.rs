use sph_core::Field;

/// Why a run was stopped as blown up.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BlowUpCause {
    /// A NaN or infinite value appeared.
    #[error("{field} is not finite ({value})")]
    NonFinite {
        /// The field.
        field: Field,
        /// The value found.
        value: f64,
    },
    /// The density left the allowed band around the reference density.
    #[error("density ratio rho/rho0 = {ratio} outside [{min}, {max}]")]
    DensityRatio {
        /// `rho / rho0`.
        ratio: f64,
        /// The lower bound.
        min: f64,
        /// The upper bound.
        max: f64,
    },
    /// A registered field's value is NaN or infinite.
    #[error("registered field {name:?} is not finite ({value})")]
    NonFiniteField {
        /// The field's name.
        name: String,
        /// The value found (one component).
        value: f64,
    },
    /// The particle left a bounded domain.
    #[error("the particle left the domain on axis {axis} (coordinate {value})")]
    LeftDomain {
        /// The axis.
        axis: usize,
        /// The coordinate.
        value: f64,
    },
}

/// Errors of the sph-schemes crate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Bad input (particles, domain, parameters), found before anything ran.
    #[error(transparent)]
    Input(#[from] sph_core::Error),
    /// A parameter of a formulation, filter, integrator or time-step control is out of range.
    #[error("{name} = {value} is out of range: {expected}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// The run blew up: the state after `step` steps at simulated `time` is not usable.
    #[error("blow-up at step {step}, time {time}, particle {particle}: {cause}")]
    BlowUp {
        /// The step that produced the bad state (1 for the first step).
        step: u64,
        /// The simulated time reached by that step.
        time: f64,
        /// The first offending particle.
        particle: usize,
        /// What was wrong.
        #[source]
        cause: BlowUpCause,
    },
}
