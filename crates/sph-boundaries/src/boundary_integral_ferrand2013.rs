//! The boundary integral (Kulasegaram et al. 2004; Ferrand, Laurence, Rogers, Violeau &
//! Kassiotis 2013, "Unified semi-analytical wall boundary conditions for inviscid, laminar
//! or turbulent flows in the meshless SPH method", Int. J. Numer. Meth. Fluids 71, 446-472).
//!
//! The wall is a surface, given as quadrature points `s` with weights `S_s` (lengths in 2D,
//! areas in 3D) and unit normals `n_s` out of the fluid. Fluid sums are renormalised by the
//! kernel's volume fraction inside the walls, `gamma_i`, and closed by surface terms:
//!
//! ```text
//! gamma_i  = int_{fluid side} W(x_i - x') dx'
//! grad A_i = (1 / gamma_i) (sum_j V_j A_j grad W_ij + sum_s S_s A_s W_is n_s)
//! ```
//!
//! (the operator layer of `sph-core` applies both: [`ContributorKind::Surface`] and
//! [`BoundaryModel::renormalisation`]). `gamma_i` is **evaluated directly** at every rate evaluation
//! from the geometry, not integrated in time: with `Q(r) = omega_D int_0^r s^(D-1) W(s) ds`
//! the kernel mass within radius `r` (`omega_D = 2 pi, 4 pi`), the divergence theorem
//! applied to the field `x_hat (1 - Q(r)) / (omega_D r^(D-1))` (divergence-free outside the
//! support, `W`-sourced inside) gives
//!
//! ```text
//! gamma_i = 1 - (1 / omega_D) int_wall delta (1 - Q(r)) / r^D dS,   delta = (x' - x_i) . n
//!         = 1 - (1 / omega_D) sum_e [ Theta_e(x_i) - sum_{s in e} S_s delta_is Q(r_is) / r_is^D ]
//! ```
//!
//! over the wall elements `e` with a point within the support, `Theta_e` the angle (2D) or
//! solid angle (3D, Van Oosterom & Strackee 1983) the element subtends at `x_i`, signed by
//! the side. Splitting off the exact angle removes the `delta / r^D` singularity that a
//! quadrature cannot resolve close to the wall; the rest, `Q(r) / r^D`, is smooth (`Q ~ r^D`).
//! The result is exact up to that smooth quadrature for any closed polygonal or polyhedral
//! wall: `1/2` on a plane wall, `1/4` in a right-angle corner, 1 a support away. For a
//! particle that has crossed a wall the point source at `x_i` lies outside the fluid, and
//! the leading `1` is dropped: `gamma_i = -(1/omega_D) int_wall ...`, which falls from
//! `1/2` at the wall to 0 a support beyond it. Which side a particle is on is the sign of
//! the summed signed angles of the elements within its support (a generalised winding
//! number truncated to the support, Jacobson, Kavan & Sorkine-Hornung 2013): the nearest
//! wall subtends the largest angle. Without this, a particle beyond a wall would get
//! `gamma_i` above 1 (a negative wall volume), and one that reaches a wall could fall
//! through it with a negative projection density. `Q` is tabulated once per kernel on 4096
//! intervals of `r / h` (Simpson's rule) and interpolated linearly.
//!
//! Wall-point states: pressure extrapolated from the fluid with the body-force term of
//! Adami, Hu & Adams (2012) (a Shepard average plus the hydrostatic term), density from the
//! equation of state, the wall's velocity (zero: static walls) in both the kinematic and the
//! viscous terms. With the Morris viscous term, a surface point's pair term becomes the
//! wall shear stress `-2 nu (v_i - v_s) S_s W_is / delta_is` (see
//! `sph_core::operators::morris_term`), which is what the Morris sum over a linear
//! (no-slip) extension of the velocity into the wall would give. That closes the fluid's
//! part only where the fluid sum is its integral; on a particle lattice the difference acts
//! as a slip that slows a Poiseuille flow's steady profile.
//! [`BoundaryIntegral::with_wall_shear`] with [`WallShear::ParticleClosed`] closes it against
//! the particles present instead (`sph_core::operators::ClosedWallShear`; VALIDATION.md,
//! "Start-up Poiseuille flow", compares the two).
//!
//! The exact wall terms do not close against a particle lattice (see `MODELS.md`): beside
//! a plane wall `sum_j V_j grad W_ij + sum_s S_s W_is n_s` is +4 % (first row) and -3.5 %
//! (second row) of `|grad gamma|` for the quintic spline at `h = 1.2 dx`, the symmetric
//! pressure gradient multiplies it by `2 p_i`, and under gravity the first rows disorder;
//! the lattice's `sum_j V_j W_ij` exceeds `gamma_i` by 1.2 % (2 % in a 3D corner). This is
//! the midpoint rule's Euler-Maclaurin error, and [`SurfaceClosure::LatticeCorrected`]
//! (via [`BoundaryIntegral::with_closure`]) removes its leading term:
//! `gamma_i - (dx^2 / 24) lap gamma_i`, with `lap gamma_i = sum_s S_s W'(r_is) delta_is /
//! r_is`, and the matching pair term in the operators, leaving 0.2 % of the density error.
//! The default is Ferrand et al.'s exact closure. Ferrand et al.'s vertex particles (mass
//! on the wall) are not implemented.
//!
//! Along a wall the kernel is not truncated, and the particles' own moment, not `gamma_i`,
//! is what a tangential gradient sum measures; the two differ by a lattice error that
//! depends on a particle's distance from the wall. In the still tank the column beside a
//! side wall settles where the horizontal forces balance, its weight is then not carried,
//! and it sinks: a circulation whose kinetic energy grows in time.
//! [`BoundaryIntegral::with_tangential`] with [`TangentialRenormalisation::ParticleMoment`]
//! divides the tangential part of the momentum sums by that moment (the normal part stays
//! Ferrand et al.'s; `Interactions::renormalise` in `sph_core`), which weakens that
//! circulation several-fold (`MODELS.md`). The weakly compressible formulations use it;
//! the projection schemes (PCISPH, IISPH) keep `1 / gamma_i` in every direction, since
//! their pressure matrices are built with it.

