//! The trait every formulation implements, and the choices they share.

use serde::{Deserialize, Serialize};
use sph_core::equation::LanePair;
use sph_core::lane::{Lane, NoSums, Terms};
use sph_core::operators::{ArtificialViscosity, ClosedWallShear, Interactions, Pair};
use sph_core::{Kernel, Real, RegisteredFields, Vector, terms};

use crate::Error;
use crate::integrator::TimeStep;
use crate::projection::{PressureProblem, ProjectionOutput, SolveReport, StepKind};

/// The time rates of one particle: acceleration (without the body force) and density rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates<R: Real, const D: usize> {
    /// `dv_i/dt` from the pair forces.
    pub acceleration: Vector<R, D>,
    /// `drho_i/dt` (ignored under [`DensityEvolution::Summation`]).
    pub density_rate: R,
}

impl<R: Real, const D: usize> Rates<R, D> {
    /// No acceleration, no density rate.
    pub fn zero() -> Self {
        Rates {
            acceleration: Vector::<R, D>::zeros(),
            density_rate: R::zero(),
        }
    }
}

/// How densities evolve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityEvolution {
    /// Integrated from the continuity equation `drho_i/dt` (the default).
    #[default]
    Continuity,
    /// Recomputed at every evaluation by summation, `rho_i = sum_j m_j W_ij`.
    Summation,
}

/// The viscous term of a formulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Viscosity<R> {
    /// Inviscid.
    None,
    /// Monaghan's artificial viscosity `Pi_ij` (Monaghan & Gingold 1983).
    Artificial(ArtificialViscosity<R>),
    /// The Morris, Fox & Zhu (1997) laminar viscous term with dynamic viscosity `mu`
    /// (uniform), `m_j 2 mu (r_ij . grad W_ij) / (rho_i rho_j (r_ij^2 + eta^2)) v_ij`;
    /// [`Viscosity::morris`] gives the paper's `eta^2 = 0.01 h^2`.
    Morris {
        /// Dynamic viscosity.
        mu: R,
        /// `eta^2 / h^2`, the regularisation of `1 / r_ij^2` (Morris et al. 1997: 0.01).
        /// It biases the operator: on a lattice (quintic spline, `h = 1.2 dx`) the paper's
        /// value answers a Laplacian 0.83 % low, 1e-4 answers it 0.07 % low. Every kernel
        /// of `sph-kernels` has `W'(r) / r` finite at `r = 0`, so a small value is safe
        /// between particles; at a wall (boundary integral) it keeps `1 / delta^2` finite.
        regularisation: R,
    },
}

impl<R: Real> Viscosity<R> {
    /// The Morris, Fox & Zhu (1997) term with dynamic viscosity `mu` and the paper's
    /// regularisation `eta^2 = 0.01 h^2`.
    pub fn morris(mu: R) -> Self {
        Viscosity::Morris {
            mu,
            regularisation: R::of(0.01),
        }
    }

    /// The kinematic viscosity the term represents (for the viscous time-step criterion):
    /// `mu / rho0` for Morris, `alpha h c0 / (2 (D + 2))` for the artificial form.
    pub fn kinematic<const D: usize>(&self, rho0: R, h: R, c0: R) -> Option<R> {
        match *self {
            Viscosity::None => None,
            Viscosity::Morris { mu, .. } => Some(mu / rho0),
            Viscosity::Artificial(av) => Some(av.alpha * h * c0 / R::of(2.0 * (D as f64 + 2.0))),
        }
    }

    /// The viscous acceleration of one pair.
    #[inline(always)]
    pub fn pair_acceleration<const D: usize>(
        &self,
        pair: &sph_core::operators::Pair<R, D>,
        v_i: &Vector<R, D>,
        rho_i: R,
        c_i: R,
    ) -> Vector<R, D> {
        match *self {
            Viscosity::None => Vector::<R, D>::zeros(),
            Viscosity::Artificial(av) => -pair.mass_gradient() * av.pi(pair, v_i, rho_i, c_i),
            Viscosity::Morris { mu, regularisation } => {
                sph_core::operators::morris_term(pair, v_i, rho_i, mu, regularisation)
            }
        }
    }

