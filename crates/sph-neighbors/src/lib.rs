//! Neighbour search for SPH: which points lie within a radius of each query point.
//!
//! A [`NeighborSearch`] builds an index over a point set for a search radius, answers
//! "all points within r of q", and fills a CSR [`NeighborList`] for a whole query set (the
//! same set, or another one such as boundary particles), in parallel and bit-identically
//! for any number of threads. Three finders, one contract:
//!
//! - [`BruteForce`]: the O(N^2) reference every other finder is tested against;
//! - [`CellGrid`]: a uniform grid of cells no smaller than the radius, filled by a counting
//!   sort; the fast default, with an optional Z-order (Morton) [`Permutation`] for
//!   callers to reorder their particles by;
//! - [`KdTree`]: a `kiddo` k-d tree, suited to strongly varying smoothing lengths.
//!
//! **The neighbour rule**, the same in every finder: point `j` is a neighbour of query `q`
//! for radius `r` exactly when `d . d <= r * r`, where `d = domain.separation(q, x_j)` is
//! the minimum-image separation ([`Domain::separation`]) and both sides are evaluated in
//! the precision `R`. A point at exactly distance `r` is a neighbour, and so is the query
//! point itself. Rows of the CSR list are sorted by ascending index. Periodic axes require
//! `r <= L / 2`, so each neighbour appears once.
//!
//! ```
//! use sph_core::{Domain, NeighborList, Vector};
//! use sph_neighbors::{CellGrid, NeighborSearch};
//!
//! let points: Vec<Vector<f64, 2>> =
//!     (0..100).map(|k| Vector::<f64, 2>::new((k % 10) as f64, (k / 10) as f64)).collect();
//! let mut grid = CellGrid::new(Domain::unbounded());
//! grid.build(&points, 1.0)?;
//! let mut list = NeighborList::new();
//! grid.fill(&points, &mut list)?;
//! // An interior lattice point has itself and four neighbours at distance exactly 1.
//! assert_eq!(list.neighbors(55), &[45, 54, 55, 56, 65]);
//! # Ok::<(), sph_core::Error>(())
//! ```

mod brute_force;
mod cell_grid;
mod kd_tree;

pub use brute_force::BruteForce;
pub use cell_grid::CellGrid;
pub use kd_tree::KdTree;

use rayon::prelude::*;
use sph_core::{Domain, Error, Field, NeighborList, Permutation, Real, Vector};

/// A spatial index over a point set that answers fixed-radius neighbour queries.
///
/// Implementations must follow the neighbour rule of the crate docs exactly (the
/// `sph-tests` suite checks it against [`BruteForce`]). Only
/// [`NeighborSearch::for_each_within_radius`] has to be written; CSR fills are derived.
pub trait NeighborSearch<R: Real, const D: usize>: Send + Sync {
    /// Indexes `points` for queries of radius up to `radius`, reusing earlier storage.
    ///
    /// Errors: a non-finite point or one outside the domain, a radius that is not positive
    /// and finite or exceeds half a period, more than `u32::MAX` points. On error the finder
    /// holds no points.
    fn build(&mut self, points: &[Vector<R, D>], radius: R) -> Result<(), Error>;

    /// The domain whose minimum-image separation defines distance.
    fn domain(&self) -> &Domain<R, D>;

    /// The radius the index was built for (`None` before a successful build).
    fn radius(&self) -> Option<R>;

    /// The number of indexed points.
    fn num_points(&self) -> usize;

    /// Calls `visit(j)` once for every indexed point `j` within `radius` of `q`, in no
    /// particular order. `radius` must not exceed the built radius and `q` must be finite
    /// and inside the domain; callers that cannot promise this use the checked fills.
    fn for_each_within_radius<F: FnMut(u32)>(&self, q: &Vector<R, D>, radius: R, visit: F);

    /// Whether [`NeighborSearch::for_each_within_radius`] currently visits indices in
    /// ascending order, so CSR fills can skip sorting each row. Returning `true` wrongly
    /// yields unsorted rows (the `sph-tests` suite catches it).
    fn visits_in_ascending_order(&self) -> bool {
        false
    }

