use rayon::prelude::*;
use sph_core::parallel::ELEMENTS_PER_TASK;
use sph_core::{Axis, Domain, Error, Permutation, Real, Vector};

use crate::{NeighborSearch, check_build, morton_key, permutation_by_key};

/// The most cells a search reaches along one axis on either side: cells are at least
/// `r / MAX_SUBDIVISION` wide.
const MAX_SUBDIVISION: usize = 4;

/// A uniform grid of cells at least `r / k` wide (`k` cells per radius; see
/// [`CellGrid::new`] for the default), so the neighbours of a point lie within `k` cells
/// of its own along every axis.
///
/// Built by a stable counting sort of the points by cell, with a copy of the positions in
/// cell order so a query reads memory contiguously along the fastest axis (axis 0). A query
/// walks the rows of cells along axis 0 and skips every row, and every cell at the ends of
/// a row, whose nearest face is farther than `r` (plus a rounding slack): with `k = 2` the
/// candidates tested are about 40 % of those of a plain 3^3 stencil in 3D. Without
/// periodic axes a row is one run of slots, its ends counted from the cells' gaps.
///
/// **Vector test.** On a CPU with AVX-512, `f64` points in 3D without periodic axes are
/// tested eight slots at a time, with the same operations as the scalar test (so the same
/// rows on every CPU).
///
/// Periodic axes are divided into a whole number of cells; an unbounded axis spans the
/// points' bounding box. The number of cells is capped at about four per point, so sparse,
/// clustered sets get wider cells instead of a mostly empty grid.
///
/// **Order.** Rows of a CSR list must be ascending. Cells are visited in ascending order of
/// their linear index, so when the points are stored in the grid's own cell order (apply
/// [`CellGrid::cell_order_permutation`]) every query visits its neighbours in ascending
/// order and the fill needs no sort. [`CellGrid::morton_permutation`] gives the Z-order of
/// the points by cell instead, the better layout for other passes over the particles.
#[derive(Clone, Debug)]
pub struct CellGrid<R: Real, const D: usize> {
    domain: Domain<R, D>,
    subdivision: usize,
    radius: Option<R>,
    /// Absolute slack on the radius for pruning cells, covering the rounding of the
    /// neighbour test in `R`.
    slack: f64,
    origin: [f64; D],
    width: [f64; D],
    inv_width: [f64; D],
    dims: [usize; D],
    /// `cell_start[c]..cell_start[c + 1]` are the sorted slots of cell `c`.
    cell_start: Vec<u32>,
    /// Point index in each sorted slot, then `LANES` slots of padding.
    sorted: Vec<u32>,
    /// Coordinates in sorted order, one array per axis (so a run of slots is read as
    /// `D` contiguous streams), then `LANES` slots of padding: a vector test loads whole
    /// vectors from the last run's start.
    coords: [Vec<R>; D],
    /// Linear cell of each point, by original index.
    cell_of: Vec<u32>,
    /// Scratch for the counting sort's insertion cursors, kept between builds.
    cursor: Vec<u32>,
    /// Whether `sorted` is the identity (points already in cell order).
    in_cell_order: bool,
    /// The AVX-512 token, where this CPU has it: queries of `f64` points in 3D test eight
    /// candidates at a time ([`compress_run_f64x8`]).
    #[cfg(target_arch = "x86_64")]
    v4: Option<pulp::x86::V4>,
}

/// Slots of padding after the sorted points: the widest vector test's lanes.
const LANES: usize = 8;

/// `t.floor() as i64`, without the call to libm's `floor` that the baseline x86-64 target
/// makes (it has no rounding instruction), a call a fill would pay per query and axis.
#[inline(always)]
fn floor_to_i64(t: f64) -> i64 {
    let c = t as i64;
    c.saturating_sub(i64::from((c as f64) > t))
}

/// `t.ceil() as i64`, likewise.
#[inline(always)]
fn ceil_to_i64(t: f64) -> i64 {
    let c = t as i64;
    c.saturating_add(i64::from((c as f64) < t))
}

