//! The wall-state extrapolation of Adami, Hu & Adams (2012, eqs. 22-28), shared by the
//! models whose wall points take their state from the fluid around them.

use sph_core::boundary::BoundaryContext;
use sph_core::operators::squared_norm;
use sph_core::{Kernel, Real, Vector};

/// A wall point's state extrapolated from the fluid within its kernel support.
pub(crate) struct WallState<R: Real, const D: usize> {
    /// `p_w = (sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf) / sum_f W_wf`.
    pub p: R,
    /// `rho_w = EOS^-1(p_w)`, or `rho0` where the pressure is below the EOS's range.
    pub rho: R,
    /// The Shepard-averaged fluid velocity `v~_w = sum_f v_f W_wf / sum_f W_wf`.
    pub v_mean: Vector<R, D>,
}

/// The state of wall point `w` at `x_w` (accelerating with `a_w`), or `None` when no fluid
/// particle is within reach.
pub(crate) fn wall_state<R: Real, const D: usize, K: Kernel<R, D>>(
    c: &BoundaryContext<'_, R, D, K>,
    w: usize,
    x_w: &Vector<R, D>,
    a_w: &Vector<R, D>,
) -> Option<WallState<R, D>> {
    let fluid = c.fluid;
    let (fx, fv, frho, fp) = (fluid.x(), fluid.v(), fluid.rho(), fluid.p());
    let mut sum_w = R::zero();
    let mut sum_p = R::zero();
    let mut sum_rho_r = Vector::<R, D>::zeros();
    let mut sum_v = Vector::<R, D>::zeros();
    for &f in c.fluid_near_contributor.neighbors(w) {
        let f = f as usize;
        let r_wf = c.domain.separation(x_w, &fx[f]);
        let r2 = squared_norm(&r_wf);
        if r2 > c.cutoff_squared {
            continue;
        }
        let weight = c.kernel.w(r2.sqrt(), fluid.h(f));
        sum_w += weight;
        sum_p += fp[f] * weight;
        sum_rho_r += r_wf * (frho[f] * weight);
        sum_v += fv[f] * weight;
    }
    if sum_w <= R::zero() {
        return None;
    }
    let p = (sum_p + (c.body_force - a_w).dot(&sum_rho_r)) / sum_w;
    let density = c.eos.density(p);
    // Below the EOS's minimum pressure there is no density; keep the wall at rest density
    // rather than poison the sums.
    let rho = if density.finite() && density > R::zero() {
        density
    } else {
        c.eos.rho0()
    };
    Some(WallState {
        p,
        rho,
        v_mean: sum_v / sum_w,
    })
}
