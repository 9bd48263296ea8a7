use rayon::prelude::*;
use sph_core::{Axis, Domain, Error, Permutation, Real, Vector};

use crate::{NeighborSearch, check_build, is_neighbor, morton_key, permutation_by_key};

/// A uniform grid of cells at least as wide as the search radius, so the neighbours of a
/// point lie in its own cell and the `3^D - 1` around it.
///
/// Built by a counting sort of the points by cell (stable, so points keep their index
/// order inside a cell), with a copy of the positions in cell order so a query reads
/// memory contiguously along the fastest axis. Periodic axes are divided into a whole
/// number of cells; an unbounded axis spans the points' bounding box. The number of cells
/// is capped at about four per point: sparse, clustered sets get wider cells instead of a
/// mostly empty grid (correct either way, since wider cells only add candidates).
///
/// [`CellGrid::morton_permutation`] gives the Z-order of the points by cell, for callers to
/// reorder their particles with so that neighbours are close in memory.
#[derive(Clone, Debug)]
pub struct CellGrid<R: Real, const D: usize> {
    domain: Domain<R, D>,
    radius: Option<R>,
    origin: [f64; D],
    inv_width: [f64; D],
    dims: [usize; D],
    /// `cell_start[c]..cell_start[c + 1]` are the sorted slots of cell `c`.
    cell_start: Vec<u32>,
    /// Point index in each sorted slot.
    sorted: Vec<u32>,
    /// Positions in sorted order.
    sorted_x: Vec<Vector<R, D>>,
    /// Linear cell of each point, by original index.
    cell_of: Vec<u32>,
}

impl<R: Real, const D: usize> Default for CellGrid<R, D> {
    fn default() -> Self {
        Self::new(Domain::unbounded())
    }
}

impl<R: Real, const D: usize> CellGrid<R, D> {
    /// An empty grid over `domain`.
    pub fn new(domain: Domain<R, D>) -> Self {
        sph_core::assert_supported_dim::<D>();
        CellGrid {
            domain,
            radius: None,
            origin: [0.0; D],
            inv_width: [1.0; D],
            dims: [1; D],
            cell_start: Vec::new(),
            sorted: Vec::new(),
            sorted_x: Vec::new(),
            cell_of: Vec::new(),
        }
    }

    /// The number of cells along each axis.
    pub fn dims(&self) -> [usize; D] {
        self.dims
    }

    /// The Z-order (Morton) permutation of the indexed points by cell, ties by index.
    ///
    /// Apply it (through `sph_core::Permute`) to every per-particle array, then rebuild the
    /// grid: consecutive particles are then close in space.
    pub fn morton_permutation(&self) -> Result<Permutation, Error> {
        if self.radius.is_none() {
            return Err(Error::NotBuilt);
        }
        let keys: Vec<u64> = self
            .cell_of
            .par_iter()
            .map(|&c| morton_key(self.coords_of(c as usize)))
            .collect();
        Ok(permutation_by_key(&keys))
    }

    fn coords_of(&self, mut linear: usize) -> [u32; D] {
        std::array::from_fn(|k| {
            let c = linear % self.dims[k];
            linear /= self.dims[k];
            c as u32
        })
    }

    #[inline(always)]
    fn cell_coord(&self, x: R, k: usize) -> i64 {
        ((x.to_f64() - self.origin[k]) * self.inv_width[k]).floor() as i64
    }

    /// Chooses the cell layout for `points` and the radius.
    fn layout(&mut self, points: &[Vector<R, D>], radius: R) {
        let mut lower = [f64::INFINITY; D];
        let mut upper = [f64::NEG_INFINITY; D];
        for x in points {
            for k in 0..D {
                lower[k] = lower[k].min(x[k].to_f64());
                upper[k] = upper[k].max(x[k].to_f64());
            }
        }
        for k in 0..D {
            if let Axis::Periodic {
                lower: lo,
                upper: hi,
            } = self.domain.axes()[k]
            {
                lower[k] = lo.to_f64();
                upper[k] = hi.to_f64();
            }
        }
        // The neighbour test runs in R: its rounding (relative to the coordinates'
        // magnitude, including the period subtracted for the minimum image) can accept a
        // pair slightly farther apart than r. Cells get that much extra width, so such a
        // pair is still in adjacent cells.
        let scale = (0..D)
            .map(|k| lower[k].abs().max(upper[k].abs()))
            .fold(0.0, f64::max);
        let eps = R::EPSILON.to_f64();
        let r = radius.to_f64();
        let mut width = r + 8.0 * eps * (r + scale);
        let max_cells = (4 * points.len()).max(64) as f64;
        loop {
            let mut total = 1.0;
            for k in 0..D {
                let extent = upper[k] - lower[k];
                let (n, w) = if self.domain.period(k).is_some() {
                    let n = (extent / width).floor().max(1.0);
                    (n, extent / n)
                } else {
                    ((extent / width).floor() + 1.0, width)
                };
                self.dims[k] = n as usize;
                self.origin[k] = lower[k];
                self.inv_width[k] = 1.0 / w;
                total *= n;
            }
            if total <= max_cells {
                break;
            }
            width *= (total / max_cells).powf(1.0 / D as f64) * 1.01;
        }
    }
}