impl<R: Real, const D: usize> Default for CellGrid<R, D> {
    fn default() -> Self {
        Self::new(Domain::unbounded())
    }
}

/// The cells along one axis that a query may reach, ascending by cell index, each with
/// the distance from the query to the cell's nearest face (0 inside it).
#[derive(Clone, Copy)]
struct AxisCells {
    cells: [(usize, f64); 2 * MAX_SUBDIVISION + 1],
    len: usize,
}

impl AxisCells {
    const EMPTY: AxisCells = AxisCells {
        cells: [(0, 0.0); 2 * MAX_SUBDIVISION + 1],
        len: 0,
    };
}

/// Cells on either side of a query's own along one axis that a search may reach.
const SIDE: usize = MAX_SUBDIVISION;

/// The cells along a bounded (non-periodic) axis that a query may reach: `gaps[SIDE + i]`
/// is the squared distance from the query to the nearest face of cell `center + i` (`center`
/// is the query's own cell, clamped into the grid), infinite for a cell outside the grid or
/// farther than the reach; the finite ones are `first..=last`. The faces lie in ascending
/// order, so the gaps grow away from `center` on either side and the cells within any
/// budget are one contiguous range around it. Kept under 128 bytes, which the compiler
/// copies inline rather than through a `memcpy` call.
#[derive(Clone, Copy)]
struct BoundedAxis {
    center: usize,
    first: usize,
    last: usize,
    gaps: [f64; 2 * SIDE + 1],
}

impl BoundedAxis {
    /// Whether the query's own (or nearest) cell is out of reach, and so every cell.
    #[inline(always)]
    fn is_empty(&self) -> bool {
        self.gaps[SIDE].is_infinite()
    }

    /// The cell `center + i - SIDE` of gap index `i`, times `stride`.
    #[inline(always)]
    fn offset(&self, i: usize, stride: usize) -> usize {
        (self.center + i - SIDE) * stride
    }

    /// The cells `center - below..=center + above` within `budget2` of the query once
    /// `gap2` (the row's squared distance along the other axes) is added; the center cell
    /// must be within it. Counted without a branch per cell.
    #[inline(always)]
    fn reach_within(&self, gap2: f64, budget2: f64) -> (usize, usize) {
        let within = |g: &f64| usize::from(gap2 + g <= budget2);
        let below = self.gaps[..SIDE].iter().map(within).sum();
        let above = self.gaps[SIDE + 1..].iter().map(within).sum();
        (below, above)
    }
}

impl<R: Real, const D: usize> CellGrid<R, D> {
    /// An empty grid over `domain` with one cell per search radius for `f64` points in 3D
    /// without periodic axes, two otherwise.
    ///
    /// One cell per radius makes each row of cells a run of about `3 (r / dx)^3` slots,
    /// which the AVX-512 test takes eight at a time, so testing the extra candidates costs
    /// less than the finer cells that would prune them (timings in
    /// docs/2026-12-24-benchmarks-history.md). Without the vector test (`f32`, 2D,
    /// periodic axes), two cells per radius prune more
    /// candidates and win. The choice does not depend on the CPU, so a simulation orders
    /// its particles, and sums its pairs, the same way on every machine.
    pub fn new(domain: Domain<R, D>) -> Self {
        let vector_test = D == 3
            && std::any::TypeId::of::<R>() == std::any::TypeId::of::<f64>()
            && !domain.has_periodic_axis();
        Self::with_subdivision(domain, if vector_test { 1 } else { 2 })
    }