    /// Calls `op` with this term as its own type ([`PairViscosity`]), so that a pair
    /// equation is compiled for one term rather than matching on it per pair. `closed`
    /// selects the Morris term with the wall shear closed against the particles
    /// ([`Interactions::closes_wall_shear`]).
    #[inline(always)]
    pub fn dispatch<const D: usize, Op: WithPairViscosity<R, D>>(
        &self,
        closed: bool,
        op: Op,
    ) -> Op::Output {
        match *self {
            Viscosity::None => op.with(Inviscid),
            Viscosity::Artificial(av) => op.with(av),
            Viscosity::Morris { mu, regularisation } if closed => {
                op.with(ClosedMorris { mu, regularisation })
            }
            Viscosity::Morris { mu, regularisation } => op.with(MorrisTerm { mu, regularisation }),
        }
    }
}

/// A viscous pair term over lanes: one of [`Viscosity`]'s terms as a type of its own
/// ([`Viscosity::dispatch`]), for use inside a [`PairEquation`](sph_core::equation::PairEquation).
pub trait PairViscosity<R: Real, const D: usize>: Copy + Send + Sync {
    /// What the term sums besides the acceleration (`()` for all but the closed wall
    /// shear).
    type Sums<L: Lane<R>>: Terms<Mask = L::Mask, Scalar = Self::Sums<R>>;

    /// The viscous acceleration of one pair of particle `i` (velocity `v_i`, density
    /// `rho_i`, sound speed `c_i`), and the pair's share of the term's own sums.
    fn pair<L: Lane<R>>(
        &self,
        pair: &LanePair<L, D>,
        v_i: &[L; D],
        rho_i: L,
        c_i: L,
    ) -> ([L; D], Self::Sums<L>);

    /// What the term adds to particle `i`'s finished acceleration sum `a`.
    fn finish(&self, a: Vector<R, D>, sums: &Self::Sums<R>) -> Vector<R, D>;
}

/// An operation generic over the viscous term ([`Viscosity::dispatch`]).
pub trait WithPairViscosity<R: Real, const D: usize> {
    /// What the operation returns.
    type Output;
    /// Runs it with the term `viscosity`.
    fn with<V: PairViscosity<R, D>>(self, viscosity: V) -> Self::Output;
}

/// [`Viscosity::None`].
#[derive(Clone, Copy, Debug)]
pub struct Inviscid;

impl<R: Real, const D: usize> PairViscosity<R, D> for Inviscid {
    type Sums<L: Lane<R>> = NoSums<L>;
    #[inline(always)]
    fn pair<L: Lane<R>>(&self, _: &LanePair<L, D>, _: &[L; D], _: L, _: L) -> ([L; D], NoSums<L>) {
        ([L::empty(); D], NoSums::empty())
    }
    #[inline(always)]
    fn finish(&self, a: Vector<R, D>, _: &NoSums<R>) -> Vector<R, D> {
        a
    }
}

/// [`Viscosity::Artificial`]: `-m_j Pi_ij grad W_ij`.
impl<R: Real, const D: usize> PairViscosity<R, D> for ArtificialViscosity<R> {
    type Sums<L: Lane<R>> = NoSums<L>;
    #[inline(always)]
    fn pair<L: Lane<R>>(
        &self,
        pair: &LanePair<L, D>,
        v_i: &[L; D],
        rho_i: L,
        c_i: L,
    ) -> ([L; D], NoSums<L>) {
        (
            terms::artificial_acceleration(self, pair, v_i, rho_i, c_i),
            NoSums::empty(),
        )
    }
    #[inline(always)]
    fn finish(&self, a: Vector<R, D>, _: &NoSums<R>) -> Vector<R, D> {
        a
    }
}

/// [`Viscosity::Morris`]: [`sph_core::terms::morris`].
#[derive(Clone, Copy, Debug)]
pub struct MorrisTerm<R> {
    mu: R,
    regularisation: R,
}

