use kiddo::{ImmutableKdTree, SquaredEuclidean};
use sph_core::{Axis, Domain, Error, Real, Vector};

use crate::{NeighborSearch, check_build, is_neighbor};

/// A k-d tree finder backed by `kiddo`'s immutable tree (coordinates widened to `f64`).
///
/// Its cost does not depend on a cell size, so it suits point sets whose smoothing lengths
/// vary strongly ([`NeighborSearch::fill_with_radii`]). `kiddo` proposes candidates within a
/// slightly enlarged radius; each is then accepted by the crate's own neighbour rule in
/// `R`, so the result is exactly that of [`crate::BruteForce`]. Periodic axes are searched
/// by querying the images of the query point that lie within the radius of a face.
pub struct KdTree<R: Real, const D: usize> {
    domain: Domain<R, D>,
    radius: Option<R>,
    points: Vec<Vector<R, D>>,
    tree: Option<ImmutableKdTree<f64, D>>,
    /// Absolute slack added to candidate radii to cover the rounding of the test in `R`.
    slack: f64,
}

impl<R: Real, const D: usize> std::fmt::Debug for KdTree<R, D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree")
            .field("domain", &self.domain)
            .field("radius", &self.radius)
            .field("points", &self.points.len())
            .finish()
    }
}

impl<R: Real, const D: usize> KdTree<R, D> {
    /// An empty tree over `domain`.
    pub fn new(domain: Domain<R, D>) -> Self {
        sph_core::assert_supported_dim::<D>();
        KdTree {
            domain,
            radius: None,
            points: Vec::new(),
            tree: None,
            slack: 0.0,
        }
    }

    #[inline]
    fn candidates<F: FnMut(u32)>(
        &self,
        tree: &ImmutableKdTree<f64, D>,
        q: [f64; D],
        r: f64,
        visit: &mut F,
    ) {
        let reach = r + self.slack;
        tree.query(&q)
            .within::<SquaredEuclidean<f64>>(reach * reach)
            .unsorted()
            .visit(|item| visit(item.item));
    }
}

impl<R: Real, const D: usize> NeighborSearch<R, D> for KdTree<R, D> {
    fn build(&mut self, points: &[Vector<R, D>], radius: R) -> Result<(), Error> {
        self.radius = None;
        self.tree = None;
        self.points.clear();
        check_build(&self.domain, points, radius)?;
        self.points.extend_from_slice(points);
        let coords: Vec<[f64; D]> = points
            .iter()
            .map(|x| std::array::from_fn(|k| x[k].to_f64()))
            .collect();
        let mut scale = 0.0_f64;
        for c in &coords {
            for v in c {
                scale = scale.max(v.abs());
            }
        }
        for axis in self.domain.axes() {
            if let Axis::Periodic { lower, upper } = *axis {
                scale = scale.max(lower.to_f64().abs()).max(upper.to_f64().abs());
            }
        }
        let r = radius.to_f64();
        self.slack = 8.0 * R::EPSILON.to_f64() * (r + scale);
        if !coords.is_empty() {
            let tree = ImmutableKdTree::<f64, D>::new_from_slice(&coords).map_err(|_| {
                Error::IndexOverflow {
                    what: "points",
                    count: coords.len(),
                }
            })?;
            self.tree = Some(tree);
        }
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

    fn for_each_within_radius<F: FnMut(u32)>(&self, q: &Vector<R, D>, radius: R, mut visit: F) {
        if self.domain.has_periodic_axis() {
            // Single queries only: CSR fills go through `append_within_radius`, which
            // needs no buffer of its own.
            let mut found = Vec::new();
            self.append_within_radius(q, radius, &mut found);
            found.into_iter().for_each(visit);
            return;
        }
        if let Some(tree) = &self.tree {
            let qf: [f64; D] = std::array::from_fn(|k| q[k].to_f64());
            self.candidates(tree, qf, radius.to_f64(), &mut |j| {
                if is_neighbor(&self.domain.separation(q, &self.points[j as usize]), radius) {
                    visit(j);
                }
            });
        }
    }

    fn append_within_radius(&self, q: &Vector<R, D>, radius: R, out: &mut Vec<u32>) {
        let Some(tree) = &self.tree else {
            return;
        };
        if !self.domain.has_periodic_axis() {
            self.for_each_within_radius(q, radius, |j| out.push(j));
            return;
        }
        let start = out.len();
        let qf: [f64; D] = std::array::from_fn(|k| q[k].to_f64());
        // Images of q shifted by one period towards each face it is within reach of.
        let reach = radius.to_f64() + self.slack;
        let mut shifts = [[0.0_f64; 3]; D];
        let mut counts = [1usize; D];
        for (k, axis) in self.domain.axes().iter().enumerate() {
            if let Axis::Periodic { lower, upper } = *axis {
                let (lo, hi) = (lower.to_f64(), upper.to_f64());
                if qf[k] - lo < reach {
                    shifts[k][counts[k]] = hi - lo;
                    counts[k] += 1;
                }
                if hi - qf[k] < reach {
                    shifts[k][counts[k]] = lo - hi;
                    counts[k] += 1;
                }
            }
        }
        let total: usize = counts.iter().product();
        for t in 0..total {
            let mut rest = t;
            let image: [f64; D] = std::array::from_fn(|k| {
                let s = shifts[k][rest % counts[k]];
                rest /= counts[k];
                qf[k] + s
            });
            self.candidates(tree, image, radius.to_f64(), &mut |j| out.push(j));
        }
        if total > 1 {
            // Two images can propose the same point when r is close to L/2.
            out[start..].sort_unstable();
            let mut kept = start;
            for i in start..out.len() {
                if i == start || out[i] != out[kept - 1] {
                    out[kept] = out[i];
                    kept += 1;
                }
            }
            out.truncate(kept);
        }
        // The exact rule decides, in place.
        let mut kept = start;
        for i in start..out.len() {
            let j = out[i];
            out[kept] = j;
            kept += usize::from(is_neighbor(
                &self.domain.separation(q, &self.points[j as usize]),
                radius,
            ));
        }
        out.truncate(kept);
    }
}