    /// A permutation that would store the indexed points in the order this finder queries
    /// fastest, or `None` when they are in that order already or the finder has no
    /// preferred order (the default). A driver applies it to every per-particle array and
    /// rebuilds. [`CellGrid`] returns its cell order, after which fills skip the row sort.
    fn locality_order(&self) -> Result<Option<Permutation>, Error> {
        Ok(None)
    }

    /// Appends to `out` every indexed point within `radius` of `q`, in the order
    /// [`NeighborSearch::for_each_within_radius`] visits them. Finders override it where
    /// writing in bulk is faster than one call per neighbour.
    #[inline]
    fn append_within_radius(&self, q: &Vector<R, D>, radius: R, out: &mut Vec<u32>) {
        self.for_each_within_radius(q, radius, |j| out.push(j));
    }

    /// Writes every indexed point within `radius` of `q` into `out` from index `start` on
    /// (at most `out.len()`), in the order [`NeighborSearch::for_each_within_radius`]
    /// visits them, and returns the index past the last one written. `out` may be left
    /// longer: its entries from the returned index on are scratch for the next call to
    /// overwrite, so a buffer filled query after query is not truncated and zeroed again
    /// for every query. The default truncates `out` to `start` and appends.
    #[inline]
    fn write_within_radius(
        &self,
        q: &Vector<R, D>,
        radius: R,
        out: &mut Vec<u32>,
        start: usize,
    ) -> usize {
        out.truncate(start);
        self.append_within_radius(q, radius, out);
        out.len()
    }

    /// [`NeighborSearch::for_each_within_radius`] at the built radius.
    #[inline]
    fn for_each_within<F: FnMut(u32)>(&self, q: &Vector<R, D>, visit: F) {
        if let Some(r) = self.radius() {
            self.for_each_within_radius(q, r, visit);
        }
    }

    /// The points within the built radius of `q`, ascending, into `out` (cleared first).
    fn query(&self, q: &Vector<R, D>, out: &mut Vec<u32>) -> Result<(), Error> {
        let radius = self.radius().ok_or(Error::NotBuilt)?;
        self.domain()
            .check_points(std::slice::from_ref(q), Field::QueryPoint)?;
        out.clear();
        self.for_each_within_radius(q, radius, |j| out.push(j));
        if !self.visits_in_ascending_order() {
            out.sort_unstable();
        }
        Ok(())
    }

    /// Fills `list` with one sorted row per query point, at the built radius.
    ///
    /// Input errors are found before `list` is touched; only an overflow of the `u32`
    /// pair count (more than 4e9 pairs) is found later, and then leaves `list` empty.
    fn fill(&self, queries: &[Vector<R, D>], list: &mut NeighborList) -> Result<(), Error>
    where
        Self: Sized,
    {
        let radius = self.radius().ok_or(Error::NotBuilt)?;
        self.domain().check_points(queries, Field::QueryPoint)?;
        fill_rows(self, queries, |_| radius, list)
    }

    /// Fills `list` with one sorted row per query point, query `i` using `radii[i]` (for
    /// variable smoothing lengths). Every radius must be positive, finite and at most the
    /// built radius.
    fn fill_with_radii(
        &self,
        queries: &[Vector<R, D>],
        radii: &[R],
        list: &mut NeighborList,
    ) -> Result<(), Error>
    where
        Self: Sized,
    {
        let built = self.radius().ok_or(Error::NotBuilt)?;
        if radii.len() != queries.len() {
            return Err(Error::LengthMismatch {
                field: Field::SearchRadius,
                expected: queries.len(),
                found: radii.len(),
            });
        }
        for (index, &r) in radii.iter().enumerate() {
            if !r.finite() {
                return Err(Error::NonFinite {
                    field: Field::SearchRadius,
                    index,
                    component: 0,
                    value: r.to_f64(),
                });
            }
            if r <= R::zero() {
                return Err(Error::NonPositive {
                    field: Field::SearchRadius,
                    index,
                    value: r.to_f64(),
                });
            }
            if r > built {
                return Err(Error::RadiusAboveBuilt {
                    index,
                    radius: r.to_f64(),
                    built: built.to_f64(),
                });
            }
        }
        self.domain().check_points(queries, Field::QueryPoint)?;
        fill_rows(self, queries, |i| radii[i], list)
    }
}

