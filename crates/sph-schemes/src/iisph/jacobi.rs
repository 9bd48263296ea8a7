//! The relaxed (and Chebyshev-accelerated) Jacobi sweeps of IISPH (Ihmsen et al. 2014;
//! Wang 2015 for the Chebyshev weights): the equations are in `ihmsen2014.rs`.

use rayon::prelude::*;
use sph_core::operators::{Interactions, Partner};
use sph_core::parallel::ELEMENTS_PER_TASK;
use sph_core::{Kernel, Real, Vector};

use super::buffers::IisphBuffers;
use crate::projection::{
    DensityErrors, FluidGradients, PressureTolerance, SolveReport, WallPressure, boundary_kernel,
    fill_predicted_density, fill_pressure_acceleration, partner_mass,
};

/// `a_ii` of the module docs.
/// (The fluid pairs' gradients are read from `gradients`.)
pub(super) fn diagonal<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    gradients: &FluidGradients<R, D>,
    i: usize,
    rho: &[R],
    wall: &WallPressure<R>,
    rho0: R,
    dt: R,
) -> R {
    let inv_rho2 = R::one() / (rho[i] * rho[i]);
    let inv_rho0_2 = R::one() / (rho0 * rho0);
    let (m, row, grad) = (
        it.fluid.m,
        it.fluid_pairs.neighbors(i),
        gradients.row(it, i),
    );
    let mut d_ii = Vector::<R, D>::zeros();
    for (&j, g) in row.iter().zip(grad) {
        d_ii -= g * (m[j as usize] * inv_rho2);
    }
    it.for_each_boundary_pair(i, |pair| {
        if let Partner::Boundary(k) = pair.partner {
            // p_i's own share in the extrapolated wall pressure, its kernel weight's
            // share (the coupling of p_i to the neighbours' walls is left out of the
            // diagonal).
            let share = wall.share(k as usize, boundary_kernel(it, pair));
            d_ii -= pair.grad_w * (rho0 * pair.weight * (inv_rho2 + share * inv_rho0_2));
        }
    });
    d_ii *= dt / it.gamma(i);
    let m_i = it.fluid.m[i];
    let mut s = R::zero();
    for (&j, g) in row.iter().zip(grad) {
        let j = j as usize;
        let d_ji = g * (dt * m_i * inv_rho2 / it.gamma(j));
        s += m[j] * (d_ii - d_ji).dot(g);
    }
    it.for_each_boundary_pair(i, |pair| {
        s += partner_mass(pair, rho0) * d_ii.dot(&pair.grad_w);
    });
    dt * s
}

/// Below this `|a_ii|` (relative to the filled-support value) a particle has too few
/// neighbours to be pressurised: it keeps `p = 0`, as in the paper.
fn isolated<R: Real>(a_ii: R, scale: R) -> bool {
    a_ii.abs() <= scale * R::of(1e-9)
}

/// The relaxed Jacobi sweeps, accelerated by Chebyshev semi-iteration with the
/// spectral-radius estimate `chebyshev` if one is given (the weights `w_k` of the module
/// docs; `w = 1` is the plain sweep).
pub(super) fn relaxed_jacobi<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    b: &mut IisphBuffers<R, D>,
    omega: R,
    chebyshev: Option<R>,
    dt: R,
    tolerance: &PressureTolerance<R>,
) -> SolveReport {
    let rho0 = it.eos.rho0();
    let scale = b.a_ii.iter().fold(R::zero(), |m, a| m.max(a.abs()));
    let mut report = SolveReport {
        rounds: 1,
        ..SolveReport::default()
    };
    b.p_last.clear();
    if chebyshev.is_some() {
        b.p_last.extend_from_slice(&b.p);
    }
    // The Chebyshev weight of the next update; `None` for a plain sweep.
    let mut weight: Option<R> = None;
    loop {
        fill_pressure_acceleration(it, &b.gradients, &b.p, &b.rho, &mut b.wall, &mut b.a_p);
        fill_predicted_density(it, &b.gradients, &b.rho_adv, &b.a_p, dt, &mut b.rho_pred);
        report.iterations += 1;
        report.errors = DensityErrors::measure_with(tolerance.measure, &b.rho_pred, &b.p, rho0);
        report.converged = tolerance.met(&report.errors);
        if (report.converged && report.iterations >= tolerance.min_iterations)
            || report.iterations >= tolerance.max_iterations
        {
            return report;
        }
        let (a_ii, rho_pred) = (&b.a_ii, &b.rho_pred);
        let jacobi = |i: usize, p: R| {
            if isolated(a_ii[i], scale) {
                R::zero()
            } else {
                (p + omega * (rho0 - rho_pred[i]) / a_ii[i]).max(R::zero())
            }
        };
        let Some(rho) = chebyshev else {
            b.p.par_iter_mut()
                .enumerate()
                .with_min_len(ELEMENTS_PER_TASK)
                .for_each(|(i, p)| *p = jacobi(i, *p));
            continue;
        };
        // The first update (after the first prediction) is the plain sweep's.
        let (two, four, rho2) = (R::of(2.0), R::of(4.0), rho * rho);
        weight = match weight {
            _ if report.iterations == 1 => None,
            None => Some(two / (two - rho2)),
            Some(w) => Some(four / (four - rho2 * w)),
        };
        b.p.par_iter_mut()
            .zip(b.p_last.par_iter_mut())
            .enumerate()
            .with_min_len(ELEMENTS_PER_TASK)
            .for_each(|(i, (p, last))| {
                let y = jacobi(i, *p);
                let next = match weight {
                    Some(w) => (*last + w * (y - *last)).max(R::zero()),
                    None => y,
                };
                *last = *p;
                *p = next;
            });
    }
}
