use std::fmt;

use serde::{Deserialize, Serialize};

/// A per-particle field of [`crate::Particles`] or an input array, named in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Field {
    /// Positions `x`.
    Position,
    /// Velocities `v`.
    Velocity,
    /// Masses `m`.
    Mass,
    /// Densities `rho`.
    Density,
    /// Pressures `p`.
    Pressure,
    /// Smoothing lengths `h`.
    SmoothingLength,
    /// Query points of a neighbour search.
    QueryPoint,
    /// Per-query search radii.
    SearchRadius,
    /// Volumes `m / rho`.
    Volume,
    /// Sound speeds `c(rho)`.
    SoundSpeed,
    /// Areas (lengths in 2D) of surface quadrature points.
    Area,
    /// Unit normals of surface quadrature points.
    Normal,
    /// The rows of a neighbour list.
    NeighborRows,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Field::Position => "position",
            Field::Velocity => "velocity",
            Field::Mass => "mass",
            Field::Density => "density",
            Field::Pressure => "pressure",
            Field::SmoothingLength => "smoothing length",
            Field::QueryPoint => "query point",
            Field::SearchRadius => "search radius",
            Field::Volume => "volume",
            Field::SoundSpeed => "sound speed",
            Field::Area => "area",
            Field::Normal => "normal",
            Field::NeighborRows => "neighbour list",
        })
    }
}

/// Everything that can be wrong with the input to the sph crates.
///
/// Offending values are stored as `f64` whatever the simulation's scalar, so the type is
/// not generic. Each variant names what was wrong and where (field, particle, axis).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A particle set or point set with no entries.
    #[error("the {what} is empty")]
    Empty {
        /// What was empty ("particle set", "point set").
        what: &'static str,
    },
    /// Two arrays that must have one entry per particle differ in length.
    #[error("{field} has {found} entries, expected {expected} (one per particle)")]
    LengthMismatch {
        /// The field whose length is wrong.
        field: Field,
        /// The number of particles.
        expected: usize,
        /// The length found.
        found: usize,
    },
    /// A NaN or infinite component.
    #[error("{field} of particle {index} is not finite (component {component}: {value})")]
    NonFinite {
        /// The field holding the value.
        field: Field,
        /// The particle (or point) index.
        index: usize,
        /// The vector component (0 for scalars).
        component: usize,
        /// The value found.
        value: f64,
    },
    /// A value that must be strictly positive is zero or negative.
    #[error("{field} of particle {index} must be positive, got {value}")]
    NonPositive {
        /// The field holding the value.
        field: Field,
        /// The particle index.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// A search radius, smoothing length or other parameter that must be positive and finite.
    #[error("{name} must be positive and finite, got {value}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value found.
        value: f64,
    },
    /// A parameter outside the values allowed, which are named.
    #[error("{name} must be {expected}, got {value}")]
    ParameterOutOfRange {
        /// The parameter's name.
        name: &'static str,
        /// The value found.
        value: f64,
        /// The values allowed.
        expected: &'static str,
    },
    /// A domain whose bounds are not finite or not increasing along an axis.
    #[error(
        "domain axis {axis}: lower bound {lower} must be finite and below the upper bound {upper}"
    )]
    InvalidDomain {
        /// The axis.
        axis: usize,
        /// The lower bound.
        lower: f64,
        /// The upper bound.
        upper: f64,
    },
    /// A point outside a bounded (or periodic) domain.
    #[error(
        "point {index} lies outside the domain on axis {axis}: {value} not in [{lower}, {upper}]"
    )]
    OutsideDomain {
        /// The point index.
        index: usize,
        /// The axis.
        axis: usize,
        /// The coordinate.
        value: f64,
        /// The domain's lower bound on that axis.
        lower: f64,
        /// The domain's upper bound on that axis.
        upper: f64,
    },
    /// A search radius larger than half the period of a periodic axis, where a point
    /// would meet two images of the same neighbour.
    #[error("search radius {radius} exceeds half the period {period} of periodic axis {axis}")]
    RadiusExceedsHalfPeriod {
        /// The periodic axis.
        axis: usize,
        /// The search radius.
        radius: f64,
        /// The period along that axis.
        period: f64,
    },
    /// A permutation that is not a bijection of `0..len`.
    #[error("invalid permutation: {reason}")]
    InvalidPermutation {
        /// Why it is not a permutation.
        reason: String,
    },
    /// A permutation applied to a set of another length.
    #[error("permutation of length {permutation} applied to {len} entries")]
    PermutationLength {
        /// The permutation's length.
        permutation: usize,
        /// The length of the data it was applied to.
        len: usize,
    },
    /// Malformed CSR neighbour-list arrays.
    #[error("invalid neighbour list: {reason}")]
    InvalidNeighborList {
        /// What is wrong with the arrays.
        reason: String,
    },
    /// More points or neighbour pairs than a `u32` index can address.
    #[error("{what} count {count} exceeds the u32 index range")]
    IndexOverflow {
        /// What overflowed ("points", "neighbour pairs").
        what: &'static str,
        /// The count.
        count: usize,
    },
    /// A per-query search radius larger than the radius the finder was built for.
    #[error(
        "search radius {radius} of query {index} exceeds the radius {built} the finder was built for"
    )]
    RadiusAboveBuilt {
        /// The query index.
        index: usize,
        /// Its radius.
        radius: f64,
        /// The built radius.
        built: f64,
    },
    /// A query made before the finder was built over a point set.
    #[error("the neighbour finder has not been built over a point set")]
    NotBuilt,
    /// A registered field's name that is empty or already taken.
    #[error("cannot register a field named {name:?}: {reason}")]
    FieldName {
        /// The name asked for.
        name: String,
        /// Why it cannot be used ("already registered", "empty").
        reason: &'static str,
    },
    /// A registered field that is not there, or not of the kind asked for.
    #[error("no registered {kind} field named {name:?} (registered: {registered})")]
    UnknownField {
        /// The name asked for.
        name: String,
        /// The kind asked for.
        kind: crate::FieldKind,
        /// The names registered, comma-separated.
        registered: String,
    },
    /// A registered field's values that do not hold one entry per particle.
    #[error("field {name:?} has {found} values, expected {expected} ({components} per particle)")]
    FieldLength {
        /// The field.
        name: String,
        /// Particles times components.
        expected: usize,
        /// The number of values found.
        found: usize,
        /// Components per particle.
        components: usize,
    },
    /// A value of a registered field outside what it may hold.
    #[error("field {name:?} of particle {index} must be {expected}, got {value}")]
    FieldValue {
        /// The field.
        name: String,
        /// The particle.
        index: usize,
        /// The value found (one component).
        value: f64,
        /// What it must be ("finite", "positive and finite").
        expected: &'static str,
    },
}
