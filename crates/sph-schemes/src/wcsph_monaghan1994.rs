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

use sph_core::operators::{
    Interactions, LANES, continuity_term, symmetric_term, symmetric_term_of_ratios,
};
use sph_core::{Kernel, Real, Vector};

use crate::formulation::{
    DensityEvolution, Formulation, PairViscosity, Rates, Viscosity, ViscousSum, WithPairViscosity,
    on_widest_simd,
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

    /// The rates from the pair loop in lanes ([`Interactions::pair_lanes`]) where the
    /// partners are particles, else from [`Wcsph::pairwise_rates`]; the same bits either way.
    #[inline]
    fn rates<K: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K>, i: usize) -> Rates<R, D> {
        if it.has_pair_lanes() {
            return on_widest_simd(LaneRates {
                it,
                i,
                viscosity: self.viscosity,
            });
        }
        self.pairwise_rates(it, i)
    }

    /// The rates of a cluster in lanes, one lane per particle
    /// ([`Interactions::cluster_partners`]) where cluster lists are given, else particle
    /// by particle; the same bits either way.
    #[inline]
    fn cluster_rates<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        c: usize,
        out: &mut [Rates<R, D>],
    ) {
        if it.has_clusters() {
            on_widest_simd(ClusterRates {
                it,
                c,
                viscosity: self.viscosity,
                out,
            });
            return;
        }
        let first = c * LANES;
        for (l, rates) in out.iter_mut().enumerate() {
            *rates = Formulation::<R, D>::rates(self, it, first + l);
        }
    }

    fn uses_cluster_lists(&self) -> bool {
        true
    }
}

impl<R: Real> Wcsph<R> {
    /// The rates of particle `i` from its partners one pair at a time
    /// ([`Interactions::for_each_pair`]): the reference that the lanes of
    /// [`Formulation::rates`] reproduce to the bit, and the path for surface contributors.
    #[inline]
    pub fn pairwise_rates<K: Kernel<R, D>, const D: usize>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
    ) -> Rates<R, D> {
        let f = &it.fluid;
        let (vi, rho_i, ci) = (f.v[i], f.rho[i], f.c[i]);
        let pi_over_rho2 = f.p[i] / (rho_i * rho_i);
        let mut drho = R::zero();
        let mut a = Vector::<R, D>::zeros();
        let mut viscous = ViscousSum::new(&self.viscosity, it);
        it.for_each_pair(i, |pair| {
            drho += continuity_term(pair, &vi);
            // One sum of the pair's whole force: a sum for each of its two parts would
            // double the dependent additions per pair.
            a += viscous.add(pair, &vi, rho_i, ci) - symmetric_term(pair, pi_over_rho2, pair.p);
        });
        Rates {
            acceleration: it.renormalise(i, a + viscous.finish()),
            density_rate: drho / it.gamma(i),
        }
    }
}

/// The rates of particle `i` from its partners in lanes: the same terms as the pair loop
/// of [`Wcsph::rates`], evaluated for [`LANES`] partners at once, then summed in row
/// order, so the same bits. Particle partners only (no surface contributors, hence no
/// closed wall shear).
struct LaneRates<'a, 'b, R: Real, const D: usize, K> {
    it: &'a Interactions<'b, R, D, K>,
    i: usize,
    viscosity: Viscosity<R>,
}

impl<R: Real, const D: usize, K: Kernel<R, D>> pulp::WithSimd for LaneRates<'_, '_, R, D, K> {
    type Output = Rates<R, D>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Rates<R, D> {
        let viscosity = self.viscosity;
        viscosity.dispatch(self)
    }
}