    /// An empty grid over `domain` with `cells_per_radius` cells (1 to 4) per search
    /// radius: 1 is the classic `3^D` stencil, larger values test fewer candidates at the
    /// cost of more, smaller cells. Values outside 1..=4 are clamped.
    pub fn with_subdivision(domain: Domain<R, D>, cells_per_radius: usize) -> Self {
        sph_core::assert_supported_dim::<D>();
        CellGrid {
            domain,
            subdivision: cells_per_radius.clamp(1, MAX_SUBDIVISION),
            radius: None,
            slack: 0.0,
            origin: [0.0; D],
            width: [1.0; D],
            inv_width: [1.0; D],
            dims: [1; D],
            cell_start: Vec::new(),
            sorted: Vec::new(),
            coords: std::array::from_fn(|_| Vec::new()),
            cell_of: Vec::new(),
            cursor: Vec::new(),
            in_cell_order: false,
            #[cfg(target_arch = "x86_64")]
            v4: pulp::x86::V4::try_new(),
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
            .with_min_len(ELEMENTS_PER_TASK)
            .map(|&c| morton_key(self.coords_of(c as usize)))
            .collect();
        Ok(permutation_by_key(&keys))
    }

    /// The permutation that stores the points in the grid's cell order (cells by linear
    /// index, axis 0 fastest; points of a cell by index). After applying it and
    /// rebuilding, CSR fills visit neighbours in ascending order and skip their sort.
    pub fn cell_order_permutation(&self) -> Result<Permutation, Error> {
        if self.radius.is_none() {
            return Err(Error::NotBuilt);
        }
        Permutation::new(self.sorted[..self.cell_of.len()].to_vec())
    }

    /// Whether the indexed points are in the grid's cell order (see
    /// [`CellGrid::cell_order_permutation`]).
    pub fn is_in_cell_order(&self) -> bool {
        self.in_cell_order
    }

    fn coords_of(&self, mut linear: usize) -> [u32; D] {
        std::array::from_fn(|k| {
            let c = linear % self.dims[k];
            linear /= self.dims[k];
            c as u32
        })
    }

    #[inline(always)]
    fn cell_coord(&self, x: f64, k: usize) -> i64 {
        floor_to_i64((x - self.origin[k]) * self.inv_width[k])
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
        // pair slightly farther apart than r. That much slack keeps such a pair within
        // reach of the cell search and of the pruning.
        let scale = (0..D)
            .map(|k| lower[k].abs().max(upper[k].abs()))
            .fold(0.0, f64::max);
        let r = radius.to_f64();
        self.slack = 8.0 * R::EPSILON.to_f64() * (r + scale);
        let mut width = (r + self.slack) / self.subdivision as f64;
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
                self.width[k] = w;
                self.inv_width[k] = 1.0 / w;
                total *= n;
            }
            if total <= max_cells {
                break;
            }
            width *= (total / max_cells).powf(1.0 / D as f64) * 1.01;
        }
    }

    /// Writes the cells along axis `k` within reach of coordinate `x` into `out` (in
    /// place: returned by value, the struct is too large to be copied inline, and each
    /// axis and query would pay a `memmove` call).
    #[inline(always)]
    fn axis_cells(&self, x: f64, k: usize, reach: f64, out: &mut AxisCells) {
        let n = self.dims[k];
        let periodic = self.domain.period(k).is_some();
        out.len = 0;
        // How many cells the reach spans on either side (at most `subdivision`, more only
        // where wide cells were forced by the cell cap, which also keeps this small).
        let span = ceil_to_i64(reach * self.inv_width[k]).clamp(1, MAX_SUBDIVISION as i64);
        if periodic && n < 2 * span as usize + 1 {
            // The stencil would meet a cell twice: take every cell once, unpruned.
            for c in 0..n {
                out.cells[c] = (c, 0.0);
            }
            out.len = n;
            return;
        }
        let mut c0 = self.cell_coord(x, k);
        if periodic {
            c0 = c0.clamp(0, n as i64 - 1);
        }
        let mut wrapped = false;
        for o in -span..=span {
            let c = c0 + o;
            let lo = self.origin[k] + c as f64 * self.width[k];
            let hi = lo + self.width[k];
            let gap = if x < lo {
                lo - x
            } else if x > hi {
                x - hi
            } else {
                0.0
            };
            if gap > reach {
                continue;
            }
            let cell = if periodic {
                wrapped |= c < 0 || c >= n as i64;
                c.rem_euclid(n as i64) as usize
            } else if c < 0 || c >= n as i64 {
                continue;
            } else {
                c as usize
            };
            out.cells[out.len] = (cell, gap * gap);
            out.len += 1;
        }
        if wrapped {
            out.cells[..out.len].sort_unstable_by_key(|&(c, _)| c);
        }
    }

    /// The cells along bounded axis `k` within `reach` of coordinate `x`.
    #[inline(always)]
    fn bounded_axis(&self, x: f64, k: usize, reach: f64) -> BoundedAxis {
        let n = self.dims[k] as i64;
        // How many cells the reach spans on either side (at most `subdivision`, more only
        // where wide cells were forced by the cell cap, which also keeps this small).
        let span = ceil_to_i64(reach * self.inv_width[k]).clamp(1, SIDE as i64);
        let center = self.cell_coord(x, k).clamp(0, n - 1);
        let mut gaps = [f64::INFINITY; 2 * SIDE + 1];
        let (mut first, mut last) = (SIDE, SIDE);
        for i in -span..=span {
            let cell = center + i;
            if cell < 0 || cell >= n {
                continue;
            }
            // The faces as `axis_cells` places them, so both prune the same cells.
            let lo = self.origin[k] + cell as f64 * self.width[k];
            let hi = lo + self.width[k];
            let gap = (lo - x).max(x - hi).max(0.0);
            if gap <= reach {
                let at = (SIDE as i64 + i) as usize;
                gaps[at] = gap * gap;
                first = first.min(at);
                last = last.max(at);
            }
        }
        BoundedAxis {
            center: center as usize,
            first,
            last,
            gaps,
        }
    }

    /// [`CellGrid::for_each_run`] for a domain without periodic axes: one run per row of
    /// cells along axis 0, its ends found by counting the end cells within reach rather
    /// than walking the row cell by cell, which would be a large share of a fill.
    #[inline(always)]
    fn for_each_bounded_run(&self, q: &Vector<R, D>, radius: R, mut run: impl FnMut(usize, usize)) {
        let reach = radius.to_f64() + self.slack;
        let reach2 = reach * reach;
        let x_axis = self.bounded_axis(q[0].to_f64(), 0, reach);
        if x_axis.is_empty() {
            return;
        }
        // Axes 1 and 2, or a single row at offset 0 where the grid has fewer axes.
        let single = BoundedAxis {
            center: 0,
            first: SIDE,
            last: SIDE,
            gaps: [0.0; 2 * SIDE + 1],
        };
        let y_axis = if D > 1 {
            self.bounded_axis(q[1].to_f64(), 1, reach)
        } else {
            single
        };
        let z_axis = if D > 2 {
            self.bounded_axis(q[2].to_f64(), 2, reach)
        } else {
            single
        };
        if y_axis.is_empty() || z_axis.is_empty() {
            return;
        }
        let y_stride = self.dims[0];
        let z_stride = if D > 2 {
            self.dims[0] * self.dims[1]
        } else {
            0
        };
        for iz in z_axis.first..=z_axis.last {
            let z_offset = z_axis.offset(iz, z_stride) + x_axis.center;
            for iy in y_axis.first..=y_axis.last {
                let gap2 = y_axis.gaps[iy] + z_axis.gaps[iz];
                if gap2 + x_axis.gaps[SIDE] > reach2 {
                    continue;
                }
                let (below, above) = x_axis.reach_within(gap2, reach2);
                let base = z_offset + y_axis.offset(iy, y_stride);
                run(
                    self.cell_start[base - below] as usize,
                    self.cell_start[base + above + 1] as usize,
                );
            }
        }
    }

    /// [`CellGrid::for_each_run`], through [`CellGrid::for_each_bounded_run`] where no axis
    /// is periodic.
    #[inline(always)]
    fn runs<const PERIODIC: bool>(
        &self,
        q: &Vector<R, D>,
        radius: R,
        run: impl FnMut(usize, usize),
    ) {
        if PERIODIC {
            self.for_each_run(q, radius, run);
        } else {
            self.for_each_bounded_run(q, radius, run);
        }
    }

    /// Calls `run(start, end)` for every run of sorted slots a query at `q` must test,
    /// in ascending slot order: rows along axis 0 in ascending linear order, skipping rows
    /// and end cells whose nearest face is beyond the radius. Walks each row cell by cell,
    /// which periodic axes need (a row may wrap into two runs); [`CellGrid::runs`] takes
    /// [`CellGrid::for_each_bounded_run`] where no axis is periodic.
    #[inline(always)]
    fn for_each_run(&self, q: &Vector<R, D>, radius: R, mut run: impl FnMut(usize, usize)) {
        let qf: [f64; D] = std::array::from_fn(|k| q[k].to_f64());
        let reach = radius.to_f64() + self.slack;
        let reach2 = reach * reach;
        let mut around = [AxisCells::EMPTY; D];
        for k in 0..D {
            self.axis_cells(qf[k], k, reach, &mut around[k]);
            if around[k].len == 0 {
                return;
            }
        }
        // An odometer over axes 1..D, axis 1 fastest, so rows come in ascending order.
        let mut digit = [0usize; D];
        loop {
            let mut base = 0usize;
            let mut stride = self.dims[0];
            let mut gap2 = 0.0;
            for k in 1..D {
                let (cell, g2) = around[k].cells[digit[k]];
                base += cell * stride;
                gap2 += g2;
                stride *= self.dims[k];
            }
            if gap2 <= reach2 {
                let mut open: Option<(usize, usize)> = None;
                for &(cell, g2) in &around[0].cells[..around[0].len] {
                    if gap2 + g2 > reach2 {
                        continue;
                    }
                    open = match open {
                        Some((first, last)) if last + 1 == cell => Some((first, cell)),
                        Some((first, last)) => {
                            run(
                                self.cell_start[base + first] as usize,
                                self.cell_start[base + last + 1] as usize,
                            );
                            Some((cell, cell))
                        }
                        None => Some((cell, cell)),
                    };
                }
                if let Some((first, last)) = open {
                    run(
                        self.cell_start[base + first] as usize,
                        self.cell_start[base + last + 1] as usize,
                    );
                }
            }
            let mut k = 1;
            loop {
                if k == D {
                    return;
                }
                digit[k] += 1;
                if digit[k] < around[k].len {
                    break;
                }
                digit[k] = 0;
                k += 1;
            }
        }
    }

    /// The squared separation of `q` from the point in `slot`, with the arithmetic of
    /// `is_neighbor(domain.separation(q, x))` (component by component, summed left to
    /// right); without periodic axes the minimum image is the plain difference.
    #[inline(always)]
    fn squared_distance<const PERIODIC: bool>(&self, q: &Vector<R, D>, slot: usize) -> R {
        let component = |k: usize| {
            if PERIODIC {
                self.domain
                    .separation_component(k, q[k], self.coords[k][slot])
            } else {
                q[k] - self.coords[k][slot]
            }
        };
        let d0 = component(0);
        let mut s = d0 * d0;
        for k in 1..D {
            let d = component(k);
            s += d * d;
        }
        s
    }

    #[inline(always)]
    fn visit_runs<const PERIODIC: bool>(
        &self,
        q: &Vector<R, D>,
        radius: R,
        mut visit: impl FnMut(u32),
    ) {
        let r2 = radius * radius;
        self.runs::<PERIODIC>(q, radius, |start, end| {
            for slot in start..end {
                if self.squared_distance::<PERIODIC>(q, slot) <= r2 {
                    visit(self.sorted[slot]);
                }
            }
        });
    }

    /// Tests the candidates of `start..end`, writing every one at `out[w]` and advancing
    /// `w` only past the accepted ones: no branch on the (unpredictable) outcome of the
    /// test. The squared distance is `squared_distance`'s arithmetic, inlined. `out` must
    /// have room for `end - start` entries from `w`.
    #[inline(always)]
    fn compress_run<const PERIODIC: bool>(
        &self,
        q: &Vector<R, D>,
        r2: R,
        (start, end): (usize, usize),
        out: &mut [u32],
        mut w: usize,
    ) -> usize {
        let ids = &self.sorted[start..end];
        let cs: [&[R]; D] = std::array::from_fn(|k| &self.coords[k][start..end]);
        for (i, &id) in ids.iter().enumerate() {
            let component = |k: usize| {
                if PERIODIC {
                    self.domain.separation_component(k, q[k], cs[k][i])
                } else {
                    q[k] - cs[k][i]
                }
            };
            let d0 = component(0);
            let mut dist2 = d0 * d0;
            for k in 1..D {
                let d = component(k);
                dist2 += d * d;
            }
            out[w] = id;
            w += usize::from(dist2 <= r2);
        }
        w
    }

    /// Collects the query's runs, makes room in `out` for all their candidates from `start`
    /// at once (growing it only if it is too short), then tests them. On a CPU with
    /// AVX-512, `f64` points in 3D without periodic axes are tested eight at a time, the
    /// whole query compiled for AVX-512 ([`F64x8Test`], the same bits as
    /// [`CellGrid::compress_run`]). Returns the end of the accepted entries.
    #[inline(always)]
    fn write_runs<const PERIODIC: bool>(
        &self,
        q: &Vector<R, D>,
        radius: R,
        out: &mut Vec<u32>,
        start: usize,
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if let (false, Some(simd)) = (PERIODIC, self.v4) {
            let f64_3d = (&self.coords as &dyn std::any::Any).downcast_ref::<[Vec<f64>; 3]>();
            if let Some(coords) = f64_3d {
                let test = F64x8Test {
                    simd,
                    coords,
                    sorted: &self.sorted,
                    q: std::array::from_fn(|k| q[k].to_f64()),
                    r2: (radius * radius).to_f64(),
                };
                return simd.vectorize(VectorQuery {
                    grid: self,
                    q,
                    radius,
                    out,
                    start,
                    test,
                });
            }
        }
        let test = ScalarTest::<R, D, PERIODIC> {
            grid: self,
            q,
            r2: radius * radius,
        };
        self.collect_and_test::<PERIODIC>(q, radius, out, start, &test)
    }

    /// [`CellGrid::write_runs`] with the candidate test `test`; a query with more runs
    /// than fit the small run buffer (only with 3 or 4 cells per radius) makes room run by
    /// run.
    #[inline(always)]
    fn collect_and_test<const PERIODIC: bool>(
        &self,
        q: &Vector<R, D>,
        radius: R,
        out: &mut Vec<u32>,
        start: usize,
        test: &impl CandidateTest,
    ) -> usize {
        // 25 rows at most with 2 cells per radius in 3D, one run each (two where a
        // periodic axis wraps); more take the second path below. Kept small, in `u32`
        // (slots are counted in `u32`), because the buffer is zeroed per query.
        const MAX_RUNS: usize = 32;
        let slack = test.slack();
        let mut runs = [(0u32, 0u32); MAX_RUNS];
        let mut num_runs = 0usize;
        let mut candidates = 0usize;
        self.runs::<PERIODIC>(q, radius, |first, end| {
            if num_runs < MAX_RUNS {
                runs[num_runs] = (first as u32, end as u32);
            }
            num_runs += 1;
            candidates += end - first;
        });
        let mut w = start;
        if num_runs <= MAX_RUNS {
            if out.len() < start + candidates + slack {
                out.resize(start + candidates + slack, 0);
            }
            for &(first, end) in &runs[..num_runs] {
                w = test.test(out, w, (first as usize, end as usize));
            }
        } else {
            self.runs::<PERIODIC>(q, radius, |first, end| {
                if out.len() < w + (end - first) + slack {
                    out.resize(w + (end - first) + slack, 0);
                }
                w = test.test(out, w, (first, end));
            });
        }
        w
    }
}

