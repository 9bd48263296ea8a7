//! The sph property suites, as library functions that run on any implementation.
//!
//! Each `check_*` function takes a component (a type implementing one of the workspace's
//! traits), runs proptest strategies over bounded, deterministic inputs, and returns either
//! a report of what it measured or a [`PropertyFailure`] naming the property that failed,
//! the smallest input found, and by how much it failed. The workspace's own tests call
//! them for every kernel and finder it ships; an outside crate calls them the same way on
//! its own types.
//!
//! - [`check_kernel`]: normalisation, positivity, compact support, monotonicity, the
//!   derivative against finite differences, antisymmetry of the gradient, and zeroth-order
//!   consistency (Shepard and gradient sums) on regular lattices with `h/dx` in [1, 2].
//! - [`check_neighbor_search`]: exact agreement with [`sph_neighbors::BruteForce`], row for
//!   row and in order, on uniform, clustered, lattice, coincident and exactly-at-`r`
//!   point sets in unbounded, bounded and periodic domains; per-query radii; identical
//!   lists for 1, 2 and 4 threads; errors for non-finite points and bad radii.
//!
//! # Running the suite on your own kernel
//!
//! Add `sph-tests` as a dev-dependency, then in a test:
//!
//! ```
//! use sph_core::Real;
//! use sph_kernels::Kernel;
//! use sph_tests::{KernelCheckConfig, check_kernel};
//!
//! /// A kernel of your own: the Lucy (1977) quartic, support h, f = (1 + 3q)(1 - q)^3.
//! #[derive(Clone, Copy, Debug, Default)]
//! struct Lucy;
//!
//! impl<R: Real> Kernel<R, 2> for Lucy {
//!     const NAME: &'static str = "Lucy quartic";
//!     const SUPPORT: f64 = 1.0;
//!     fn sigma() -> f64 { 5.0 / std::f64::consts::PI }
//!     fn f(q: R) -> R { let t = R::one() - q; (R::one() + R::of(3.0) * q) * t * t * t }
//!     fn df_dq(q: R) -> R { let t = R::one() - q; R::of(-12.0) * q * t * t }
//! }
//!
//! // Its support is h, not 2h: sample the lattice at h/dx in [2, 4] instead of [1, 2].
//! let mut config = KernelCheckConfig::for_precision::<f64>(0.03, 0.2).with_cases(32);
//! config.h_over_dx = (2.0, 4.0);
//! let report = check_kernel::<f64, Lucy, 2>(Lucy, &config).expect("Lucy passes");
//! assert!(report.integral_error < 1e-10);
//! println!("{report}");
//! ```
//!
//! A kernel that breaks a property is rejected with the property's name: see
//! `tests/all.rs`, where a mis-normalised cubic spline and a finder that drops points at
//! exactly `r` are both caught.

#[cfg(feature = "schemes")]
mod boundary;
#[cfg(feature = "schemes")]
mod boundary_model;
#[cfg(feature = "schemes")]
mod equation;
#[cfg(feature = "schemes")]
mod error;
mod kernel;
mod neighbors;
mod point_sets;
#[cfg(feature = "schemes")]
mod scheme;
#[cfg(feature = "schemes")]
pub mod validation;

#[cfg(feature = "schemes")]
pub use boundary::{
    ChannelGeometry, CollapsingColumnConfig, CollapsingColumnReport, ErrorLine, HydrostaticBounds,
    HydrostaticReport, HydrostaticTankConfig, PoiseuilleConfig, PoiseuilleReport, SlopedTankConfig,
    SlopedTankGeometry, SlopedTankReport, SolveSummary, TankGeometry, WallCrossing,
    check_boundary_hydrostatic, lattice_gradient_moment, lattice_points, morris_lattice_response,
    particles_at, run_collapsing_column, run_hydrostatic_tank, run_poiseuille, run_sloped_tank,
};
#[cfg(feature = "schemes")]
pub use boundary_model::{BoundaryCheckConfig, BoundaryModelReport, check_boundary_model};
#[cfg(feature = "schemes")]
pub use equation::{OutputBits, check_equation_paths};
#[cfg(feature = "schemes")]
pub use error::SuiteError;
pub use kernel::{KernelCheckConfig, KernelReport, check_kernel};
pub use neighbors::{NeighborCheckConfig, NeighborReport, check_neighbor_search};
pub use point_sets::{PointSet, PointSetKind, SplitMix64};
#[cfg(feature = "schemes")]
pub use scheme::{
    CloudSpec, OperatorFixture, OperatorReport, SchemeCheckConfig, SchemeReport, check_operators,
    check_scheme_conservation,
};

use proptest::test_runner::{Config, RngAlgorithm, TestError, TestRng, TestRunner};

/// A property that failed: which one, on what input, and by how much.
#[derive(Clone, Debug, PartialEq)]
pub struct PropertyFailure {
    /// The component's name (kernel or finder).
    pub component: String,
    /// The short name of the property, e.g. `"normalisation"` or `"matches brute force"`.
    pub property: &'static str,
    /// The failing (shrunk) input and the measured discrepancy.
    pub detail: String,
}

impl std::fmt::Display for PropertyFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: property '{}' failed: {}",
            self.component, self.property, self.detail
        )
    }
}

impl std::error::Error for PropertyFailure {}

/// A proptest runner with a fixed seed (results are reproducible run to run) and no
/// failure persistence (nothing is written next to the caller's sources).
pub(crate) fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 256,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

/// Runs one property and converts a proptest failure into a [`PropertyFailure`].
pub(crate) fn run_property<S: proptest::strategy::Strategy>(
    component: &str,
    property: &'static str,
    cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), proptest::test_runner::TestCaseError>,
) -> Result<(), PropertyFailure>
where
    S::Value: std::fmt::Debug,
{
    runner(cases)
        .run(&strategy, test)
        .map_err(|e| PropertyFailure {
            component: component.to_string(),
            property,
            detail: match e {
                TestError::Fail(reason, input) => format!("{reason} (input {input:?})"),
                TestError::Abort(reason) => format!("aborted: {reason}"),
            },
        })
}

/// The README's Rust example, compiled and run as a doctest so it cannot rot.
#[doc = include_str!("../../README.md")]
#[cfg(all(doctest, feature = "schemes"))]
pub struct ReadmeExample;