impl<R: Real, const D: usize> PairViscosity<R, D> for MorrisTerm<R> {
    type Sums<L: Lane<R>> = NoSums<L>;
    #[inline(always)]
    fn pair<L: Lane<R>>(
        &self,
        pair: &LanePair<L, D>,
        v_i: &[L; D],
        rho_i: L,
        _: L,
    ) -> ([L; D], NoSums<L>) {
        (
            terms::morris(pair, v_i, rho_i, self.mu, self.regularisation),
            NoSums::empty(),
        )
    }
    #[inline(always)]
    fn finish(&self, a: Vector<R, D>, _: &NoSums<R>) -> Vector<R, D> {
        a
    }
}

/// [`Viscosity::Morris`] beside walls whose shear is closed against the particles
/// ([`WallShear::ParticleClosed`](sph_core::WallShear::ParticleClosed),
/// [`sph_core::terms::closed_shear`]).
#[derive(Clone, Copy, Debug)]
pub struct ClosedMorris<R> {
    mu: R,
    regularisation: R,
}

impl<R: Real, const D: usize> PairViscosity<R, D> for ClosedMorris<R> {
    type Sums<L: Lane<R>> = terms::ClosedShearSums<L, D>;
    #[inline(always)]
    fn pair<L: Lane<R>>(
        &self,
        pair: &LanePair<L, D>,
        v_i: &[L; D],
        rho_i: L,
        _: L,
    ) -> ([L; D], terms::ClosedShearSums<L, D>) {
        terms::closed_shear(pair, v_i, rho_i, self.mu, self.regularisation)
    }
    #[inline(always)]
    fn finish(&self, a: Vector<R, D>, sums: &terms::ClosedShearSums<R, D>) -> Vector<R, D> {
        a + terms::closed_shear_finish(sums)
    }
}

/// One particle's viscous sum over its partners: [`Viscosity::pair_acceleration`] per
/// pair, or, for the Morris term beside boundary-integral walls whose wall shear is
/// [`WallShear::ParticleClosed`](sph_core::WallShear::ParticleClosed), the closed sum of
/// [`ClosedWallShear`], whose wall term needs the whole neighbourhood. The caller adds what
/// [`ViscousSum::add`] returns into its own accumulator (in pair order, so that a formulation
/// fusing its pressure and viscous terms keeps its summation order) and then
/// [`ViscousSum::finish`] (zero unless the wall shear is closed).
#[derive(Clone, Copy, Debug)]
pub struct ViscousSum<R: Real, const D: usize> {
    viscosity: Viscosity<R>,
    closed: Option<ClosedWallShear<R, D>>,
}

impl<R: Real, const D: usize> ViscousSum<R, D> {
    /// An empty sum for `viscosity` over the partners `it` gives.
    #[inline]
    pub fn new<K: Kernel<R, D>>(viscosity: &Viscosity<R>, it: &Interactions<'_, R, D, K>) -> Self {
        let closed = match *viscosity {
            Viscosity::Morris { mu, regularisation } if it.closes_wall_shear() => {
                Some(ClosedWallShear::new(mu, regularisation))
            }
            _ => None,
        };
        ViscousSum {
            viscosity: *viscosity,
            closed,
        }
    }

    /// The viscous acceleration of one pair of particle `i` (velocity `v_i`, density
    /// `rho_i`, sound speed `c_i`); a closed wall's surface points return zero here and
    /// enter through [`ViscousSum::finish`].
    #[inline(always)]
    pub fn add(&mut self, pair: &Pair<R, D>, v_i: &Vector<R, D>, rho_i: R, c_i: R) -> Vector<R, D> {
        match &mut self.closed {
            Some(closed) => closed.add(pair, v_i, rho_i),
            None => self.viscosity.pair_acceleration(pair, v_i, rho_i, c_i),
        }
    }

    /// The closed wall term, `G_i (b_i . n_i)` (zero unless the wall shear is closed).
    #[inline]
    pub fn finish(&self) -> Vector<R, D> {
        match &self.closed {
            Some(closed) => closed.finish(),
            None => Vector::<R, D>::zeros(),
        }
    }
}

