//! Weakly compressible SPH (Monaghan 1994, "Simulating free surface flows with SPH",
//! J. Comput. Phys. 110, 399-406).
//!
//! ```text
//! drho_i/dt = sum_j m_j (v_i - v_j) . grad_i W_ij                       (continuity)
//!   or rho_i = sum_j m_j W_ij                                           (summation)
//! dv_i/dt   = -sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2 + Pi_ij) grad_i W_ij + g
//!             [+ Morris, Fox & Zhu (1997) viscous term instead of Pi_ij]
//! p_i       = rho0 c0^2 / 7 ((rho_i / rho0)^7 - 1)                     (Cole)
//! ```
//!
//! `Pi_ij` is Monaghan's artificial viscosity ([`sph_core::operators::ArtificialViscosity`]).
//! The pressure term is the symmetric gradient, antisymmetric in `i, j`, so linear and
//! angular momentum are conserved by the pair forces.

use sph_core::equation::{LanePair, PairEquation, ParticleLanes, evaluate};
use sph_core::lane::Lane;
use sph_core::operators::Interactions;
use sph_core::terms::{continuity, symmetric};
use sph_core::{Kernel, Real, Vector};

use crate::formulation::{
    DensityEvolution, Formulation, PairViscosity, Rates, Viscosity, WithPairViscosity,
};

/// Monaghan's (1994) WCSPH.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wcsph<R> {
    /// Continuity or summation density.
    pub density: DensityEvolution,
    /// The viscous term.
    pub viscosity: Viscosity<R>,
}

impl<R: Real> Wcsph<R> {
    /// WCSPH with continuity density and the given viscous term.
    pub fn new(viscosity: Viscosity<R>) -> Self {
        Wcsph {
            density: DensityEvolution::Continuity,
            viscosity,
        }
    }

    /// The same with summation density.
    pub fn with_summation_density(mut self) -> Self {
        self.density = DensityEvolution::Summation;
        self
    }

    /// Runs `op` with the pair equation of this formulation beside the walls of `it`.
    #[inline]
    pub fn with_equation<const D: usize, K: Kernel<R, D>, Op: WithWcsphEquation<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        op: Op,
    ) -> Op::Output {
        self.viscosity
            .dispatch(it.closes_wall_shear(), Dispatched(op))
    }
}

impl<R: Real, const D: usize> Formulation<R, D> for Wcsph<R> {
    fn name(&self) -> &'static str {
        match self.density {
            DensityEvolution::Continuity => "WCSPH",
            DensityEvolution::Summation => "WCSPH (summation density)",
        }
    }

    fn density_evolution(&self) -> DensityEvolution {
        self.density
    }

    fn kinematic_viscosity(&self, rho0: R, h: R, c0: R) -> Option<R> {
        self.viscosity.kinematic::<D>(rho0, h, c0)
    }

    fn rates<K: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K>, out: &mut [Rates<R, D>]) {
        self.with_equation(it, Evaluate { it, out });
    }
}

/// The pair equation of WCSPH with viscous term `V`:
///
/// ```text
/// drho_i/dt = sum_j m_j (v_i - v_j) . grad_i W_ij / gamma_i
/// dv_i/dt   = sum_j [viscous_ij - m_j (p_i / rho_i^2 + p_j / rho_j^2) grad_i W_ij] / gamma_i
/// ```
///
/// (each pair's whole force summed once: a sum for each of its parts would double the
/// dependent additions per pair).
#[derive(Clone, Copy, Debug)]
pub struct WcsphEquation<V> {
    /// The viscous term.
    pub viscosity: V,
}

/// What WCSPH's pairs read of particle `i`.
#[derive(Clone, Copy, Debug)]
pub struct WcsphOwn<L, const D: usize> {
    v: [L; D],
    rho: L,
    c: L,
    p_over_rho2: L,
}

impl<R: Real, const D: usize, V: PairViscosity<R, D>> PairEquation<R, D> for WcsphEquation<V> {
    type Own<L: Lane<R>> = WcsphOwn<L, D>;
    type Sum<L: Lane<R>> = (L, [L; D], V::Sums<L>);
    type Output = Rates<R, D>;

    #[inline(always)]
    fn own<L: Lane<R>>(&self, i: &ParticleLanes<L, D>) -> WcsphOwn<L, D> {
        WcsphOwn {
            v: i.v,
            rho: i.rho,
            c: i.c,
            p_over_rho2: i.p / (i.rho * i.rho),
        }
    }

    #[inline(always)]
    fn pair<L: Lane<R>>(&self, own: &WcsphOwn<L, D>, pair: &LanePair<L, D>) -> Self::Sum<L> {
        let drho = continuity(pair, &own.v);
        let (viscous, sums) = self.viscosity.pair(pair, &own.v, own.rho, own.c);
        let pressure = symmetric(pair, own.p_over_rho2, pair.p / (pair.rho * pair.rho));
        (drho, sph_core::each!(k => viscous[k] - pressure[k]), sums)
    }

    #[inline(always)]
    fn finish<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
        (drho, a, sums): Self::Sum<R>,
    ) -> Rates<R, D> {
        let a = self.viscosity.finish(Vector::<R, D>::from(a), &sums);
        Rates {
            acceleration: it.renormalise(i, a),
            density_rate: drho / it.gamma(i),
        }
    }
}

/// An operation generic over WCSPH's pair equation ([`Wcsph::with_equation`]).
pub trait WithWcsphEquation<R: Real, const D: usize> {
    /// What it returns.
    type Output;
    /// Runs it with `equation`.
    fn with<V: PairViscosity<R, D>>(self, equation: WcsphEquation<V>) -> Self::Output;
}

struct Dispatched<Op>(Op);

impl<R: Real, const D: usize, Op: WithWcsphEquation<R, D>> WithPairViscosity<R, D>
    for Dispatched<Op>
{
    type Output = Op::Output;
    #[inline(always)]
    fn with<V: PairViscosity<R, D>>(self, viscosity: V) -> Op::Output {
        self.0.with(WcsphEquation { viscosity })
    }
}

struct Evaluate<'i, 'a, 'o, R: Real, const D: usize, K> {
    it: &'i Interactions<'a, R, D, K>,
    out: &'o mut [Rates<R, D>],
}

impl<R: Real, const D: usize, K: Kernel<R, D>> WithWcsphEquation<R, D>
    for Evaluate<'_, '_, '_, R, D, K>
{
    type Output = ();
    fn with<V: PairViscosity<R, D>>(self, equation: WcsphEquation<V>) {
        evaluate(&equation, self.it, self.out);
    }
}