/// `d . d` summed left to right ([`sph_core::operators::squared_norm`]), so that finders
/// storing coordinates axis by axis, and pair sums filtering a list, reproduce it to the bit.
#[inline(always)]
pub(crate) fn squared_length<R: Real, const D: usize>(d: &Vector<R, D>) -> R {
    sph_core::operators::squared_norm(d)
}

/// The neighbour rule every finder applies: `j` is a neighbour of a query at separation
/// `d` when `d . d <= r^2`, summed left to right in `R` (so a point at exactly `r` is
/// one). An outside finder that applies it agrees with [`BruteForce`] to the bit.
#[inline(always)]
pub fn is_neighbor<R: Real, const D: usize>(d: &Vector<R, D>, radius: R) -> bool {
    squared_length(d) <= radius * radius
}

/// Queries per parallel task: large enough to amortise scheduling, small enough to balance.
const CHUNK: usize = 512;

/// Builds the CSR rows chunk by chunk in parallel, each chunk into its own buffer (kept
/// in the list between fills), then copies the chunks into place in query order, so the
/// result does not depend on how rayon schedules the chunks.
fn fill_rows<R: Real, const D: usize, N: NeighborSearch<R, D>>(
    finder: &N,
    queries: &[Vector<R, D>],
    radius_of: impl Fn(usize) -> R + Sync,
    list: &mut NeighborList,
) -> Result<(), Error> {
    if u32::try_from(queries.len()).is_err() {
        return Err(Error::IndexOverflow {
            what: "query points",
            count: queries.len(),
        });
    }
    let presorted = finder.visits_in_ascending_order();
    let (offsets, indices, scratch) = list.raw_parts_with_scratch_mut();
    let num_chunks = queries.len().div_ceil(CHUNK);
    scratch.resize_with(num_chunks, Vec::new);
    offsets.resize(queries.len() + 1, 0);
    offsets[0] = 0;
    queries
        .par_chunks(CHUNK)
        .zip(offsets[1..].par_chunks_mut(CHUNK))
        .zip(scratch.par_iter_mut())
        .enumerate()
        .for_each(|(c, ((chunk, counts), buffer))| {
            // The buffer keeps its length from the last fill: rows are written over it
            // and it is cut to the rows at the end, so only growth is zeroed.
            let mut end = 0;
            for (k, (q, count)) in chunk.iter().zip(counts.iter_mut()).enumerate() {
                let start = end;
                end = finder.write_within_radius(q, radius_of(c * CHUNK + k), buffer, start);
                if !presorted {
                    sort_row(&mut buffer[start..end]);
                }
                *count = (end - start) as u32;
                let wanted = (end + 1) * chunk.len();
                if k == 0 && buffer.capacity() < wanted {
                    // Size a new buffer from its first row, so it rarely grows.
                    buffer.reserve((wanted * 5 / 4).saturating_sub(buffer.len()));
                }
            }
            buffer.truncate(end);
        });
    let total: usize = scratch.iter().map(Vec::len).sum();
    if u32::try_from(total).is_err() {
        // Leave a valid (empty) list rather than half-written offsets.
        offsets.clear();
        offsets.push(0);
        indices.clear();
        return Err(Error::IndexOverflow {
            what: "neighbour pairs",
            count: total,
        });
    }
    for i in 1..offsets.len() {
        offsets[i] += offsets[i - 1];
    }
    // `resize` only writes the entries beyond the previous length, so a list refilled
    // every step is not cleared and rewritten twice.
    indices.resize(total, 0);
    copy_chunks(indices.as_mut_slice(), scratch);
    Ok(())
}