/// A weakly compressible formulation: the pair sums that give each particle's rates.
///
/// The driver ([`crate::Simulation`]) refreshes neighbours, densities (by summation where
/// asked), pressures from the equation of state, volumes and sound speeds, then calls
/// [`Formulation::pre_pass`] once and [`Formulation::rates`] for every particle in
/// parallel. A formulation only reads [`Interactions`], so it works with every kernel,
/// finder and boundary model; it must not depend on the order in which particles are
/// visited (the result has to be bit-identical for any thread count). The driver may
/// reorder the particles between evaluations (for locality), so per-particle state a
/// formulation keeps must be recomputed in `pre_pass`, not carried over.
pub trait Formulation<R: Real, const D: usize>: Send + Sync {
    /// A short name for tables and errors.
    fn name(&self) -> &'static str;

    /// How densities evolve.
    fn density_evolution(&self) -> DensityEvolution;

    /// The kinematic viscosity the formulation applies (for the time-step criterion), if
    /// any, given `rho0`, `h` and `c0`.
    fn kinematic_viscosity(&self, rho0: R, h: R, c0: R) -> Option<R>;

    /// Per-evaluation work over all particles before the rates (delta-SPH computes its
    /// renormalised density gradients here). Buffers are kept between calls.
    fn pre_pass<K: Kernel<R, D>>(&mut self, _interactions: &Interactions<'_, R, D, K>) {}

    /// The rates of every fluid particle into `out` (one entry per particle; for a
    /// [`StepKind::Projection`] formulation, the non-pressure rates: the viscous
    /// acceleration, no density rate). The built-in formulations run their pair
    /// equations through [`sph_core::equation::evaluate`].
    fn rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        out: &mut [Rates<R, D>],
    );

    /// How the formulation advances a step (default [`StepKind::Explicit`]).
    fn step_kind(&self) -> StepKind {
        StepKind::Explicit
    }

    /// The time-step control a simulation starts with unless told otherwise: the weakly
    /// compressible criteria for an explicit formulation,
    /// [`crate::AdaptiveTimeStep::projection`] for a projection one.
    fn default_time_step(&self) -> TimeStep<R> {
        match self.step_kind() {
            StepKind::Explicit => TimeStep::default(),
            StepKind::Projection => TimeStep::Adaptive(crate::AdaptiveTimeStep::projection()),
        }
    }

    /// For [`StepKind::Projection`] formulations: solves the step's pressures so that the
    /// predicted density is the rest density, and writes pressures, predicted densities and
    /// total accelerations to `out`. The driver calls it once per step, at `x^n`, after
    /// the non-pressure rates; an explicit formulation is never asked and refuses.
    fn project<K: Kernel<R, D>>(
        &mut self,
        _problem: &PressureProblem<'_, R, D, K>,
        _out: ProjectionOutput<'_, R, D>,
    ) -> Result<SolveReport, Error> {
        Err(Error::Parameter {
            name: "projection",
            value: 0.0,
            expected: "a formulation of the incompressible family (PCISPH, IISPH)",
        })
    }

    /// The registered fields whose rates [`Formulation::field_rates`] adds to: none, unless
    /// the formulation carries field equations ([`crate::WithFieldEquation`]). The driver
    /// integrates exactly these, with the integrator that advances the density.
    fn advanced_fields(&self) -> Vec<String> {
        Vec::new()
    }

    /// Adds `d f_i / dt` of every advanced field `f` to `rates` (which holds the advanced
    /// fields, zeroed by the driver), and what the fields add to `dv/dt` and `drho/dt` (a
    /// buoyancy, a stress divergence) to `particle_rates` (the formulation's own rates, before
    /// the body force), at the state of [`Formulation::rates`]'s evaluation. Called when
    /// any field is registered.
    fn field_rates<K: Kernel<R, D>>(
        &self,
        _interactions: &Interactions<'_, R, D, K>,
        _fields: &RegisteredFields<R, D>,
        _rates: &mut RegisteredFields<R, D>,
        _particle_rates: &mut [Rates<R, D>],
    ) -> Result<(), Error> {
        Ok(())
    }
}
