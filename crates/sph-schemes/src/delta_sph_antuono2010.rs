//! delta-SPH (Antuono, Colagrossi, Marrone & Molteni 2010, "Free-surface flows solved by
//! means of SPH schemes with numerical diffusive terms", Comput. Phys. Commun. 181, 532-549;
//! Marrone, Antuono, Colagrossi, Colicchio, Le Touzé & Graziani 2011, "delta-SPH model for
//! simulating violent impact flows", Comput. Methods Appl. Mech. Engrg. 200, 1526-1542).
//!
//! With `r_ji = x_j - x_i`, `V_j = m_j / rho_j`, `c0` the reference sound speed:
//!
//! ```text
//! drho_i/dt = -rho_i sum_j (v_j - v_i) . grad_i W_ij V_j + delta h c0 sum_j psi_ij . grad_i W_ij V_j
//! psi_ij    = 2 (rho_j - rho_i) r_ji / |r_ji|^2 - (<grad rho>^L_i + <grad rho>^L_j)
//! <grad rho>^L_i = sum_j (rho_j - rho_i) L_i grad_i W_ij V_j      (renormalised gradient)
//! dv_i/dt   = -1 / rho_i sum_j (p_i + p_j) grad_i W_ij V_j
//!             + alpha h c0 rho0 / rho_i sum_j pi_ij grad_i W_ij V_j + g,
//! pi_ij     = (v_j - v_i) . r_ji / |r_ji|^2
//! ```
//!
//! `delta = 0.1` (Antuono et al. 2010); `alpha` is the artificial viscosity of Marrone et
//! al. 2011 (0 gives the inviscid scheme). With per-particle smoothing lengths `h` is taken
//! inside the sums as the pair's `h_ij = (h_i + h_j) / 2`, which keeps the viscous pair
//! force antisymmetric (the papers use one `h`). The density gradients are computed in
//! [`Formulation::pre_pass`] with the correction matrix `L_i` of every particle; where `L_i`
//! does not exist (a particle with too few neighbours) the uncorrected gradient is used.

use rayon::prelude::*;
use sph_core::operators::Interactions;
use sph_core::parallel::PARTICLES_PER_TASK;
use sph_core::{Kernel, Real, Vector};

use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates};

/// The delta-SPH scheme of Antuono et al. (2010) with the momentum equation of Marrone et
/// al. (2011).
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaSph<R: Real, const D: usize> {
    delta: R,
    alpha: R,
    density_gradient: Vec<Vector<R, D>>,
}

impl<R: Real, const D: usize> DeltaSph<R, D> {
    /// delta-SPH with the papers' `delta = 0.1` and artificial viscosity `alpha`.
    pub fn new(alpha: R) -> Result<Self, Error> {
        Self::with_delta(R::of(0.1), alpha)
    }

    /// delta-SPH with an explicit diffusion coefficient.
    pub fn with_delta(delta: R, alpha: R) -> Result<Self, Error> {
        for (name, value) in [("delta", delta), ("alpha", alpha)] {
            if !(value.finite() && value >= R::zero()) {
                return Err(Error::Parameter {
                    name,
                    value: value.to_f64(),
                    expected: "finite and non-negative",
                });
            }
        }
        Ok(DeltaSph {
            delta,
            alpha,
            density_gradient: Vec::new(),
        })
    }

    /// The diffusion coefficient `delta`.
    pub fn delta(&self) -> R {
        self.delta
    }

    /// The renormalised density gradients of the last evaluation.
    pub fn density_gradients(&self) -> &[Vector<R, D>] {
        &self.density_gradient
    }
}

impl<R: Real, const D: usize> Formulation<R, D> for DeltaSph<R, D> {
    fn name(&self) -> &'static str {
        "delta-SPH"
    }

    fn density_evolution(&self) -> DensityEvolution {
        DensityEvolution::Continuity
    }

    fn kinematic_viscosity(&self, _rho0: R, h: R, c0: R) -> Option<R> {
        // Marrone et al. 2011: nu = alpha h c0 / (2 (D + 2)) for this form.
        (self.alpha > R::zero()).then(|| self.alpha * h * c0 / R::of(2.0 * (D as f64 + 2.0)))
    }

    fn pre_pass<K: Kernel<R, D>>(&mut self, it: &Interactions<'_, R, D, K>) {
        self.density_gradient
            .resize(it.len(), Vector::<R, D>::zeros());
        self.density_gradient
            .par_iter_mut()
            .enumerate()
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(i, g)| {
                let rho_i = it.fluid.rho[i];
                let correction = it.correction_matrix(i);
                *g = it.renormalised_gradient(i, &correction, rho_i, |pair| pair.rho);
            });
    }

    #[inline]
    fn rates<K: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K>, i: usize) -> Rates<R, D> {
        let f = &it.fluid;
        let (vi, rho_i, pi) = (f.v[i], f.rho[i], f.p[i]);
        let gi = self.density_gradient[i];
        let c0 = it.eos.c0();
        let two = R::of(2.0);
        let mut div = R::zero();
        let mut diffusion = R::zero();
        let mut pressure = Vector::<R, D>::zeros();
        let mut viscous = Vector::<R, D>::zeros();
        it.for_each_pair(i, |pair| {
            let vg = pair.volume_gradient();
            let v_ji = pair.v - vi;
            div += v_ji.dot(&vg);
            pressure += vg * (pi + pair.p);
            let r2 = pair.r * pair.r;
            if r2 > R::zero() {
                // r_ji = -r_ij. A boundary contributor has no gradient of its own: it
                // takes i's, which is the mirror-consistent choice for particle walls.
                let gj = match pair.partner {
                    sph_core::operators::Partner::Fluid(j) => self.density_gradient[j as usize],
                    sph_core::operators::Partner::Boundary(_) => gi,
                };
                let psi = -pair.r_ij * (two * (pair.rho - rho_i) / r2) - (gi + gj);
                // h enters per pair as the symmetric h_ij: with per-particle smoothing
                // lengths a factor h_i outside the sum would break the antisymmetry of the
                // viscous pair force (and momentum conservation).
                diffusion += psi.dot(&vg) * pair.h;
                let v_ji_viscous = pair.v_viscous - vi;
                viscous += vg * (pair.h * v_ji_viscous.dot(&-pair.r_ij) / r2);
            }
        });
        let rho0 = it.eos.rho0();
        let acceleration = it.renormalise(
            i,
            -pressure / rho_i + viscous * (self.alpha * c0 * rho0 / rho_i),
        );
        Rates {
            acceleration,
            density_rate: (-rho_i * div + self.delta * c0 * diffusion) / it.gamma(i),
        }
    }
}
