//! The pair terms that formulations share, written over lanes for
//! [`PairEquation`](crate::equation::PairEquation)s: each is the operation sequence of its
//! scalar form in [`crate::operators`], so a lane holds that form's bits.

use crate::equation::LanePair;
use crate::lane::{Lane, Terms, dot, sub};
use crate::operators::{ArtificialViscosity, ViscositySwitch};
use crate::{Real, Vector};

/// `m_j (v_i - v_j) . grad W_ij`, one pair's term of the continuity equation
/// ([`crate::operators::continuity_term`]).
#[inline(always)]
pub fn continuity<R: Real, L: Lane<R>, const D: usize>(pair: &LanePair<L, D>, v_i: &[L; D]) -> L {
    dot(&sub(v_i, &pair.v), &pair.mass_gradient())
}

/// `m_j (A_i / rho_i^2 + A_j / rho_j^2) grad W_ij` given both ratios
/// ([`crate::operators::symmetric_term_of_ratios`]).
#[inline(always)]
pub fn symmetric<R: Real, L: Lane<R>, const D: usize>(
    pair: &LanePair<L, D>,
    a_i_over_rho2: L,
    a_j_over_rho2: L,
) -> [L; D] {
    let s = a_i_over_rho2 + a_j_over_rho2;
    let g = pair.mass_gradient();
    crate::each!(k => g[k] * s)
}

/// Monaghan's `Pi_ij` ([`ArtificialViscosity::pi`]), 0 for receding pairs under
/// [`ViscositySwitch::Approaching`].
#[inline(always)]
pub fn artificial_pi<R: Real, L: Lane<R>, const D: usize>(
    av: &ArtificialViscosity<R>,
    pair: &LanePair<L, D>,
    v_i: &[L; D],
    rho_i: L,
    c_i: L,
) -> L {
    let vr = dot(&sub(v_i, &pair.v_viscous), &pair.r_ij);
    let hv = pair.h * vr;
    let d = pair.r * pair.r + L::splat(R::of(0.01)) * pair.h * pair.h;
    let half = L::splat(R::of(0.5));
    let c = (c_i + pair.c) * half;
    let rho = (rho_i + pair.rho) * half;
    let pi = hv * (L::splat(av.beta) * hv - L::splat(av.alpha) * c * d) / (d * d * rho);
    if av.switch == ViscositySwitch::Approaching {
        L::select(vr.greater_or_equal(L::empty()), L::empty(), pi)
    } else {
        pi
    }
}

/// `-m_j Pi_ij grad W_ij`, the artificial viscous acceleration of one pair.
#[inline(always)]
pub fn artificial_acceleration<R: Real, L: Lane<R>, const D: usize>(
    av: &ArtificialViscosity<R>,
    pair: &LanePair<L, D>,
    v_i: &[L; D],
    rho_i: L,
    c_i: L,
) -> [L; D] {
    let pi = artificial_pi(av, pair, v_i, rho_i, c_i);
    let g = pair.mass_gradient();
    crate::each!(k => -g[k] * pi)
}

/// The factor `s_ij` of the Morris (1997) term ([`crate::operators::morris_factor`]), with
/// the wall-normal distance for wall elements (0 beyond their support).
#[inline(always)]
pub fn morris_factor<R: Real, L: Lane<R>, const D: usize>(
    pair: &LanePair<L, D>,
    rho_i: L,
    mu: R,
    regularisation: R,
) -> L {
    let r_dot_grad = dot(&pair.r_ij, &pair.grad_w);
    let mu = L::splat(mu);
    let eta2 = L::splat(regularisation) * pair.h * pair.h;
    if !pair.surfaces {
        return pair.mass * (mu + mu) * r_dot_grad / (rho_i * pair.rho * (pair.r * pair.r + eta2));
    }
    let g2 = dot(&pair.grad_w, &pair.grad_w);
    let distance_sq = L::select(pair.surface, r_dot_grad * r_dot_grad / g2, pair.r * pair.r);
    let s = pair.mass * (mu + mu) * r_dot_grad / (rho_i * pair.rho * (distance_sq + eta2));
    L::select(pair.surface & g2.less_or_equal(L::empty()), L::empty(), s)
}