impl<R: Real, const D: usize, K: Kernel<R, D>> WithPairViscosity<R, D>
    for LaneRates<'_, '_, R, D, K>
{
    type Output = Rates<R, D>;

    #[inline(always)]
    fn with<V: PairViscosity<R, D>>(self, viscosity: V) -> Rates<R, D> {
        let (it, i) = (self.it, self.i);
        let f = &it.fluid;
        let (vi, rho_i, ci) = (f.v[i], f.rho[i], f.c[i]);
        let pi_over_rho2 = f.p[i] / (rho_i * rho_i);
        let mut drho = R::zero();
        let mut a = Vector::<R, D>::zeros();
        let mut blocks = it.pair_lanes(i);
        while let Some(lanes) = blocks.next_block() {
            let mut continuity = [R::zero(); LANES];
            let mut force = [[R::zero(); LANES]; D];
            for l in 0..LANES {
                let pair = lanes.pair(l);
                let active = lanes.active[l];
                let c = continuity_term(&pair, &vi);
                let da = viscosity.pair_acceleration(&pair, &vi, rho_i, ci)
                    - symmetric_term(&pair, pi_over_rho2, pair.p);
                continuity[l] = if active { c } else { R::zero() };
                for k in 0..D {
                    force[k][l] = if active { da[k] } else { R::zero() };
                }
            }
            for l in 0..LANES {
                drho += continuity[l];
                for k in 0..D {
                    a[k] += force[k][l];
                }
            }
        }
        Rates {
            acceleration: it.renormalise(i, a),
            density_rate: drho / it.gamma(i),
        }
    }
}

/// The rates of the [`LANES`] particles of cluster `c`, one per lane, against each partner
/// of the cluster in turn: the terms of [`Wcsph::pairwise_rates`], each lane's sum in its
/// own row order, so the same bits.
struct ClusterRates<'a, 'b, 'o, R: Real, const D: usize, K> {
    it: &'a Interactions<'b, R, D, K>,
    c: usize,
    viscosity: Viscosity<R>,
    out: &'o mut [Rates<R, D>],
}

impl<R: Real, const D: usize, K: Kernel<R, D>> pulp::WithSimd
    for ClusterRates<'_, '_, '_, R, D, K>
{
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let viscosity = self.viscosity;
        viscosity.dispatch(self)
    }
}

impl<R: Real, const D: usize, K: Kernel<R, D>> WithPairViscosity<R, D>
    for ClusterRates<'_, '_, '_, R, D, K>
{
    type Output = ();

    #[inline(always)]
    fn with<V: PairViscosity<R, D>>(self, viscosity: V) {
        let it = self.it;
        let mut partners = it.cluster_partners(self.c);
        let own = *partners.particles();
        let pi_over_rho2: [R; LANES] =
            core::array::from_fn(|l| own.p[l] / (own.rho[l] * own.rho[l]));
        let mut drho = [R::zero(); LANES];
        let mut a = [[R::zero(); LANES]; D];
        while let Some(lanes) = partners.next_partner() {
            let mut continuity = [R::zero(); LANES];
            let mut force = [[R::zero(); LANES]; D];
            for l in 0..LANES {
                let pair = lanes.pair(l);
                let vi = own.v(l);
                let c = continuity_term(&pair, &vi);
                let da = viscosity.pair_acceleration(&pair, &vi, own.rho[l], own.c[l])
                    - symmetric_term_of_ratios(&pair, pi_over_rho2[l], lanes.p_over_rho2[l]);
                let active = lanes.active[l];
                continuity[l] = if active { c } else { R::zero() };
                for k in 0..D {
                    force[k][l] = if active { da[k] } else { R::zero() };
                }
            }
            // The sums in a loop of their own: with the selects in the same loop, the
            // compiler keeps the sums in memory behind masked stores.
            for l in 0..LANES {
                drho[l] += continuity[l];
                for k in 0..D {
                    a[k][l] += force[k][l];
                }
            }
        }
        for (l, rates) in self.out.iter_mut().enumerate().take(own.count) {
            let i = own.first + l;
            let acceleration = Vector::<R, D>::from_fn(|k, _| a[k][l]);
            *rates = Rates {
                acceleration: it.renormalise(i, acceleration),
                density_rate: drho[l] / it.gamma(i),
            };
        }
    }
}
