//! Fixed ghost (dummy) particles (Adami, Hu & Adams 2012, "A generalized wall boundary
//! condition for smoothed particle hydrodynamics", J. Comput. Phys. 231, 7057-7075).
//!
//! Wall particles `w` sit on a lattice outside the fluid and move only as the wall does
//! (or stay put on a wall sliding in its own plane, [`DummyParticles::sliding`]).
//! Before every rate evaluation their state is extrapolated from the fluid particles `f`
//! within the kernel support (eqs. 22-28 of the paper):
//!
//! ```text
//! p_w     = (sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf) / sum_f W_wf,   r_wf = x_w - x_f
//! rho_w   = EOS^-1(p_w)
//! v~_w    = sum_f v_f W_wf / sum_f W_wf,      v_w(viscous) = 2 v_wall - v~_w   (no slip)
//! ```
//!
//! with `g` the body force and `a_w` the wall's acceleration (zero for the uniform motions
//! supported here). A wall particle with no fluid in reach gets `p = 0`, `rho = rho0` and the
//! wall's velocity. The contributors enter the operators with their volume `V_w` (`dx^D` on a
//! regular wall lattice), so every formulation sees them as particles: with the wall's own
//! velocity in the kinematic terms (continuity) and the no-slip velocity in the viscous ones
//! ([`Contributors::v_viscous`]). Using the no-slip velocity in the continuity equation too
//! doubles the wall-normal relative velocity there, which leaves a hydrostatic tank's
//! settled pressure low near the bottom.

use rayon::prelude::*;
use sph_core::boundary::{
    BoundaryContext, BoundaryModel, ContributorKind, Contributors, SurfaceClosure, WallContact,
};
use sph_core::parallel::{ELEMENTS_PER_TASK, PARTICLES_PER_TASK};
use sph_core::{Error, Field, Kernel, Particles, Real, Vector};

use crate::extrapolation::wall_state;

/// Adami, Hu & Adams (2012) fixed ghost particles, on static, translating or sliding
/// walls.
#[derive(Clone, Debug, PartialEq)]
pub struct DummyParticles<R: Real, const D: usize> {
    /// Wraps moving positions back into a periodic domain.
    domain: Option<sph_core::Domain<R, D>>,
    motion: WallMotion,
    x0: Vec<Vector<R, D>>,
    wall_velocity: Vec<Vector<R, D>>,
    x: Vec<Vector<R, D>>,
    volume: Vec<R>,
    v_viscous: Vec<Vector<R, D>>,
    rho: Vec<R>,
    p: Vec<R>,
    contact: WallContact,
}

/// How the wall particles' velocities move them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WallMotion {
    /// `x(t) = x(0) + u t`.
    Translating,
    /// The particles stay where they are: a wall sliding in its own plane, whose
    /// velocity only enters the no-slip condition and the continuity sum.
    Sliding,
}

impl<R: Real, const D: usize> DummyParticles<R, D> {
    /// Static wall particles at `positions`, each of volume `volume`.
    pub fn fixed(positions: Vec<Vector<R, D>>, volume: R) -> Result<Self, Error> {
        let n = positions.len();
        Self::moving(positions, volume, vec![Vector::<R, D>::zeros(); n])
    }

    /// Wall particles that stay in place but carry the velocities `velocity`: a wall
    /// sliding in its own plane, like the lid of a driven cavity, which does not end where
    /// the fluid does. The velocity enters as Adami et al. (2012) prescribe the wall
    /// velocity: in the no-slip ghost velocity `2 v_wall - v~_w` (eqs. 22-23, module
    /// docs) and in the continuity sum.
    pub fn sliding(
        positions: Vec<Vector<R, D>>,
        volume: R,
        velocity: Vec<Vector<R, D>>,
    ) -> Result<Self, Error> {
        let mut walls = Self::moving(positions, volume, velocity)?;
        walls.motion = WallMotion::Sliding;
        Ok(walls)
    }