/// The Morris (1997) viscous acceleration of one pair, `s_ij (v_i - v_j)`
/// ([`crate::operators::morris_term`]).
#[inline(always)]
pub fn morris<R: Real, L: Lane<R>, const D: usize>(
    pair: &LanePair<L, D>,
    v_i: &[L; D],
    rho_i: L,
    mu: R,
    regularisation: R,
) -> [L; D] {
    let s = morris_factor(pair, rho_i, mu, regularisation);
    let dv = sub(v_i, &pair.v_viscous);
    crate::each!(k => dv[k] * s)
}

/// The sums of [`crate::operators::ClosedWallShear`] (the Morris term with the wall shear
/// closed against the particles), lane by lane.
#[derive(Clone, Copy, Debug)]
pub struct ClosedShearSums<L, const D: usize> {
    /// `b_i = sum_j s_ij r_ij` over particle partners.
    pub moment: [L; D],
    /// `sum_s w_s (v_i - v_s) delta_s / (delta_s^2 + eta^2)`.
    pub gradient: [L; D],
    /// `sum_s w_s`.
    pub weight: L,
    /// `sum_s S_s W_is n_s`.
    pub normal: [L; D],
    /// Ferrand et al.'s per-point shear, the fallback.
    pub continuous: [L; D],
}

impl<L: Terms, const D: usize> Terms for ClosedShearSums<L, D> {
    type Mask = L::Mask;
    type Scalar = ClosedShearSums<L::Scalar, D>;
    #[inline(always)]
    fn empty() -> Self {
        ClosedShearSums {
            moment: Terms::empty(),
            gradient: Terms::empty(),
            weight: L::empty(),
            normal: Terms::empty(),
            continuous: Terms::empty(),
        }
    }
    #[inline(always)]
    fn add_where(&mut self, mask: L::Mask, term: Self) {
        self.moment.add_where(mask, term.moment);
        self.gradient.add_where(mask, term.gradient);
        self.weight.add_where(mask, term.weight);
        self.normal.add_where(mask, term.normal);
        self.continuous.add_where(mask, term.continuous);
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        ClosedShearSums {
            moment: self.moment.lane(l),
            gradient: self.gradient.lane(l),
            weight: self.weight.lane(l),
            normal: self.normal.lane(l),
            continuous: self.continuous.lane(l),
        }
    }
}

/// One pair of the closed wall shear ([`crate::operators::ClosedWallShear::add`]): the
/// acceleration a particle partner contributes now (zero for a wall element) and the
/// pair's share of the sums.
#[inline(always)]
pub fn closed_shear<R: Real, L: Lane<R>, const D: usize>(
    pair: &LanePair<L, D>,
    v_i: &[L; D],
    rho_i: L,
    mu: R,
    regularisation: R,
) -> ([L; D], ClosedShearSums<L, D>) {
    let s = morris_factor(pair, rho_i, mu, regularisation);
    let dv = sub(v_i, &pair.v_viscous);
    let zero = L::empty();
    let volume = !pair.surface;
    let g = dot(&pair.grad_w, &pair.grad_w).square_root();
    let wall = pair.surface & g.greater_than(zero);
    let w = g * pair.weight;
    let delta = -dot(&pair.r_ij, &pair.grad_w) / g;
    let eta2 = L::splat(regularisation) * pair.h * pair.h;
    let f = w * delta / (delta * delta + eta2);
    let on = |m, x: L| L::select(m, x, zero);
    let sums = ClosedShearSums {
        moment: crate::each!(k => on(volume, pair.r_ij[k] * s)),
        gradient: crate::each!(k => on(wall, dv[k] * f)),
        weight: on(wall, w),
        normal: crate::each!(k => on(wall, pair.grad_w[k] * pair.weight)),
        continuous: crate::each!(k => on(wall, dv[k] * s)),
    };
    (crate::each!(k => on(volume, dv[k] * s)), sums)
}

/// The wall term of the closed shear, `G_i (b_i . n_i)` ([`crate::operators::ClosedWallShear::finish`]).
#[inline]
pub fn closed_shear_finish<R: Real, const D: usize>(sums: &ClosedShearSums<R, D>) -> Vector<R, D> {
    if sums.weight <= R::zero() {
        return Vector::<R, D>::zeros();
    }
    let normal = Vector::<R, D>::from(sums.normal);
    let n = normal.norm();
    if n * R::of(1000.0) < sums.weight {
        return Vector::<R, D>::from(sums.continuous);
    }
    Vector::<R, D>::from(sums.gradient)
        * (Vector::<R, D>::from(sums.moment).dot(&normal) / (n * sums.weight))
}
