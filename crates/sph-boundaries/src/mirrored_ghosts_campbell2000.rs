//! Mirrored ghost particles (Libersky et al. 1993; Campbell, Vignjevic & Libersky 2000,
//! "A contact algorithm for smoothed particle hydrodynamics", Comput. Methods Appl. Mech.
//! Engrg. 184, 49-65).
//!
//! Every time the fluid moves, each fluid particle `f` closer than the kernel support to a
//! wall plane (unit normal `n` out of the fluid, depth `d_f` of the particle below it) is
//! reflected across the plane; a particle within reach of two or three mutually orthogonal
//! planes (an edge, a corner) is also reflected across each combination of them, so a
//! corner particle has 3 (2D) or 7 (3D) images:
//!
//! ```text
//! x_g = x_f + 2 d_f n                         (composed over the planes of the image)
//! v_g = (I - 2 n n^T) v_f                     kinematic velocity: the normal component reversed
//! v_g(viscous) = v_g (free slip)  or  -v_f (no slip)
//! p_g = p_f,  rho_g = rho_f,  V_g = m_f / rho_f        (GhostPressure::Copied)
//! ```
//!
//! The copied pressure imposes `dp/dn = 0` at the wall, the textbook condition, which under
//! gravity is wrong by `rho g`: [`GhostPressure::Hydrostatic`] adds the body-force term of
//! Adami, Hu & Adams (2012), `p_g = p_f + rho_f (g . (x_g - x_f))`, and takes `rho_g` from the
//! equation of state. Images across planes that are not at right angles to each other are
//! not composed (the composition of two reflections is then a rotation, not an image): such
//! a corner only gets the single reflections. A bounded wall segment (a [`Plane`] from
//! [`crate::Polyline::segment_planes`]) reflects only the particles whose foot lies on it.
//! Walls are static.
//!
//! A particle that a position update carries through a plane (depth `-reach < d_f < 0`)
//! is replaced by its image, `x_f <- x_f + 2 d_f n` and `v_f <- (I - 2 n n^T) v_f`
//! ([`BoundaryModel::confine`]). This is the mirror's own symmetry, not an added force: the
//! fluid and its images form a system symmetric about the plane, in which the particle
//! and its image cross the plane together in opposite directions, so after the crossing the
//! image is the one on the fluid side. It is needed because the mirror alone cannot hold a
//! thin layer: a particle's force from its own image is `grad W(2 d_f)`, which vanishes as
//! `d_f -> 0`, so a surge tip with no fluid above it (a collapsing column's) falls through
//! under gravity. The swap keeps mass, the tangential momentum and the kinetic energy; the
//! normal momentum goes to the wall, as at a rigid wall.

use serde::{Deserialize, Serialize};
use sph_core::boundary::{
    BoundaryContext, BoundaryModel, ContributorKind, Contributors, SurfaceClosure, WallContact,
};
use sph_core::{Error, Kernel, Particles, Real, Vector};

use crate::geometry::Plane;

/// The velocity the ghosts carry into viscous terms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallSlip {
    /// The mirrored velocity: no shear stress at the wall.
    FreeSlip,
    /// The reversed velocity `-v_f`: zero velocity at the wall (the default).
    #[default]
    NoSlip,
}

/// How a ghost's pressure follows from its source particle's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostPressure {
    /// `p_g = p_f` (`dp/dn = 0` at the wall), the classic mirror.
    Copied,
    /// `p_g = p_f + rho_f g . (x_g - x_f)`, the hydrostatic correction of Adami et al.
    /// (2012) applied to the mirror image (the default).
    #[default]
    Hydrostatic,
}

/// Mirrored ghost particles across a set of static wall planes.
#[derive(Clone, Debug, PartialEq)]
pub struct MirroredGhosts<R: Real, const D: usize> {
    planes: Vec<Plane<R, D>>,
    /// `orthogonal[a]`: bit `b` set when planes `a` and `b` are at right angles.
    orthogonal: Vec<u32>,
    reach: R,
    slip: WallSlip,
    pressure: GhostPressure,
    /// Per ghost: its source fluid particle and the set of planes it is reflected across.
    source: Vec<u32>,
    planes_of: Vec<u32>,
    x: Vec<Vector<R, D>>,
    v: Vec<Vector<R, D>>,
    v_viscous: Vec<Vector<R, D>>,
    rho: Vec<R>,
    p: Vec<R>,
    volume: Vec<R>,
    contact: WallContact,
}

impl<R: Real, const D: usize> MirroredGhosts<R, D> {
    /// Ghosts across `planes` (at most 32) for fluid particles closer to a plane than
    /// `reach` (pass the kernel's support radius).
    pub fn new(
        planes: Vec<Plane<R, D>>,
        reach: R,
        slip: WallSlip,
        pressure: GhostPressure,
    ) -> Result<Self, Error> {
        if planes.len() > 32 {
            return Err(Error::InvalidParameter {
                name: "number of mirror planes (at most 32)",
                value: planes.len() as f64,
            });
        }
        if !(reach.finite() && reach > R::zero()) {
            return Err(Error::InvalidParameter {
                name: "ghost reach",
                value: reach.to_f64(),
            });
        }
        let tolerance = R::of(1e-9);
        let orthogonal = planes
            .iter()
            .map(|a| {
                planes.iter().enumerate().fold(0u32, |bits, (b, plane)| {
                    if a.normal().dot(&plane.normal()).abs() < tolerance {
                        bits | (1 << b)
                    } else {
                        bits
                    }
                })
            })
            .collect();
        Ok(MirroredGhosts {
            planes,
            orthogonal,
            reach,
            slip,
            pressure,
            source: Vec::new(),
            planes_of: Vec::new(),
            x: Vec::new(),
            v: Vec::new(),
            v_viscous: Vec::new(),
            rho: Vec::new(),
            p: Vec::new(),
            volume: Vec::new(),
            contact: WallContact::default(),
        })
    }