use rayon::prelude::*;
use sph_core::boundary::{
    BoundaryContext, BoundaryModel, ContributorKind, Contributors, SurfaceClosure,
    TangentialRenormalisation, WallContact, WallShear,
};
use sph_core::parallel::PARTICLES_PER_TASK;
use sph_core::{Error, Kernel, Particles, Real, Vector, unit_ball_volume};

use crate::extrapolation::wall_state;
use crate::geometry::SurfaceQuadrature;

/// Intervals of the tabulated kernel mass `Q(q)`.
const TABLE_INTERVALS: usize = 4096;

/// The boundary integral over static walls given as surface quadrature points.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryIntegral<R: Real, const D: usize> {
    elements: Vec<[Vector<R, D>; D]>,
    /// The points of element `e` are `first_point[e]..first_point[e + 1]`.
    first_point: Vec<u32>,
    element_of: Vec<u32>,
    x: Vec<Vector<R, D>>,
    normal: Vec<Vector<R, D>>,
    weight: Vec<R>,
    v: Vec<Vector<R, D>>,
    rho: Vec<R>,
    p: Vec<R>,
    gamma: Vec<R>,
    /// `Q` at `q = k * SUPPORT / TABLE_INTERVALS`, `k = 0..=TABLE_INTERVALS`.
    kernel_mass: Vec<R>,
    closure: SurfaceClosure,
    wall_shear: WallShear,
    contact: WallContact,
    tangential: TangentialRenormalisation,
}

impl<R: Real, const D: usize> BoundaryIntegral<R, D> {
    /// Static walls through the points of `surface`.
    pub fn new(surface: SurfaceQuadrature<R, D>) -> Result<Self, Error> {
        let n = surface.x.len();
        if surface.normal.len() != n || surface.weight.len() != n || surface.element_of.len() != n {
            return Err(Error::InvalidParameter {
                name: "surface quadrature normals/weights/elements per point",
                value: surface.normal.len().min(surface.weight.len()) as f64,
            });
        }
        // Points grouped by element, elements in order.
        let mut first_point = vec![0u32; surface.elements.len() + 1];
        for (index, pair) in surface.element_of.windows(2).enumerate() {
            if pair[1] < pair[0] {
                return Err(Error::InvalidParameter {
                    name: "surface quadrature point out of element order",
                    value: (index + 1) as f64,
                });
            }
        }
        for &e in &surface.element_of {
            let Some(slot) = first_point.get_mut(e as usize + 1) else {
                return Err(Error::InvalidParameter {
                    name: "surface quadrature element index",
                    value: e as f64,
                });
            };
            *slot += 1;
        }
        for e in 0..surface.elements.len() {
            first_point[e + 1] += first_point[e];
        }
        for (&w, normal) in surface.weight.iter().zip(&surface.normal) {
            if !(w.finite() && w > R::zero()) {
                return Err(Error::InvalidParameter {
                    name: "surface quadrature weight",
                    value: w.to_f64(),
                });
            }
            let length = normal.norm().to_f64();
            if (length - 1.0).abs() > 1e-6 {
                return Err(Error::InvalidParameter {
                    name: "surface normal length (must be 1)",
                    value: length,
                });
            }
        }
        Ok(BoundaryIntegral {
            elements: surface.elements,
            first_point,
            element_of: surface.element_of,
            x: surface.x,
            normal: surface.normal,
            weight: surface.weight,
            v: vec![Vector::<R, D>::zeros(); n],
            rho: vec![R::one(); n],
            p: vec![R::zero(); n],
            gamma: Vec::new(),
            kernel_mass: Vec::new(),
            closure: SurfaceClosure::Exact,
            wall_shear: WallShear::Continuous,
            contact: WallContact::default(),
            tangential: TangentialRenormalisation::Geometric,
        })
    }

