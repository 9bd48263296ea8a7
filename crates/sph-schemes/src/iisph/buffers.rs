//! The per-step arrays of an IISPH solve, shared by the Jacobi sweeps and the faer solve.

use sph_core::{Real, Vector};

use crate::projection::{FluidGradients, WallPressure};

/// The per-step arrays of a solve (`rho` the summation densities at `x^n`).
#[derive(Clone, Debug, Default)]
pub(crate) struct IisphBuffers<R: Real, const D: usize> {
    pub(crate) rho: Vec<R>,
    pub(crate) v_adv: Vec<Vector<R, D>>,
    pub(crate) rho_adv: Vec<R>,
    pub(crate) a_ii: Vec<R>,
    pub(crate) p: Vec<R>,
    /// `p^{k-1}` of the Chebyshev iteration.
    pub(crate) p_last: Vec<R>,
    pub(crate) a_p: Vec<Vector<R, D>>,
    pub(crate) rho_pred: Vec<R>,
    pub(crate) wall: WallPressure<R>,
    pub(crate) gradients: FluidGradients<R, D>,
}