    /// Wall particles translating with constant velocities (`x(t) = x(0) + u t`): a
    /// piston, or a lid along a periodic channel (see [`DummyParticles::wrapped_in`]).
    pub fn moving(
        positions: Vec<Vector<R, D>>,
        volume: R,
        velocity: Vec<Vector<R, D>>,
    ) -> Result<Self, Error> {
        if velocity.len() != positions.len() {
            return Err(Error::LengthMismatch {
                field: Field::Velocity,
                expected: positions.len(),
                found: velocity.len(),
            });
        }
        if !(volume.finite() && volume > R::zero()) {
            return Err(Error::InvalidParameter {
                name: "wall particle volume",
                value: volume.to_f64(),
            });
        }
        for (field, set) in [(Field::Position, &positions), (Field::Velocity, &velocity)] {
            for (index, p) in set.iter().enumerate() {
                if let Some((component, c)) = p.iter().enumerate().find(|(_, c)| !c.finite()) {
                    return Err(Error::NonFinite {
                        field,
                        index,
                        component,
                        value: c.to_f64(),
                    });
                }
            }
        }
        let n = positions.len();
        Ok(DummyParticles {
            domain: None,
            motion: WallMotion::Translating,
            x: positions.clone(),
            x0: positions,
            v_viscous: velocity.clone(),
            wall_velocity: velocity,
            volume: vec![volume; n],
            rho: vec![R::one(); n],
            p: vec![R::zero(); n],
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

    /// The same walls, with moving positions wrapped into `domain`'s periodic axes (a lid
    /// sliding along a periodic channel); give the simulation's domain.
    pub fn wrapped_in(mut self, domain: sph_core::Domain<R, D>) -> Self {
        self.domain = Some(domain);
        self
    }

    /// The extrapolated pressures of the last preparation.
    pub fn pressures(&self) -> &[R] {
        &self.p
    }

    /// The densities of the last preparation.
    pub fn densities(&self) -> &[R] {
        &self.rho
    }
}

impl<R: Real, const D: usize> BoundaryModel<R, D> for DummyParticles<R, D> {
    const NAME: &'static str = "fixed ghosts (Adami 2012)";

    fn place(&mut self, _fluid: &Particles<R, D>, time: R) -> Result<(), Error> {
        if self.motion == WallMotion::Sliding {
            return Ok(());
        }
        let domain = self.domain;
        self.x
            .par_iter_mut()
            .zip(self.x0.par_iter().zip(self.wall_velocity.par_iter()))
            .with_min_len(ELEMENTS_PER_TASK)
            .for_each(|(x, (x0, u))| {
                let moved = x0 + u * time;
                *x = match &domain {
                    Some(d) => d.wrap(&moved),
                    None => moved,
                };
            });
        Ok(())
    }

    fn positions(&self) -> &[Vector<R, D>] {
        &self.x
    }

    fn prepare<K: Kernel<R, D>>(&mut self, c: &BoundaryContext<'_, R, D, K>) -> Result<(), Error> {
        let rho0 = c.eos.rho0();
        let (x, u) = (&self.x, &self.wall_velocity);
        // Uniform translation: no wall acceleration.
        let still = Vector::<R, D>::zeros();
        self.p
            .par_iter_mut()
            .zip(self.rho.par_iter_mut().zip(self.v_viscous.par_iter_mut()))
            .enumerate()
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(w, (p, (rho, v)))| match wall_state(c, w, &x[w], &still) {
                Some(state) => {
                    *p = state.p;
                    *rho = state.rho;
                    *v = u[w] * R::of(2.0) - state.v_mean;
                }
                None => {
                    *p = R::zero();
                    *rho = rho0;
                    *v = u[w];
                }
            });
        Ok(())
    }

    // The wall particles are placed once and only translate; their states come from
    // `wall_state`, which skips list entries beyond the cutoff.
    fn contributors_persist(&self) -> bool {
        true
    }

    fn contributors(&self) -> Contributors<'_, R, D> {
        Contributors {
            kind: ContributorKind::Volume,
            x: &self.x,
            v: &self.wall_velocity,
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
