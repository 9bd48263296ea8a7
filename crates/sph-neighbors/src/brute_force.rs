use sph_core::{Domain, Error, Real, Vector};

use crate::{NeighborSearch, check_build, is_neighbor};

/// The O(N^2) reference finder: tests every indexed point against every query.
///
/// Slow by design and simple enough to be obviously right; the `sph-tests` suite compares
/// every other finder with it.
#[derive(Clone, Debug, Default)]
pub struct BruteForce<R: Real, const D: usize> {
    domain: Domain<R, D>,
    points: Vec<Vector<R, D>>,
    radius: Option<R>,
}

impl<R: Real, const D: usize> BruteForce<R, D> {
    /// An empty finder over `domain`.
    pub fn new(domain: Domain<R, D>) -> Self {
        BruteForce {
            domain,
            points: Vec::new(),
            radius: None,
        }
    }
}

impl<R: Real, const D: usize> NeighborSearch<R, D> for BruteForce<R, D> {
    fn build(&mut self, points: &[Vector<R, D>], radius: R) -> Result<(), Error> {
        self.points.clear();
        self.radius = None;
        check_build(&self.domain, points, radius)?;
        self.points.extend_from_slice(points);
        self.radius = Some(radius);
        Ok(())
    }

    fn domain(&self) -> &Domain<R, D> {
        &self.domain
    }

    fn radius(&self) -> Option<R> {
        self.radius
    }

    fn num_points(&self) -> usize {
        self.points.len()
    }

    fn visits_in_ascending_order(&self) -> bool {
        true
    }

    fn for_each_within_radius<F: FnMut(u32)>(&self, q: &Vector<R, D>, radius: R, mut visit: F) {
        for (j, x) in self.points.iter().enumerate() {
            if is_neighbor(&self.domain.separation(q, x), radius) {
                visit(j as u32);
            }
        }
    }
}