/// A candidate test over one run of sorted slots: writes the accepted point indices to
/// `out` from `w` and returns the new end. Structs rather than closures, so that the test
/// inlines into a function compiled for AVX-512 together with its intrinsics.
trait CandidateTest {
    /// How many entries past the accepted ones the test may write (`out` has room).
    fn slack(&self) -> usize;

    fn test(&self, out: &mut [u32], w: usize, run: (usize, usize)) -> usize;
}

/// [`CellGrid::compress_run`] as a [`CandidateTest`].
struct ScalarTest<'a, R: Real, const D: usize, const PERIODIC: bool> {
    grid: &'a CellGrid<R, D>,
    q: &'a Vector<R, D>,
    r2: R,
}

impl<R: Real, const D: usize, const PERIODIC: bool> CandidateTest
    for ScalarTest<'_, R, D, PERIODIC>
{
    #[inline(always)]
    fn slack(&self) -> usize {
        0
    }

    #[inline(always)]
    fn test(&self, out: &mut [u32], w: usize, run: (usize, usize)) -> usize {
        self.grid
            .compress_run::<PERIODIC>(self.q, self.r2, run, out, w)
    }
}

/// One query of [`CellGrid::write_runs`] with [`F64x8Test`], run by `V4::vectorize`.
#[cfg(target_arch = "x86_64")]
struct VectorQuery<'a, R: Real, const D: usize> {
    grid: &'a CellGrid<R, D>,
    q: &'a Vector<R, D>,
    radius: R,
    out: &'a mut Vec<u32>,
    start: usize,
    test: F64x8Test<'a>,
}

