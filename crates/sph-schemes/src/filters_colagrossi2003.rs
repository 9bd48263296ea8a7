//! Density filters (Colagrossi & Landrini 2003, "Numerical simulation of interfacial flows
//! by smoothed particle hydrodynamics", J. Comput. Phys. 191, 448-475), applied to the
//! continuity density every few steps to remove its high-frequency noise.
//!
//! ```text
//! Shepard (zeroth order):  rho_i = sum_j m_j W_ij / sum_j V_j W_ij
//! MLS (first order):       rho_i = sum_j m_j W^MLS_ij,   W^MLS_ij = (beta_0 + beta_1 . r_ij) W_ij,
//!                          A_i (beta_0, beta_1) = (1, 0),
//!                          A_i = sum_j V_j W_ij [1, r_ij^T; r_ij, r_ij r_ij^T]
//! ```
//!
//! sums including `j = i`. The MLS filter reproduces linear density fields exactly (the
//! hydrostatic profile), Shepard only constant ones. `A_i` is inverted through its Schur
//! complement on the `D x D` block, `beta_1 = -beta_0 C^-1 b`,
//! `beta_0 = 1 / (a - b . C^-1 b)`; a particle whose block `C` is singular (too few
//! neighbours) falls back to Shepard.

use serde::{Deserialize, Serialize};
use sph_core::operators::Interactions;
use sph_core::{Kernel, Matrix, Real, Vector, try_inverse};

/// Which density filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityFilter {
    /// Shepard's zeroth-order renormalised sum.
    Shepard,
    /// The first-order moving-least-squares correction.
    Mls,
}

impl DensityFilter {
    /// The filtered density of particle `i`.
    pub fn filtered_density<R: Real, const D: usize, K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
    ) -> R {
        let f = &it.fluid;
        let w0 = it.kernel.w(R::zero(), it.h(i));
        match self {
            DensityFilter::Shepard => shepard(it, i, w0),
            DensityFilter::Mls => {
                let mut a = f.volume[i] * w0;
                let mut b = Vector::<R, D>::zeros();
                let mut c = Matrix::<R, D>::zeros();
                it.for_each_pair(i, |pair| {
                    let vw = pair.weight * pair.w;
                    a += vw;
                    b += pair.r_ij * vw;
                    c += pair.r_ij * pair.r_ij.transpose() * vw;
                });
                let Some(c_inv) = try_inverse(&c) else {
                    return shepard(it, i, w0);
                };
                let c_inv_b = c_inv * b;
                let schur = a - b.dot(&c_inv_b);
                if !(schur.finite() && schur > R::zero()) {
                    return shepard(it, i, w0);
                }
                let beta0 = R::one() / schur;
                let beta1 = -c_inv_b * beta0;
                let mut rho = f.m[i] * w0 * beta0;
                it.for_each_pair(i, |pair| {
                    rho += pair.mass * pair.w * (beta0 + beta1.dot(&pair.r_ij));
                });
                rho
            }
        }
    }
}

fn shepard<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    i: usize,
    w0: R,
) -> R {
    let f = &it.fluid;
    let mut num = f.m[i] * w0;
    let mut den = f.volume[i] * w0;
    it.for_each_pair(i, |pair| {
        num += pair.mass * pair.w;
        den += pair.weight * pair.w;
    });
    num / den
}

/// A filter applied after every `every`-th step (Colagrossi & Landrini used 20-30).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FilterSchedule {
    /// The filter.
    pub filter: DensityFilter,
    /// Apply after steps `every, 2 every, ...` (at least 1).
    pub every: u32,
}
