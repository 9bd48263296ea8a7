//! The smoothing-kernel trait. Kernels themselves live in `sph-kernels`; the trait is here
//! so that the discrete operators and boundary models of this crate can be generic over it.

use crate::lane::Lane;
use crate::{Real, Vector};

/// A radially symmetric smoothing kernel `W(r, h) = sigma_D / h^D f(r / h)` in `D`
/// dimensions.
///
/// Implementors provide the shape (`f`, `df_dq`, `sigma`, [`Kernel::SUPPORT`],
/// [`Kernel::NAME`]); the evaluation methods are derived and should not be overridden.
/// `f` and `df_dq` are only called for `0 <= q <= SUPPORT` (`q` can round up to
/// `SUPPORT` just inside the support radius).
pub trait Kernel<R: Real, const D: usize>:
    Copy + Default + std::fmt::Debug + Send + Sync + 'static
{
    /// A short name for tables and errors.
    const NAME: &'static str;

    /// The support radius in units of `h`: `W = 0` for `r >= SUPPORT h`.
    const SUPPORT: f64;

    /// The normalisation `sigma_D` making the integral of `W` over its support 1.
    fn sigma() -> f64;

    /// The dimensionless profile `f(q)`, for `0 <= q <= SUPPORT`.
    fn f(q: R) -> R;

    /// Its derivative `df/dq`, for `0 <= q <= SUPPORT`.
    fn df_dq(q: R) -> R;

    /// `f'(q) / q`, for `0 < q <= SUPPORT`: the radial factor of the gradient,
    /// `grad_i W = sigma_D / h^(D+2) f'(q) / q r_ij`. The default divides; a kernel whose
    /// `f'` carries a factor `q` (the Wendland kernels, the Gaussian) gives it in closed
    /// form, and the pair loops lose their division by `r`.
    #[inline(always)]
    fn df_dq_over_q(q: R) -> R {
        Self::df_dq(q) / q
    }

    /// The support radius in units of `h`, as a value of `R`.
    #[inline(always)]
    fn support(&self) -> R {
        R::of(Self::SUPPORT)
    }

    /// The support radius `SUPPORT * h` for a given `h`.
    #[inline(always)]
    fn support_radius(&self, h: R) -> R {
        R::of(Self::SUPPORT) * h
    }

    /// `W(r, h)`.
    #[inline(always)]
    fn w(&self, r: R, h: R) -> R {
        // Compared in r, not q = r / h: r = SUPPORT * h must give 0 even where r / h
        // rounds to just below SUPPORT.
        if r >= R::of(Self::SUPPORT) * h {
            return R::zero();
        }
        self.normalisation(h) * Self::f(r / h)
    }

    /// `sigma_D / h^D`, the factor [`Kernel::w`] multiplies the shape by.
    #[inline(always)]
    fn normalisation(&self, h: R) -> R {
        R::of(Self::sigma()) / h.powi(D as i32)
    }

    /// `dW/dr(r, h)`, non-positive for the kernels provided.
    #[inline(always)]
    fn dw_dr(&self, r: R, h: R) -> R {
        if r >= R::of(Self::SUPPORT) * h {
            return R::zero();
        }
        R::of(Self::sigma()) / h.powi(D as i32 + 1) * Self::df_dq(r / h)
    }

    /// `grad_i W(x_i - x_j, h) = dW/dr r_ij / r` with `r_ij = x_i - x_j` and `r = |r_ij|`
    /// passed in (callers have it from the neighbour test).
    ///
    /// Zero for `r <= epsilon h`, where the direction is undefined; antisymmetric in `r_ij`
    /// to the last bit.
    #[inline(always)]
    fn grad(&self, r_ij: &Vector<R, D>, r: R, h: R) -> Vector<R, D> {
        if r <= R::EPSILON * h {
            return Vector::<R, D>::zeros();
        }
        r_ij * (self.dw_dr(r, h) / r)
    }

    /// `(W, grad_i W)` together, sharing `q = r / h` and the normalisation `sigma_D / h^D`:
    /// what a pair sum needs, at one division instead of several. Same conventions as
    /// [`Kernel::w`] and [`Kernel::grad`] (zero at and beyond the support, zero gradient
    /// for `r <= epsilon h`, antisymmetric to the last bit); the values may differ from
    /// theirs in the last bit.
    #[inline(always)]
    fn w_and_grad(&self, r_ij: &Vector<R, D>, r: R, h: R) -> (R, Vector<R, D>) {
        if r >= R::of(Self::SUPPORT) * h {
            return (R::zero(), Vector::<R, D>::zeros());
        }
        let inv_h = R::one() / h;
        let q = r * inv_h;
        let norm = R::of(Self::sigma()) * inv_h.powi_small(D);
        let w = norm * Self::f(q);
        if r <= R::EPSILON * h {
            return (w, Vector::<R, D>::zeros());
        }
        (w, r_ij * (norm * inv_h * inv_h * Self::df_dq_over_q(q)))
    }

    /// [`Kernel::f`] lane by lane. Kernels whose shape is written over lanes (the Wendland
    /// family) override it with that shape, which has the scalar bits by construction; the
    /// default calls `f` once per lane.
    #[inline(always)]
    fn f_lanes<L: Lane<R>>(q: L) -> L {
        q.map(Self::f)
    }

    /// [`Kernel::df_dq_over_q`] lane by lane (see [`Kernel::f_lanes`]).
    #[inline(always)]
    fn df_dq_over_q_lanes<L: Lane<R>>(q: L) -> L {
        q.map(Self::df_dq_over_q)
    }

    /// [`Kernel::w`] for a lane of distances, without branches, given each lane's
    /// [`Kernel::normalisation`] `norm` (computed once for a uniform `h`): the same
    /// operations in the same order, so each lane has the bits of `w` (where
    /// [`Kernel::w_and_grad_lanes`] has those of `w_and_grad`, which may differ in the last
    /// bit; `f32`'s `powi` is why `norm` is passed in rather than computed in lanes).
    #[inline(always)]
    fn w_lanes<L: Lane<R>>(&self, r: L, h: L, norm: L) -> L {
        let inside = !r.greater_or_equal(L::splat(R::of(Self::SUPPORT)) * h);
        let zero = L::empty();
        let q = L::select(inside, r / h, zero);
        L::select(inside, norm * Self::f_lanes(q), zero)
    }

    /// [`Kernel::w_and_grad`] for a lane of pairs, without branches (selects for its early
    /// returns; `!(r >= limit)` rather than `r < limit`, so that a NaN `r` gives NaN as
    /// there): the same operations in the same order, so each lane has the bits of
    /// `w_and_grad`. `inv_h = 1 / h` is passed in (the evaluator computes it once for a
    /// uniform `h`).
    #[inline(always)]
    fn w_and_grad_lanes<L: Lane<R>>(&self, r_ij: &[L; D], r: L, h: L, inv_h: L) -> (L, [L; D]) {
        let inside = !r.greater_or_equal(L::splat(R::of(Self::SUPPORT)) * h);
        let directed = inside & !r.less_or_equal(L::splat(R::EPSILON) * h);
        let zero = L::empty();
        let q = L::select(inside, r * inv_h, zero);
        let norm = L::splat(R::of(Self::sigma())) * inv_h.powi_small(D);
        let w = norm * Self::f_lanes(q);
        let slope = norm * inv_h * inv_h * Self::df_dq_over_q_lanes(q);
        (
            L::select(inside, w, zero),
            crate::each!(k => L::select(directed, r_ij[k] * slope, zero)),
        )
    }
}