#[cfg(target_arch = "x86_64")]
impl<R: Real, const D: usize> pulp::NullaryFnOnce for VectorQuery<'_, R, D> {
    type Output = usize;

    #[inline(always)]
    fn call(self) -> usize {
        self.grid
            .collect_and_test::<false>(self.q, self.radius, self.out, self.start, &self.test)
    }
}

/// [`CellGrid::compress_run`] for `f64` points in 3D without periodic axes, eight
/// candidates per AVX-512 vector: the squared distance with the same operations in the
/// same order (`d0 d0 + d1 d1`, then `+ d2 d2`; no fused multiply-add), compared with `r2`,
/// and the accepted indices packed to `out[w..]` by a compress instruction. A run's last
/// vector reads into the next cells or the padding (masked off) and writes up to 8
/// entries past the accepted ones.
#[cfg(target_arch = "x86_64")]
struct F64x8Test<'a> {
    simd: pulp::x86::V4,
    coords: &'a [Vec<f64>; 3],
    sorted: &'a [u32],
    q: [f64; 3],
    r2: f64,
}

#[cfg(target_arch = "x86_64")]
impl CandidateTest for F64x8Test<'_> {
    #[inline(always)]
    fn slack(&self) -> usize {
        LANES
    }

    #[inline(always)]
    fn test(&self, out: &mut [u32], mut w: usize, (start, end): (usize, usize)) -> usize {
        use std::arch::x86_64::{__m256i, __m512d, _CMP_LE_OQ};
        let f = self.simd.avx512f;
        let qv = self.q.map(|x| f._mm512_set1_pd(x));
        let r2v = f._mm512_set1_pd(self.r2);
        let mut i = start;
        while i < end {
            let load = |k: usize| -> __m512d {
                let lanes: [f64; LANES] = self.coords[k][i..i + LANES].try_into().expect("padded");
                pulp::cast(lanes)
            };
            let d0 = f._mm512_sub_pd(qv[0], load(0));
            let d1 = f._mm512_sub_pd(qv[1], load(1));
            let d2 = f._mm512_sub_pd(qv[2], load(2));
            let dist2 = f._mm512_add_pd(
                f._mm512_add_pd(f._mm512_mul_pd(d0, d0), f._mm512_mul_pd(d1, d1)),
                f._mm512_mul_pd(d2, d2),
            );
            let valid = (u32::MAX >> (32 - (end - i).min(LANES))) as u8;
            let hit = f._mm512_mask_cmp_pd_mask::<_CMP_LE_OQ>(valid, dist2, r2v);
            let ids: [u32; LANES] = self.sorted[i..i + LANES].try_into().expect("padded");
            let packed: [u32; LANES] =
                pulp::cast(f._mm256_maskz_compress_epi32(hit, pulp::cast::<_, __m256i>(ids)));
            out[w..w + LANES].copy_from_slice(&packed);
            w += hit.count_ones() as usize;
            i += LANES;
        }
        w
    }
}