    /// The same walls with the given contact rule: [`WallContact::Bilateral`] (the
    /// paper's form, the default) or [`WallContact::Unilateral`] (the walls push and never
    /// pull).
    pub fn with_contact(mut self, contact: WallContact) -> Self {
        self.contact = contact;
        self
    }

    /// The ghosts' source fluid particles (in ghost order).
    pub fn sources(&self) -> &[u32] {
        &self.source
    }

    /// The ghosts' pressures after the last preparation.
    pub fn pressures(&self) -> &[R] {
        &self.p
    }

    fn reflect_point(&self, planes: u32, x: &Vector<R, D>) -> Vector<R, D> {
        let mut y = *x;
        for (a, plane) in self.planes.iter().enumerate() {
            if planes & (1 << a) != 0 {
                y = plane.reflect_point(&y);
            }
        }
        y
    }

    fn reflect_vector(&self, planes: u32, v: &Vector<R, D>) -> Vector<R, D> {
        let mut y = *v;
        for (a, plane) in self.planes.iter().enumerate() {
            if planes & (1 << a) != 0 {
                y = plane.reflect_vector(&y);
            }
        }
        y
    }
}

impl<R: Real, const D: usize> BoundaryModel<R, D> for MirroredGhosts<R, D> {
    const NAME: &'static str = "mirrored ghosts (Campbell 2000)";

    fn place(&mut self, fluid: &Particles<R, D>, _time: R) -> Result<(), Error> {
        self.source.clear();
        self.planes_of.clear();
        self.x.clear();
        for (f, x) in fluid.x().iter().enumerate() {
            let near = self
                .planes
                .iter()
                .enumerate()
                .filter(|(_, plane)| {
                    let d = plane.depth(x);
                    d >= R::zero() && d < self.reach && plane.covers(x)
                })
                .fold(0u32, |bits, (a, _)| bits | (1 << a));
            if near == 0 {
                continue;
            }
            // Every non-empty subset of the near planes whose members are pairwise
            // orthogonal, in increasing bit order: faces before the edges and corners they
            // form.
            let mut subset = 0u32;
            loop {
                subset = subset.wrapping_sub(near) & near;
                if subset == 0 {
                    break;
                }
                let pairwise = (0..self.planes.len())
                    .filter(|a| subset & (1 << a) != 0)
                    .all(|a| subset & !(1 << a) & !self.orthogonal[a] == 0);
                if pairwise {
                    self.source.push(f as u32);
                    self.planes_of.push(subset);
                    self.x.push(self.reflect_point(subset, x));
                }
            }
        }
        let n = self.x.len();
        self.v.resize(n, Vector::<R, D>::zeros());
        self.v_viscous.resize(n, Vector::<R, D>::zeros());
        self.rho.resize(n, R::one());
        self.p.resize(n, R::zero());
        self.volume.resize(n, R::one());
        Ok(())
    }

    fn positions(&self) -> &[Vector<R, D>] {
        &self.x
    }

    fn confine(&self, x: &Vector<R, D>, v: &Vector<R, D>) -> Option<(Vector<R, D>, Vector<R, D>)> {
        let mut image: Option<(Vector<R, D>, Vector<R, D>)> = None;
        for plane in &self.planes {
            let (y, u) = image.unwrap_or((*x, *v));
            let d = plane.depth(&y);
            if d < R::zero() && d > -self.reach && plane.covers(&y) {
                image = Some((plane.reflect_point(&y), plane.reflect_vector(&u)));
            }
        }
        image
    }

    fn prepare<K: Kernel<R, D>>(&mut self, c: &BoundaryContext<'_, R, D, K>) -> Result<(), Error> {
        let fluid = c.fluid;
        let (fx, fv, fm, frho, fp) = (fluid.x(), fluid.v(), fluid.m(), fluid.rho(), fluid.p());
        for g in 0..self.x.len() {
            let f = self.source[g] as usize;
            let planes = self.planes_of[g];
            let v = self.reflect_vector(planes, &fv[f]);
            self.v[g] = v;
            self.v_viscous[g] = match self.slip {
                WallSlip::FreeSlip => v,
                WallSlip::NoSlip => -fv[f],
            };
            self.volume[g] = fm[f] / frho[f];
            match self.pressure {
                GhostPressure::Copied => {
                    self.p[g] = fp[f];
                    self.rho[g] = frho[f];
                }
                GhostPressure::Hydrostatic => {
                    let p = fp[f] + frho[f] * c.body_force.dot(&(self.x[g] - fx[f]));
                    let rho = c.eos.density(p);
                    self.p[g] = p;
                    self.rho[g] = if rho.finite() && rho > R::zero() {
                        rho
                    } else {
                        frho[f]
                    };
                }
            }
        }
        Ok(())
    }

    fn contributors(&self) -> Contributors<'_, R, D> {
        Contributors {
            kind: ContributorKind::Volume,
            x: &self.x,
            v: &self.v,
            v_viscous: &self.v_viscous,
            rho: &self.rho,
            p: &self.p,
            measure: &self.volume,
            normal: &[],
            closure: SurfaceClosure::Exact,
            wall_shear: sph_core::WallShear::Continuous,
            contact: self.contact,
            tangential: sph_core::TangentialRenormalisation::Geometric,
        }
    }
}
