//! A formulation plus pair terms of a researcher's own.

use sph_core::equation::{PairEquation, evaluate_with};
use sph_core::operators::Interactions;
use sph_core::{Kernel, Real, RegisteredFields};

use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates};
use crate::integrator::TimeStep;
use crate::projection::{PressureProblem, ProjectionOutput, SolveReport, StepKind};

/// `formulation` with the rates of the pair equation `terms` added to its own:
///
/// ```text
/// dv_i/dt   = a_i(formulation) + a_i(terms)
/// drho_i/dt = drho_i/dt(formulation) + drho_i/dt(terms)
/// ```
///
/// Everything else is the formulation's: its name, density evolution, viscosity for the
/// time step, pre-pass, step kind, default time step and pressure projection (for a
/// projection scheme the terms join the non-pressure rates, before the solve). `terms` is
/// any [`PairEquation`] whose output is [`Rates`], run through the same evaluator, so it
/// takes the vector paths too; a tuple of two formulations' worth of terms is written as
/// one equation.
///
/// ```
/// use sph_kernels::WendlandC2;
/// use sph_schemes::{DeltaSph, Formulation, TensileCorrection, WithTerms};
/// // delta-SPH with Monaghan's (2000) artificial pressure, particles 0.01 m apart, h = 1.3 dx.
/// let tensile = TensileCorrection::new::<_, 2>(&WendlandC2, 0.01, 0.013)?;
/// let corrected = WithTerms::new(DeltaSph::<f64, 2>::new(0.02)?, tensile);
/// assert_eq!(Formulation::<f64, 2>::name(&corrected), "delta-SPH");
/// # Ok::<(), sph_schemes::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct WithTerms<F, T> {
    /// The formulation.
    pub formulation: F,
    /// The added pair terms.
    pub terms: T,
}

impl<F, T> WithTerms<F, T> {
    /// `formulation` plus `terms`.
    pub fn new(formulation: F, terms: T) -> Self {
        WithTerms { formulation, terms }
    }
}

impl<R, const D: usize, F, T> Formulation<R, D> for WithTerms<F, T>
where
    R: Real,
    F: Formulation<R, D>,
    T: PairEquation<R, D, Output = Rates<R, D>> + Send,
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
        evaluate_with(
            &self.terms,
            interactions,
            out,
            |rates: &mut Rates<R, D>, added| {
                rates.acceleration += added.acceleration;
                rates.density_rate += added.density_rate;
            },
        );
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
        self.formulation.advanced_fields()
    }

    fn field_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        rates: &mut RegisteredFields<R, D>,
        particle_rates: &mut [Rates<R, D>],
    ) -> Result<(), Error> {
        self.formulation
            .field_rates(interactions, fields, rates, particle_rates)
    }
}