    /// The same walls with the given contact rule: [`WallContact::Bilateral`] (the
    /// paper's form, the default) or [`WallContact::Unilateral`] (the walls push and never
    /// pull).
    pub fn with_contact(mut self, contact: WallContact) -> Self {
        self.contact = contact;
        self
    }

    /// The same walls with the wall terms closed by `closure`: with
    /// [`SurfaceClosure::LatticeCorrected`], `gamma_i - (dx^2 / 24) lap gamma_i` and the
    /// matching surface term, what a particle lattice of the fluid's rest spacing sees.
    pub fn with_closure(mut self, closure: SurfaceClosure) -> Self {
        self.closure = closure;
        self
    }

    /// How the wall terms are closed.
    pub fn closure(&self) -> SurfaceClosure {
        self.closure
    }

    /// The same walls with the wall shear of the Morris viscous term formed by
    /// `wall_shear`: [`WallShear::Continuous`] (Ferrand et al.'s, the default) or
    /// [`WallShear::ParticleClosed`] (closed against the fluid particles present).
    pub fn with_wall_shear(mut self, wall_shear: WallShear) -> Self {
        self.wall_shear = wall_shear;
        self
    }

    /// The same walls with the gradient sums renormalised along the walls by
    /// `tangential`: [`TangentialRenormalisation::Geometric`] (by `gamma_i`, Ferrand et
    /// al.'s, the default) or [`TangentialRenormalisation::ParticleMoment`] (by the fluid
    /// particles' own moment).
    pub fn with_tangential(mut self, tangential: TangentialRenormalisation) -> Self {
        self.tangential = tangential;
        self
    }

    /// `gamma_i` of the last preparation, one per fluid particle.
    pub fn gamma(&self) -> &[R] {
        &self.gamma
    }

    /// The wall points' pressures of the last preparation.
    pub fn pressures(&self) -> &[R] {
        &self.p
    }

    /// `Q(q)`, the kernel mass within `r = q h`, from the table.
    fn kernel_mass<K: Kernel<R, D>>(&self, q: R) -> R {
        let scaled = (q / R::of(K::SUPPORT) * R::of(TABLE_INTERVALS as f64)).to_f64();
        if scaled >= TABLE_INTERVALS as f64 {
            return R::one();
        }
        let k = scaled.max(0.0) as usize;
        let s = R::of(scaled - k as f64);
        self.kernel_mass[k] + (self.kernel_mass[k + 1] - self.kernel_mass[k]) * s
    }

    fn tabulate<K: Kernel<R, D>>(&mut self) {
        // omega_D sigma int_0^q s^(D-1) f(s) ds with h = 1, Simpson's rule on each interval.
        let omega = R::of(D as f64 * unit_ball_volume::<D>() * K::sigma());
        let step = K::SUPPORT / TABLE_INTERVALS as f64;
        let integrand = |s: f64| R::of(s.powi(D as i32 - 1)) * K::f(R::of(s));
        let mut table = Vec::with_capacity(TABLE_INTERVALS + 1);
        let mut q = R::zero();
        table.push(q);
        for k in 0..TABLE_INTERVALS {
            let (a, b) = (k as f64 * step, (k + 1) as f64 * step);
            let simpson = (integrand(a) + integrand(0.5 * (a + b)) * R::of(4.0) + integrand(b))
                * R::of(step / 6.0);
            q += omega * simpson;
            table.push(q);
        }
        self.kernel_mass = table;
    }
}

