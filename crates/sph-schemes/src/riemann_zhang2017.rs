//! Riemann-SPH (Zhang, Hu & Adams 2017, "A weakly compressible SPH method based on a
//! low-dissipation Riemann solver", J. Comput. Phys. 335, 605-620).
//!
//! Each pair `i, j` solves a one-dimensional Riemann problem along `e_ij = -r_ij / |r_ij|`
//! (from `i` towards `j`) with left state `(rho_i, U_L = v_i . e_ij, P_L = p_i)` and right state
//! `(rho_j, U_R = v_j . e_ij, P_R = p_j)`. The linearised solver with the low-dissipation
//! limiter gives
//!
//! ```text
//! U*   = (U_L + U_R) / 2 + (P_L - P_R) / (2 rho_bar c_bar)
//! P*   = (P_L + P_R) / 2 + rho_bar beta (U_L - U_R) / 2,    beta = min(eta max(U_L - U_R, 0), c_bar)
//! v*   = U* e_ij + (v_bar - U_bar e_ij)
//! drho_i/dt = 2 rho_i sum_j (m_j / rho_j) (v_i - v*) . grad_i W_ij
//! dv_i/dt   = -2 sum_j m_j P* / (rho_i rho_j) grad_i W_ij + g
//! ```
//!
//! with pair means `rho_bar`, `c_bar`, `v_bar`, `U_bar` and `eta = 3`. Dissipation acts only
//! in compression (`U_L > U_R`); `P*` is symmetric in `i, j`, so momentum is conserved.

use sph_core::operators::Interactions;
use sph_core::{Kernel, Real, Vector};

use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates};

/// The Riemann-SPH scheme of Zhang, Hu & Adams (2017).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiemannSph<R> {
    eta: R,
}

impl<R: Real> Default for RiemannSph<R> {
    fn default() -> Self {
        RiemannSph { eta: R::of(3.0) }
    }
}

impl<R: Real> RiemannSph<R> {
    /// The scheme with the paper's limiter coefficient `eta = 3`.
    pub fn new() -> Self {
        Self::default()
    }

    /// The scheme with another limiter coefficient (`eta` large gives the plain
    /// linearised solver, `beta = c_bar` in compression).
    pub fn with_limiter(eta: R) -> Result<Self, Error> {
        if !(eta.finite() && eta >= R::zero()) {
            return Err(Error::Parameter {
                name: "eta",
                value: eta.to_f64(),
                expected: "finite and non-negative",
            });
        }
        Ok(RiemannSph { eta })
    }

    /// The limiter coefficient.
    pub fn eta(&self) -> R {
        self.eta
    }
}

impl<R: Real, const D: usize> Formulation<R, D> for RiemannSph<R> {
    fn name(&self) -> &'static str {
        "Riemann-SPH"
    }

    fn density_evolution(&self) -> DensityEvolution {
        DensityEvolution::Continuity
    }

    fn kinematic_viscosity(&self, _rho0: R, _h: R, _c0: R) -> Option<R> {
        None
    }

    #[inline]
    fn rates<K: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K>, i: usize) -> Rates<R, D> {
        let f = &it.fluid;
        let (vi, rho_i, pi, ci) = (f.v[i], f.rho[i], f.p[i], f.c[i]);
        let half = R::of(0.5);
        let mut drho = R::zero();
        let mut a = Vector::<R, D>::zeros();
        it.for_each_pair(i, |pair| {
            // The one-dimensional Riemann problem along the pair's direction (a wall
            // element's normal for the boundary integral).
            let Some(e) = pair.direction() else {
                return;
            };
            let (ul, ur) = (vi.dot(&e), pair.v.dot(&e));
            let rho_bar = (rho_i + pair.rho) * half;
            let c_bar = (ci + pair.c) * half;
            let u_bar = (ul + ur) * half;
            let u_star = u_bar + (pi - pair.p) / (R::of(2.0) * rho_bar * c_bar);
            let beta = (self.eta * (ul - ur).max(R::zero())).min(c_bar);
            let p_star = (pi + pair.p) * half + rho_bar * beta * (ul - ur) * half;
            let v_star = e * (u_star - u_bar) + (vi + pair.v) * half;
            drho += (vi - v_star).dot(&pair.volume_gradient());
            a -= pair.mass_gradient() * (p_star / pair.rho);
        });
        let two = R::of(2.0);
        Rates {
            acceleration: it.renormalise(i, a * (two / rho_i)),
            density_rate: drho * (two * rho_i / it.gamma(i)),
        }
    }
}