/// The up to three distinct cells along one axis around coordinate `c`.
#[derive(Clone, Copy)]
struct AxisCells {
    cells: [usize; 3],
    len: usize,
}

impl AxisCells {
    #[inline(always)]
    fn around(c: i64, n: usize, periodic: bool) -> Self {
        let mut out = AxisCells {
            cells: [0; 3],
            len: 0,
        };
        for o in -1..=1 {
            let mut cell = c + o;
            if periodic {
                cell = cell.rem_euclid(n as i64);
            } else if cell < 0 || cell >= n as i64 {
                continue;
            }
            let cell = cell as usize;
            if !out.cells[..out.len].contains(&cell) {
                out.cells[out.len] = cell;
                out.len += 1;
            }
        }
        out.cells[..out.len].sort_unstable();
        out
    }
}

impl<R: Real, const D: usize> NeighborSearch<R, D> for CellGrid<R, D> {
    fn build(&mut self, points: &[Vector<R, D>], radius: R) -> Result<(), Error> {
        self.radius = None;
        self.sorted.clear();
        self.sorted_x.clear();
        self.cell_of.clear();
        self.cell_start.clear();
        check_build(&self.domain, points, radius)?;
        if points.is_empty() {
            self.dims = [1; D];
            self.cell_start.extend_from_slice(&[0, 0]);
            self.radius = Some(radius);
            return Ok(());
        }
        self.layout(points, radius);
        let this = &*self;
        let cell_of: Vec<u32> = points
            .par_iter()
            .map(|x| {
                let mut linear = 0usize;
                for k in (0..D).rev() {
                    let c = this.cell_coord(x[k], k).clamp(0, this.dims[k] as i64 - 1);
                    linear = linear * this.dims[k] + c as usize;
                }
                linear as u32
            })
            .collect();
        self.cell_of = cell_of;
        let num_cells: usize = self.dims.iter().product();
        self.cell_start.resize(num_cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..num_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        let mut cursor = self.cell_start.clone();
        self.sorted.resize(points.len(), 0);
        self.sorted_x.resize(points.len(), Vector::<R, D>::zeros());
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = cursor[c as usize] as usize;
            cursor[c as usize] += 1;
            self.sorted[slot] = i as u32;
            self.sorted_x[slot] = points[i];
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
        self.sorted.len()
    }

    #[inline]
    fn for_each_within_radius<F: FnMut(u32)>(&self, q: &Vector<R, D>, radius: R, mut visit: F) {
        if self.sorted.is_empty() {
            return;
        }
        let mut around = [AxisCells {
            cells: [0; 3],
            len: 0,
        }; D];
        for (k, cells) in around.iter_mut().enumerate() {
            let periodic = self.domain.period(k).is_some();
            let mut c = self.cell_coord(q[k], k);
            if periodic {
                c = c.clamp(0, self.dims[k] as i64 - 1);
            }
            *cells = AxisCells::around(c, self.dims[k], periodic);
            if cells.len == 0 {
                return;
            }
        }
        // Runs of consecutive cells along axis 0 are contiguous in the sorted arrays.
        let mut runs = [(0usize, 0usize); 3];
        let mut num_runs = 0;
        let a0 = around[0];
        for &c in &a0.cells[..a0.len] {
            if num_runs > 0 && runs[num_runs - 1].1 + 1 == c {
                runs[num_runs - 1].1 = c;
            } else {
                runs[num_runs] = (c, c);
                num_runs += 1;
            }
        }
        let outer: usize = around[1..].iter().map(|a| a.len).product();
        for t in 0..outer {
            let mut rest = t;
            let mut base = 0usize;
            let mut stride = self.dims[0];
            for (k, a) in around.iter().enumerate().skip(1) {
                base += a.cells[rest % a.len] * stride;
                rest /= a.len;
                stride *= self.dims[k];
            }
            for &(first, last) in &runs[..num_runs] {
                let start = self.cell_start[base + first] as usize;
                let end = self.cell_start[base + last + 1] as usize;
                for slot in start..end {
                    if is_neighbor(&self.domain.separation(q, &self.sorted_x[slot]), radius) {
                        visit(self.sorted[slot]);
                    }
                }
            }
        }
    }
}
