//! Neighbour lists kept over several steps with a Verlet skin (Verlet 1967, "Computer
//! experiments on classical fluids", Phys. Rev. 159, 98-103).
//!
//! The lists are built at `r_list = (1 + s) r_c`, `r_c` the kernel's support radius and `s`
//! the skin as a fraction of it, and the positions at that build are kept. A pair within
//! `r_c` now was within `r_c + |dx_i| + |dx_j|` at the build, so the lists still hold every
//! pair while
//!
//! ```text
//! r_c + 2 max_i |x_i - x_i(build)| <= r_list        (fluid and boundary points alike)
//! ```
//!
//! The pair sums skip entries beyond `r_c` by the neighbour rule itself
//! ([`sph_core::operators::Interactions::cutoff_squared`]), and rows stay in ascending
//! order, so a reused list gives the same partners in the same order as a fresh one: the
//! results are bit-identical to building every step, whatever the skin.

use rayon::prelude::*;
use sph_core::operators::squared_norm;
use sph_core::parallel::ELEMENTS_PER_TASK;
use sph_core::{Real, Vector};

/// The positions the current lists were built at, and the radius they were built with.
#[derive(Clone, Debug)]
pub(crate) struct VerletSkin<R: Real, const D: usize> {
    /// `s`, the skin as a fraction of the support radius (0: rebuild every evaluation).
    pub skin: R,
    /// `r_list` of the current lists, `None` when they must be rebuilt.
    list_radius: Option<R>,
    fluid: Vec<Vector<R, D>>,
    contributors: Vec<Vector<R, D>>,
}

/// The largest `|x - x0|^2` over paired points and the largest `|x_k|`, for the margin.
fn displacement<R: Real, const D: usize>(x: &[Vector<R, D>], x0: &[Vector<R, D>]) -> (R, R) {
    x.par_iter()
        .zip(x0.par_iter())
        .with_min_len(ELEMENTS_PER_TASK)
        .map(|(a, b)| (squared_norm(&(a - b)), a.amax()))
        .reduce(
            || (R::zero(), R::zero()),
            |(d, s), (e, t)| (d.max(e), s.max(t)),
        )
}

impl<R: Real, const D: usize> VerletSkin<R, D> {
    pub fn new(skin: R) -> Self {
        VerletSkin {
            skin,
            list_radius: None,
            fluid: Vec::new(),
            contributors: Vec::new(),
        }
    }

    /// The radius to build lists at for support radius `r_c`.
    pub fn list_radius(&self, support: R) -> R {
        support * (R::one() + self.skin)
    }

    /// Forgets the build: the next evaluation rebuilds.
    pub fn invalidate(&mut self) {
        self.list_radius = None;
    }

    /// Remembers the positions of a build at `list_radius`.
    pub fn record(
        &mut self,
        fluid: &[Vector<R, D>],
        contributors: &[Vector<R, D>],
        list_radius: R,
    ) {
        self.fluid.clear();
        self.fluid.extend_from_slice(fluid);
        self.contributors.clear();
        self.contributors.extend_from_slice(contributors);
        self.list_radius = Some(list_radius);
    }

    /// Whether the lists of the last build still hold every pair within `support` of the
    /// points now at `fluid` and `contributors` (the same points, in the same order).
    pub fn covers(
        &self,
        fluid: &[Vector<R, D>],
        contributors: &[Vector<R, D>],
        support: R,
    ) -> bool {
        let Some(list_radius) = self.list_radius else {
            return false;
        };
        if fluid.len() != self.fluid.len() || contributors.len() != self.contributors.len() {
            return false;
        }
        let (d_fluid, s_fluid) = displacement(fluid, &self.fluid);
        let (d_walls, s_walls) = displacement(contributors, &self.contributors);
        let farthest = d_fluid.sqrt() + d_fluid.max(d_walls).sqrt();
        // The distances are rounded in R: a few ulps of the coordinates, as the cell
        // grid's own slack.
        let margin = R::of(8.0) * R::EPSILON * (s_fluid.max(s_walls) + list_radius);
        support + farthest + margin <= list_radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_build_covers_displacements_up_to_half_the_skin() {
        let x: Vec<Vector<f64, 2>> = (0..100)
            .map(|k| Vector::<f64, 2>::new(f64::from(k % 10), f64::from(k / 10)))
            .collect();
        let walls = vec![Vector::<f64, 2>::new(-1.0, 0.0)];
        let mut skin = VerletSkin::new(0.1);
        assert!(!skin.covers(&x, &walls, 2.0), "nothing built yet");
        skin.record(&x, &walls, skin.list_radius(2.0));
        assert!(skin.covers(&x, &walls, 2.0));
        // r_list = 2.2: one point moving 0.0999 leaves 0.2 - 2 * 0.0999 for the margin.
        let mut moved = x.clone();
        moved[37].x += 0.0999;
        assert!(skin.covers(&moved, &walls, 2.0));
        moved[37].x += 0.0002;
        assert!(!skin.covers(&moved, &walls, 2.0), "0.1001 > s r_c / 2");
        // A wall point moving 0.15 and a fluid point 0.04: 0.04 + 0.15 <= 0.2.
        let mut shifted = walls.clone();
        shifted[0].y += 0.15;
        let mut near = x.clone();
        near[3].y -= 0.04;
        assert!(skin.covers(&near, &shifted, 2.0));
        near[3].y -= 0.02;
        assert!(!skin.covers(&near, &shifted, 2.0));
        // A larger support still within r_list is covered, one beyond it is not; nor a
        // different point count, nor anything after an invalidation.
        assert!(skin.covers(&x, &walls, 2.19));
        assert!(!skin.covers(&x, &walls, 2.21));
        assert!(!skin.covers(&x[1..], &walls, 2.0));
        skin.invalidate();
        assert!(!skin.covers(&x, &walls, 2.0));
    }
}
