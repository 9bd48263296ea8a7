//! [`Metric::KernelInterpolation`](sph_io::Metric::KernelInterpolation): how well the SPH
//! sums over a particle set reproduce a smooth field and its gradient, the consistency
//! that every scheme's operators rest on.
//!
//! For a symmetric kernel the continuous interpolant `int f(y) W(x - y, h) dy` differs
//! from `f(x)` by `(1/2) sigma^2 laplacian f + O(h^4)`, `sigma^2` the kernel's second
//! moment along an axis, so by `O(h^2)` (Monaghan 2005, Rep. Prog. Phys. 68, 1703). The
//! particle sum adds its own error: on a regular lattice the Shepard sum `sum_j W_ij V_j`
//! differs from 1, and the gradient of a linear field from the exact one, by factors that
//! depend on `h / dx` alone (`sph_kernels::lattice_sums`). At a fixed `h / dx` the
//! unnormalised value and the gradient therefore stop converging at those factors, while
//! the Shepard-normalised value, which removes the first, keeps its order 2.

use sph_core::{Domain, Kernel, Real, Vector};
use sph_neighbors::{CellGrid, NeighborSearch};

use crate::CliError;

/// The root-mean-square and largest absolute error over the points scored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorNorms {
    /// `sqrt(mean e_i^2)`.
    pub l2: f64,
    /// `max |e_i|`.
    pub linf: f64,
}

impl ErrorNorms {
    fn of(squares: f64, largest: f64, count: usize) -> ErrorNorms {
        ErrorNorms {
            l2: (squares / count as f64).sqrt(),
            linf: largest,
        }
    }
}

/// The errors of the SPH interpolation of `f(x) = 1 + prod_k sin(2 pi x_k / wavelength)`
/// at the particles at least one kernel support inside the particle set's bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterpolationErrors {
    /// The particles scored.
    pub points: usize,
    /// `sum_j f_j W_ij V_j - f_i`.
    pub value: ErrorNorms,
    /// `sum_j f_j W_ij V_j / sum_j W_ij V_j - f_i`.
    pub shepard: ErrorNorms,
    /// `|sum_j (f_j - f_i) grad_i W_ij V_j - grad f_i|`, in units of `2 pi / wavelength`.
    pub gradient: ErrorNorms,
}

/// The field `1 + prod_k sin(k0 x_k)` and its gradient at `x`.
fn field<const D: usize>(x: &[f64; D], k0: f64) -> (f64, [f64; D]) {
    let (s, c): (Vec<f64>, Vec<f64>) = x.iter().map(|&xk| (k0 * xk).sin_cos()).unzip();
    let product =
        |skip: usize| -> f64 { (0..D).filter(|&m| m != skip).map(|m| s[m]).product::<f64>() };
    (
        1.0 + product(D),
        std::array::from_fn(|k| k0 * c[k] * product(k)),
    )
}

/// [`InterpolationErrors`] of the particles at `x` with volumes `volume` and smoothing
/// lengths `h` under `kernel` (each particle's sum uses its own `h`). The sums are taken
/// in the precision `R`, the field and the errors in `f64`.
///
/// Errors: fewer positions, volumes or smoothing lengths than particles, a non-finite
/// position, or no particle a kernel support inside the bounding box (the set is too
/// small for its kernel).
pub fn interpolation_errors<R: Real, const D: usize, K: Kernel<R, D>>(
    kernel: &K,
    x: &[Vector<R, D>],
    volume: &[R],
    h: &[R],
    wavelength: f64,
) -> Result<InterpolationErrors, CliError> {
    if volume.len() != x.len() || h.len() != x.len() || x.is_empty() {
        return Err(CliError::Setup(format!(
            "kernel interpolation: {} positions, {} volumes, {} smoothing lengths",
            x.len(),
            volume.len(),
            h.len()
        )));
    }
    let support: Vec<R> = h.iter().map(|&h| kernel.support_radius(h)).collect();
    let reach = support.iter().copied().fold(R::zero(), R::max);
    let (mut lo, mut hi) = (x[0], x[0]);
    for p in x {
        for k in 0..D {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let pad = Vector::<R, D>::repeat(reach + reach);
    let mut grid = CellGrid::new(Domain::bounded(lo - pad, hi + pad)?);
    grid.build(x, reach)?;
    let k0 = 2.0 * std::f64::consts::PI / wavelength;
    let at = |p: &Vector<R, D>| -> [f64; D] { std::array::from_fn(|k| p[k].to_f64()) };
    let exact: Vec<(f64, [f64; D])> = x.iter().map(|p| field(&at(p), k0)).collect();
    let (mut value, mut shepard, mut gradient) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
    let mut points = 0;
    for (i, xi) in x.iter().enumerate() {
        let inside = (0..D).all(|k| xi[k] - lo[k] >= support[i] && hi[k] - xi[k] >= support[i]);
        if !inside {
            continue;
        }
        let (fi, grad_fi) = exact[i];
        let (mut sum_f, mut sum_w) = (R::zero(), R::zero());
        let mut sum_grad = Vector::<R, D>::zeros();
        grid.for_each_within_radius(xi, support[i], |j| {
            let j = j as usize;
            let r_ij = xi - x[j];
            let r = r_ij.norm();
            let (w, grad_w) = kernel.w_and_grad(&r_ij, r, h[i]);
            let fj = R::of(exact[j].0);
            sum_f += fj * w * volume[j];
            sum_w += w * volume[j];
            sum_grad += grad_w * ((fj - R::of(fi)) * volume[j]);
        });
        let e_value = sum_f.to_f64() - fi;
        let e_shepard = (sum_f / sum_w).to_f64() - fi;
        let e_gradient = (0..D)
            .map(|k| (sum_grad[k].to_f64() - grad_fi[k]).powi(2))
            .sum::<f64>()
            .sqrt()
            / k0;
        for (norms, e) in [
            (&mut value, e_value),
            (&mut shepard, e_shepard),
            (&mut gradient, e_gradient),
        ] {
            norms[0] += e * e;
            norms[1] = norms[1].max(e.abs());
        }
        points += 1;
    }
    if points == 0 {
        return Err(CliError::Setup(
            "kernel interpolation: no particle lies a kernel support inside the particle \
             set; refine fluid.dx or enlarge the fluid"
                .into(),
        ));
    }
    Ok(InterpolationErrors {
        points,
        value: ErrorNorms::of(value[0], value[1], points),
        shepard: ErrorNorms::of(shepard[0], shepard[1], points),
        gradient: ErrorNorms::of(gradient[0], gradient[1], points),
    })
}