/// Sorts a row ascending. A simulation's rows are nearly sorted: its particles are
/// reordered by cell now and then and move a little in between, so a query visits them
/// almost in index order. Insertion sort takes such a row in a few shifts per entry, where
/// `sort_unstable` would partition it; past four shifts per entry on average it hands the
/// rest to `sort_unstable`. The result is the same either way.
fn sort_row(row: &mut [u32]) {
    let budget = 4 * row.len();
    let mut shifts = 0usize;
    for k in 1..row.len() {
        let x = row[k];
        let mut j = k;
        while j > 0 && row[j - 1] > x {
            row[j] = row[j - 1];
            j -= 1;
        }
        row[j] = x;
        shifts += k - j;
        if shifts > budget {
            row.sort_unstable();
            return;
        }
    }
}

/// Copies the chunk buffers one after another into `dst`, in parallel by recursive halving
/// (no allocation, unlike collecting the destination slices first).
fn copy_chunks(dst: &mut [u32], src: &[Vec<u32>]) {
    match src {
        [] => {}
        [one] => dst.copy_from_slice(one),
        _ => {
            let (left, right) = src.split_at(src.len() / 2);
            let split = left.iter().map(Vec::len).sum();
            let (dst_left, dst_right) = dst.split_at_mut(split);
            rayon::join(
                || copy_chunks(dst_left, left),
                || copy_chunks(dst_right, right),
            );
        }
    }
}

/// Checks the inputs of a build: a radius the domain accepts (positive, finite, at most
/// half a period), at most `u32::MAX` points, every point finite and inside a bounded
/// domain. Every finder calls it first, so their errors agree; an outside finder calls it
/// to give the same errors.
pub fn check_build<R: Real, const D: usize>(
    domain: &Domain<R, D>,
    points: &[Vector<R, D>],
    radius: R,
) -> Result<(), Error> {
    domain.check_radius(radius)?;
    if u32::try_from(points.len()).is_err() {
        return Err(Error::IndexOverflow {
            what: "points",
            count: points.len(),
        });
    }
    domain.check_points(points, Field::Position)
}

/// Interleaves the bits of per-axis cell coordinates into a Z-order (Morton) key.
pub(crate) fn morton_key<const D: usize>(cell: [u32; D]) -> u64 {
    let bits = 64 / D as u32;
    let mut key = 0u64;
    for b in 0..bits {
        for (k, &c) in cell.iter().enumerate() {
            key |= u64::from((c >> b) & 1) << (b as usize * D + k);
        }
    }
    key
}

/// Sorts point indices by a key, ties by index, into a gather permutation.
pub(crate) fn permutation_by_key(keys: &[u64]) -> Permutation {
    let mut order: Vec<u32> = (0..keys.len() as u32).collect();
    order.par_sort_unstable_by_key(|&i| (keys[i as usize], i));
    Permutation::new(order).expect("a sorted index range is a permutation")
}

#[cfg(test)]
mod tests {
    use super::sort_row;

    #[test]
    fn rows_are_sorted_nearly_sorted_or_not() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for len in [0usize, 1, 2, 7, 74, 300] {
            // In order but for a few swaps of neighbours (insertion sort's case), then
            // shuffled (past its budget: sort_unstable's).
            for swaps in [0, 3, len * len] {
                let mut row: Vec<u32> = (0..len as u32).map(|k| 3 * k + 1).collect();
                for _ in 0..swaps.min(10_000) {
                    if len > 1 {
                        let a = (next() % len as u64) as usize;
                        let b = if swaps > len {
                            (next() % len as u64) as usize
                        } else {
                            (a + 1) % len
                        };
                        row.swap(a, b);
                    }
                }
                let mut expected = row.clone();
                expected.sort_unstable();
                sort_row(&mut row);
                assert_eq!(row, expected, "length {len}, {swaps} swaps");
            }
        }
    }
}
