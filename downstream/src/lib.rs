//! Components written outside the sph workspace against its public traits: Lucy's kernel
//! (Lucy 1977), a laminar viscosity (Lo & Shao 2003) to add to a formulation, and
//! a dye field of its own with its diffusion equation.

use sph_core::equation::{LanePair, PairEquation, ParticleLanes, evaluate_with};
use sph_core::lane::{Lane, dot, sub};
use sph_core::operators::Interactions;
use sph_core::{Kernel, Real, RegisteredFields, Vector};
use sph_schemes::{FieldEquation, Rates};

/// Lucy's quartic kernel (Lucy 1977) with support `2h`:
///
/// ```text
/// f(q) = (1 + 3q/2) (1 - q/2)^3          0 <= q < 2
/// f'(q) = -3 q (1 - q/2)^2
/// sigma_1 = 5/8,  sigma_2 = 5 / (4 pi),  sigma_3 = 105 / (128 pi)
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct Lucy;

impl<R: Real, const D: usize> Kernel<R, D> for Lucy {
    const NAME: &'static str = "Lucy quartic";
    const SUPPORT: f64 = 2.0;

    fn sigma() -> f64 {
        use std::f64::consts::PI;
        sph_kernels::per_dim::<D>(5.0 / 8.0, 5.0 / (4.0 * PI), 105.0 / (128.0 * PI))
    }

    fn f(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        (R::one() + R::of(1.5) * q) * t * t * t
    }

    fn df_dq(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        R::of(-3.0) * q * t * t
    }

    fn df_dq_over_q(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        R::of(-3.0) * t * t
    }
}

/// The laminar viscosity of Lo & Shao (2003), added to a formulation with
/// [`sph_schemes::WithTerms`]:
///
/// ```text
/// dv_i/dt = sum_j 4 nu m_j (r_ij . grad_i W_ij) / ((rho_i + rho_j) (r_ij^2 + 0.01 h^2)) v_ij
/// ```
///
/// with `r_ij = x_i - x_j`, `v_ij = v_i - v_j`. Each pair's forces `m_i dv_i/dt` are equal
/// and opposite, so linear momentum is conserved; at rest it vanishes. Fluid pairs only:
/// walls are free-slip for this term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaminarViscosity<R> {
    /// The kinematic viscosity `nu`.
    pub nu: R,
}

impl<R: Real, const D: usize> PairEquation<R, D> for LaminarViscosity<R> {
    /// `(v_i, rho_i)`.
    type Own<L: Lane<R>> = ([L; D], L);
    type Sum<L: Lane<R>> = [L; D];
    type Output = Rates<R, D>;

    #[inline(always)]
    fn own<L: Lane<R>>(&self, i: &ParticleLanes<L, D>) -> ([L; D], L) {
        (i.v, i.rho)
    }

    #[inline(always)]
    fn pair<L: Lane<R>>(&self, (v_i, rho_i): &([L; D], L), pair: &LanePair<L, D>) -> [L; D] {
        let r2 = dot(&pair.r_ij, &pair.r_ij);
        let s = L::splat(R::of(4.0)) * pair.mass * dot(&pair.r_ij, &pair.grad_w)
            / ((*rho_i + pair.rho) * (r2 + L::splat(R::of(0.01)) * pair.h * pair.h));
        let s = L::select(pair.contributor, L::empty(), s);
        let v_ij = sub(v_i, &pair.v);
        sph_core::each!(k => v_ij[k] * s)
    }

    fn finish<K: Kernel<R, D>>(
        &self,
        _: &Interactions<'_, R, D, K>,
        _: usize,
        a: [R; D],
    ) -> Rates<R, D> {
        Rates {
            acceleration: Vector::<R, D>::from(a) * self.nu,
            density_rate: R::zero(),
        }
    }
}

/// A passive dye of concentration `C` (a registered scalar field, per unit mass) diffusing
/// with diffusivity `d`, Brookshaw's (1985) Laplacian in a form that conserves
/// `sum_i m_i C_i` to round-off:
///
/// ```text
/// dC_i/dt = d sum_j m_j (1/rho_i + 1/rho_j) (C_i - C_j) F_ij,    grad_i W_ij = r_ij F_ij
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DyeDiffusion<R> {
    /// The registered field.
    pub field: String,
    /// `d`.
    pub diffusivity: R,
}

/// The pair sum of [`DyeDiffusion`] over the borrowed concentrations.
struct DyeSum<'a, R> {
    concentration: &'a [R],
    diffusivity: R,
}

impl<R: Real, const D: usize> PairEquation<R, D> for DyeSum<'_, R> {
    /// `(C_i, 1 / rho_i)`.
    type Own<L: Lane<R>> = (L, L);
    type Sum<L: Lane<R>> = L;
    type Output = R;

    #[inline(always)]
    fn own<L: Lane<R>>(&self, i: &ParticleLanes<L, D>) -> (L, L) {
        (
            i.gather_scalar(self.concentration),
            L::splat(R::one()) / i.rho,
        )
    }

    #[inline(always)]
    fn pair<L: Lane<R>>(&self, &(c_i, inv_rho_i): &(L, L), pair: &LanePair<L, D>) -> L {
        let c_j = pair.gather_scalar(self.concentration);
        let r2 = dot(&pair.r_ij, &pair.r_ij);
        let f = dot(&pair.r_ij, &pair.grad_w) / r2;
        let term = pair.mass * (inv_rho_i + L::splat(R::one()) / pair.rho) * (c_i - c_j) * f;
        let fluid = L::select(pair.contributor, L::empty(), term);
        L::select(r2.greater_than(L::empty()), fluid, L::empty())
    }

    fn finish<K: Kernel<R, D>>(&self, _: &Interactions<'_, R, D, K>, _: usize, sum: R) -> R {
        sum * self.diffusivity
    }
}

impl<R: Real, const D: usize> FieldEquation<R, D> for DyeDiffusion<R> {
    fn advanced_fields(&self) -> Vec<String> {
        vec![self.field.clone()]
    }

    fn add_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        rates: &mut RegisteredFields<R, D>,
    ) -> Result<(), sph_schemes::Error> {
        let sum = DyeSum {
            concentration: fields.scalar(&self.field)?,
            diffusivity: self.diffusivity,
        };
        evaluate_with(
            &sum,
            interactions,
            rates.scalar_mut(&self.field)?,
            |r: &mut R, v| *r += v,
        );
        Ok(())
    }
}
