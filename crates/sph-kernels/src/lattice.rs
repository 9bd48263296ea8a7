use sph_core::{Real, Vector, assert_supported_dim};

use crate::Kernel;

/// Kernel sums over an infinite regular lattice, the zeroth-order consistency test of a
/// kernel at a given resolution `h / dx`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeSums<const D: usize> {
    /// The Shepard sum `sum_j V_j W(x - x_j, h)`; 1 for a perfectly consistent kernel.
    pub shepard: f64,
    /// `h sum_j V_j grad W(x - x_j, h)`, dimensionless; 0 for a perfectly consistent kernel.
    pub gradient: [f64; D],
    /// How many lattice points lie strictly inside the support.
    pub neighbors: usize,
}

impl<const D: usize> LatticeSums<D> {
    /// `|shepard - 1|`.
    pub fn shepard_error(&self) -> f64 {
        (self.shepard - 1.0).abs()
    }

    /// The Euclidean norm of [`LatticeSums::gradient`].
    pub fn gradient_error(&self) -> f64 {
        self.gradient.iter().map(|g| g * g).sum::<f64>().sqrt()
    }
}

/// Evaluates [`LatticeSums`] at the point `offset * dx` of a lattice of spacing `dx` with
/// nodes at `n * dx`, `n` in `Z^D`, volumes `V_j = dx^D` and smoothing length
/// `h = h_over_dx * dx`, in the precision `R`.
///
/// With `offset = [0; D]` the point is a lattice node (a particle of the lattice itself,
/// where the gradient sum cancels pairwise); other offsets probe between the nodes. The
/// sums are independent of `dx`, which is taken as 1.
///
/// ```
/// use sph_kernels::{QuinticSpline, lattice_sums};
/// let s = lattice_sums::<f64, QuinticSpline, 3>(QuinticSpline, 1.0, [0.25, 0.5, 0.0]);
/// assert!(s.shepard_error() < 1e-3, "{s:?}");
/// ```
pub fn lattice_sums<R: Real, K: Kernel<R, D>, const D: usize>(
    kernel: K,
    h_over_dx: f64,
    offset: [f64; D],
) -> LatticeSums<D> {
    assert_supported_dim::<D>();
    let h = R::of(h_over_dx);
    let reach = (K::SUPPORT * h_over_dx).ceil() as i64 + 1;
    let x = Vector::<R, D>::from_fn(|k, _| R::of(offset[k]));
    let mut shepard = R::zero();
    let mut gradient = Vector::<R, D>::zeros();
    let mut neighbors = 0;
    let side = (2 * reach + 1) as usize;
    for flat in 0..side.pow(D as u32) {
        let mut node = Vector::<R, D>::zeros();
        let mut rest = flat;
        for k in 0..D {
            node[k] = R::of((rest % side) as f64 - reach as f64);
            rest /= side;
        }
        let r_ij = x - node;
        let r = r_ij.norm();
        if r < kernel.support_radius(h) {
            neighbors += 1;
            shepard += kernel.w(r, h);
            gradient += kernel.grad(&r_ij, r, h);
        }
    }
    LatticeSums {
        shepard: shepard.to_f64(),
        gradient: std::array::from_fn(|k| (gradient[k] * h).to_f64()),
        neighbors,
    }
}
