//! A formulation plus equations on registered fields.

use sph_core::operators::Interactions;
use sph_core::{Kernel, Real, RegisteredFields};

use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates};
use crate::integrator::TimeStep;
use crate::projection::{PressureProblem, ProjectionOutput, SolveReport, StepKind};

/// The rates of registered per-particle fields ([`RegisteredFields`]): a temperature's
/// `dT/dt`, a stress tensor's `dσ/dt`.
///
/// An equation names the fields it advances; the driver holds their rates, zeroes them
/// before each evaluation, hands them to [`FieldEquation::add_rates`] (after the
/// formulation's own rates, at the same state) and integrates the fields with the
/// integrator that advances the density. Pair sums go through the one evaluator
/// ([`sph_core::equation::evaluate_with`]), so a field equation takes the vector paths too.
/// A tuple of equations is an equation (each adds its rates in turn).
pub trait FieldEquation<R: Real, const D: usize>: Send + Sync {
    /// The registered fields whose rates it adds to.
    fn advanced_fields(&self) -> Vec<String>;

    /// Adds `d f_i / dt` of each advanced field to `rates` (the advanced fields, by name).
    /// Errors: a field it reads is not registered, or holds a value it cannot use.
    fn add_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        rates: &mut RegisteredFields<R, D>,
    ) -> Result<(), Error>;

    /// Adds what the fields contribute to `dv_i/dt` and `drho_i/dt` (a buoyancy from a
    /// temperature, a stress divergence) to `particle_rates`, the formulation's rates
    /// before the body force. None by default.
    fn add_particle_rates<K: Kernel<R, D>>(
        &self,
        _interactions: &Interactions<'_, R, D, K>,
        _fields: &RegisteredFields<R, D>,
        _particle_rates: &mut [Rates<R, D>],
    ) -> Result<(), Error> {
        Ok(())
    }
}

impl<R: Real, const D: usize, A: FieldEquation<R, D>, B: FieldEquation<R, D>> FieldEquation<R, D>
    for (A, B)
{
    fn advanced_fields(&self) -> Vec<String> {
        let mut names = self.0.advanced_fields();
        for name in self.1.advanced_fields() {
            if !names.contains(&name) {
                names.push(name);
            }
        }
        names
    }

    fn add_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        rates: &mut RegisteredFields<R, D>,
    ) -> Result<(), Error> {
        self.0.add_rates(interactions, fields, rates)?;
        self.1.add_rates(interactions, fields, rates)
    }

    fn add_particle_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        particle_rates: &mut [Rates<R, D>],
    ) -> Result<(), Error> {
        self.0
            .add_particle_rates(interactions, fields, particle_rates)?;
        self.1
            .add_particle_rates(interactions, fields, particle_rates)
    }
}

/// `formulation` with the field equations `equations`: the formulation's rates and
/// everything else of it unchanged (name, density evolution, pre-pass, step kind, default
/// time step, projection), plus the rates of the fields `equations` advance and what they
/// add to the particles' rates ([`FieldEquation::add_particle_rates`]).
///
/// ```
/// use sph_core::{EquationOfState, Particles, RegisteredFields, SmoothingLength, Vector};
/// use sph_schemes::{HeatConduction, SimulationBuilder, Viscosity, Wcsph, WithFieldEquation};
///
/// // A row of fluid at rest, hot on the left and cold on the right, conducting heat.
/// let dx = 0.1_f64;
/// let n = 40;
/// let x: Vec<Vector<f64, 2>> = (0..n)
///     .map(|k| Vector::<f64, 2>::new((k % 20) as f64 * dx, (k / 20) as f64 * dx))
///     .collect();
/// let particles = Particles::new(
///     x.clone(), vec![Vector::<f64, 2>::zeros(); n], vec![dx * dx; n], vec![1.0; n],
///     SmoothingLength::Uniform(1.3 * dx),
/// )?;
/// let mut fields = RegisteredFields::new(n);
/// fields.register_scalar("temperature", x.iter().map(|x| if x[0] < 1.0 { 1.0 } else { 0.0 }).collect())?;
/// fields.register_scalar("conductivity", vec![0.01; n])?;
/// fields.register_scalar("heat_capacity", vec![1.0; n])?;
/// let formulation = WithFieldEquation::new(Wcsph::new(Viscosity::None), HeatConduction::new());
/// let eos = EquationOfState::cole(1.0, 10.0)?;
/// let mut sim = SimulationBuilder::new(particles, formulation, eos).fields(fields).build()?;
/// let energy = |sim: &sph_schemes::Simulation<f64, 2, _>| -> f64 {
///     sim.fields().scalar("temperature").unwrap().iter().map(|t| t * dx * dx).sum()
/// };
/// let before = energy(&sim);
/// sim.step()?;
/// // Heat flows from hot to cold; the total is conserved to round-off.
/// assert!((energy(&sim) - before).abs() < 1e-12);
/// # Ok::<(), sph_schemes::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct WithFieldEquation<F, E> {
    /// The formulation.
    pub formulation: F,
    /// The field equations.
    pub equations: E,
}

impl<F, E> WithFieldEquation<F, E> {
    /// `formulation` plus `equations`.
    pub fn new(formulation: F, equations: E) -> Self {
        WithFieldEquation {
            formulation,
            equations,
        }
    }
}

impl<R, const D: usize, F, E> Formulation<R, D> for WithFieldEquation<F, E>
where
    R: Real,
    F: Formulation<R, D>,
    E: FieldEquation<R, D>,
{
    fn name(&self) -> &'static str {
        self.formulation.name()
    }

    fn density_evolution(&self) -> DensityEvolution {
        self.formulation.density_evolution()
    }

    fn kinematic_viscosity(&self, rho0: R, h: R, c0: R) -> Option<R> {
        self.formulation.kinematic_viscosity(rho0, h, c0)
    }

    fn pre_pass<K: Kernel<R, D>>(&mut self, interactions: &Interactions<'_, R, D, K>) {
        self.formulation.pre_pass(interactions);
    }

    fn rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        out: &mut [Rates<R, D>],
    ) {
        self.formulation.rates(interactions, out);
    }

    fn step_kind(&self) -> StepKind {
        self.formulation.step_kind()
    }

    fn default_time_step(&self) -> TimeStep<R> {
        self.formulation.default_time_step()
    }

    fn project<K: Kernel<R, D>>(
        &mut self,
        problem: &PressureProblem<'_, R, D, K>,
        out: ProjectionOutput<'_, R, D>,
    ) -> Result<SolveReport, Error> {
        self.formulation.project(problem, out)
    }

    fn advanced_fields(&self) -> Vec<String> {
        let mut names = self.formulation.advanced_fields();
        for name in self.equations.advanced_fields() {
            if !names.contains(&name) {
                names.push(name);
            }
        }
        names
    }

    fn field_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        rates: &mut RegisteredFields<R, D>,
        particle_rates: &mut [Rates<R, D>],
    ) -> Result<(), Error> {
        self.formulation
            .field_rates(interactions, fields, rates, particle_rates)?;
        self.equations.add_rates(interactions, fields, rates)?;
        self.equations
            .add_particle_rates(interactions, fields, particle_rates)
    }
}