impl<R: Real, const D: usize> NeighborSearch<R, D> for CellGrid<R, D> {
    fn build(&mut self, points: &[Vector<R, D>], radius: R) -> Result<(), Error> {
        self.radius = None;
        self.in_cell_order = false;
        self.sorted.clear();
        for c in &mut self.coords {
            c.clear();
        }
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
        // Taken out and put back so the parallel fill can read the layout from `self`
        // while writing into the kept allocation.
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.resize(points.len(), 0);
        let this = &*self;
        cell_of
            .par_iter_mut()
            .zip(points.par_iter())
            .with_min_len(ELEMENTS_PER_TASK)
            .for_each(|(cell, x)| {
                let mut linear = 0usize;
                for k in (0..D).rev() {
                    let c = this
                        .cell_coord(x[k].to_f64(), k)
                        .clamp(0, this.dims[k] as i64 - 1);
                    linear = linear * this.dims[k] + c as usize;
                }
                *cell = linear as u32;
            });
        self.cell_of = cell_of;
        let num_cells: usize = self.dims.iter().product();
        self.cell_start.resize(num_cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..num_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        let mut cursor = std::mem::take(&mut self.cursor);
        cursor.clear();
        cursor.extend_from_slice(&self.cell_start);
        self.sorted.resize(points.len() + LANES, 0);
        for c in &mut self.coords {
            c.resize(points.len() + LANES, R::zero());
        }
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = cursor[c as usize] as usize;
            cursor[c as usize] += 1;
            self.sorted[slot] = i as u32;
            for (axis, coords) in self.coords.iter_mut().enumerate() {
                coords[slot] = points[i][axis];
            }
        }
        self.cursor = cursor;
        self.in_cell_order = self.sorted[..points.len()]
            .iter()
            .enumerate()
            .all(|(s, &i)| s == i as usize);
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
        self.cell_of.len()
    }