/// The (unsigned) angle (2D) or solid angle (3D) that a segment or triangle subtends at
/// `x`; for triangles the formula of Van Oosterom & Strackee (1983),
/// `tan(Omega / 2) = |a . (b x c)| / (abc + (a . b) c + (a . c) b + (b . c) a)`.
fn subtended_angle<R: Real, const D: usize>(
    vertices: &[Vector<R, D>; D],
    x: &Vector<R, D>,
    domain: &sph_core::Domain<R, D>,
) -> R {
    let v: [Vector<R, D>; D] = std::array::from_fn(|k| domain.separation(&vertices[k], x));
    match D {
        2 => {
            let cross = v[0][0] * v[1][1] - v[0][1] * v[1][0];
            cross.abs().atan2(v[0].dot(&v[1]))
        }
        3 => {
            let (a, b, c) = (&v[0], &v[1], &v[2]);
            let bxc = [
                b[1] * c[2] - b[2] * c[1],
                b[2] * c[0] - b[0] * c[2],
                b[0] * c[1] - b[1] * c[0],
            ];
            let triple = a[0] * bxc[0] + a[1] * bxc[1] + a[2] * bxc[2];
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
            R::of(2.0) * triple.abs().atan2(denominator)
        }
        _ => R::zero(),
    }
}

impl<R: Real, const D: usize> BoundaryModel<R, D> for BoundaryIntegral<R, D> {
    const NAME: &'static str = "boundary integral (Ferrand 2013)";

    fn place(&mut self, _fluid: &Particles<R, D>, _time: R) -> Result<(), Error> {
        Ok(())
    }

    fn positions(&self) -> &[Vector<R, D>] {
        &self.x
    }

    fn prepare<K: Kernel<R, D>>(&mut self, c: &BoundaryContext<'_, R, D, K>) -> Result<(), Error> {
        if self.kernel_mass.is_empty() {
            self.tabulate::<K>();
        }
        let rho0 = c.eos.rho0();
        let still = Vector::<R, D>::zeros();
        let x = &self.x;
        self.p
            .par_iter_mut()
            .zip(self.rho.par_iter_mut())
            .enumerate()
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(s, (p, rho))| match wall_state(c, s, &x[s], &still) {
                Some(state) => {
                    *p = state.p;
                    *rho = state.rho;
                }
                None => {
                    *p = R::zero();
                    *rho = rho0;
                }
            });
        let fluid = c.fluid;
        let mut gamma = std::mem::take(&mut self.gamma);
        gamma.resize(fluid.len(), R::one());
        let this = &*self;
        let omega = R::of(D as f64 * unit_ball_volume::<D>());
        let corrected = self.closure == SurfaceClosure::LatticeCorrected;
        gamma
            .par_iter_mut()
            .enumerate()
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(i, g)| {
                let xi = fluid.x()[i];
                let h = fluid.h(i);
                let mut missing = R::zero();
                let mut winding = R::zero();
                let mut laplacian = R::zero();
                let mut last = None;
                // Rows list points in ascending order, so an element's points are adjacent.
                for &s in c.contributors_near_fluid.neighbors(i) {
                    let e = this.element_of[s as usize];
                    if last == Some(e) {
                        continue;
                    }
                    last = Some(e);
                    let e = e as usize;
                    let range = this.first_point[e] as usize..this.first_point[e + 1] as usize;
                    let mut smooth = R::zero();
                    let mut side = R::zero();
                    for s in range {
                        let r_si = c.domain.separation(&this.x[s], &xi);
                        let r = r_si.norm();
                        let delta = r_si.dot(&this.normal[s]);
                        side = delta;
                        if r > R::zero() {
                            if corrected {
                                laplacian += this.weight[s] * c.kernel.dw_dr(r, h) * delta / r;
                            }
                            smooth += this.weight[s] * delta * this.kernel_mass::<K>(r / h)
                                / r.powi(D as i32);
                        }
                    }
                    let angle = subtended_angle(&this.elements[e], &xi, c.domain);
                    let signed = if side < R::zero() { -angle } else { angle };
                    missing += signed - smooth;
                    winding += signed;
                }
                // The field's point source at x_i lies inside the fluid only if x_i does.
                let source = if winding < R::zero() {
                    R::zero()
                } else {
                    R::one()
                };
                *g = source - missing / omega;
                if corrected {
                    let dx2 = SurfaceClosure::spacing_squared::<R, D>(fluid.m()[i], rho0);
                    *g -= dx2 / R::of(24.0) * laplacian;
                }
            });
        self.gamma = gamma;
        Ok(())
    }

    fn contributors(&self) -> Contributors<'_, R, D> {
        Contributors {
            kind: ContributorKind::Surface,
            x: &self.x,
            v: &self.v,
            v_viscous: &[],
            rho: &self.rho,
            p: &self.p,
            measure: &self.weight,
            normal: &self.normal,
            closure: self.closure,
            wall_shear: self.wall_shear,
            contact: self.contact,
            tangential: self.tangential,
        }
    }

    fn renormalisation(&self) -> Option<&[R]> {
        // Empty before the first preparation.
        (!self.gamma.is_empty()).then_some(self.gamma.as_slice())
    }
}