    fn visits_in_ascending_order(&self) -> bool {
        self.in_cell_order
    }

    fn locality_order(&self) -> Result<Option<Permutation>, Error> {
        if self.in_cell_order {
            Ok(None)
        } else {
            self.cell_order_permutation().map(Some)
        }
    }

    #[inline]
    fn for_each_within_radius<F: FnMut(u32)>(&self, q: &Vector<R, D>, radius: R, visit: F) {
        if self.cell_of.is_empty() {
            return;
        }
        if self.domain.has_periodic_axis() {
            self.visit_runs::<true>(q, radius, visit);
        } else {
            self.visit_runs::<false>(q, radius, visit);
        }
    }

    #[inline]
    fn append_within_radius(&self, q: &Vector<R, D>, radius: R, out: &mut Vec<u32>) {
        let end = self.write_within_radius(q, radius, out, out.len());
        out.truncate(end);
    }

    #[inline]
    fn write_within_radius(
        &self,
        q: &Vector<R, D>,
        radius: R,
        out: &mut Vec<u32>,
        start: usize,
    ) -> usize {
        if self.cell_of.is_empty() {
            start
        } else if self.domain.has_periodic_axis() {
            self.write_runs::<true>(q, radius, out, start)
        } else {
            self.write_runs::<false>(q, radius, out, start)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{ceil_to_i64, floor_to_i64};

    #[test]
    fn floor_and_ceil_are_libms() {
        let mut values = vec![
            0.0, -0.0, 1e-300, -1e-300, 2.5, -2.5, 3.0, -3.0, 1e19, -1e19,
        ];
        values.extend((-2000..=2000).map(|k| k as f64 * 0.37 + 0.001));
        values.extend([
            f64::MAX,
            f64::MIN,
            (1u64 << 53) as f64 + 2.0,
            -((1u64 << 53) as f64),
        ]);
        for t in values {
            assert_eq!(floor_to_i64(t), t.floor() as i64, "floor of {t}");
            assert_eq!(ceil_to_i64(t), t.ceil() as i64, "ceil of {t}");
        }
    }
}
