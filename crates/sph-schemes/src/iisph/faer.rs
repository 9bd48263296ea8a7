//! The faer path of IISPH ([`crate::IisphSolver::Bicgstab`]): the pressure-gradient
//! matrix and the wall term assembled as sparse row matrices, the system `M = dt^2 G^T W (G + E)` applied
//! without forming it, BiCGSTAB inside a primal-dual active set for the clamp, inside
//! proximal-point steps; the equations are in `ihmsen2014.rs`. Built with the
//! crate's `faer` feature.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::{temp_mat_scratch, temp_mat_zeroed};
use faer::mat::AsMatMut;
use faer::matrix_free::bicgstab::{BicgParams, bicgstab, bicgstab_scratch};
use faer::matrix_free::{InitialGuessStatus, LinOp};
use faer::reborrow::ReborrowMut;
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::sparse::{SparseRowMat, SymbolicSparseRowMat};
use faer::{Accum, Col, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;
use sph_core::operators::{Interactions, Partner};
use sph_core::parallel::PARTICLES_PER_TASK;
use sph_core::{Kernel, Real};

use super::buffers::IisphBuffers;
use crate::projection::{
    DensityErrorMeasure, DensityErrors, PressureTolerance, SolveReport, WallPressure,
    density_change, fill_predicted_density, fill_pressure_acceleration, partner_mass,
};

/// The wall term `E = B C` of the pressure gradient: `B` (`D N x N_b`) the walls' gradient
/// weights `Psi_b / rho0^2 grad W_ib`, `C^T` (`N x N_b`) the extrapolation weights
/// `W_bf / sum_f W_bf` of the wall pressures.
#[derive(Debug)]
struct WallTerm {
    b: SparseRowMat<usize, f64>,
    c_transpose: SparseRowMat<usize, f64>,
}

/// `M + eps diag(M)` with `M = dt^2 G^T diag(w) (G + E)`, restricted to the free
/// particles, as a faer operator.
#[derive(Debug)]
struct ReducedSystem<'a> {
    g: &'a SparseRowMat<usize, f64>,
    wall: &'a WallTerm,
    /// `m_i`, one per row of `G` (repeated over the `D` components).
    w: &'a [f64],
    free: &'a [bool],
    dt2: f64,
    /// `M_ii`.
    diag: &'a [f64],
    /// `eps`, the weight of the proximal term (0 for `M` itself).
    proximal: f64,
}

impl ReducedSystem<'_> {
    /// The temporaries of [`ReducedSystem::apply_to`]: the masked right-hand side, `G p`
    /// and the wall pressures, each `ncols` wide.
    fn scratch(&self, ncols: usize) -> StackReq {
        StackReq::all_of(&[
            temp_mat_scratch::<f64>(self.free.len(), ncols),
            temp_mat_scratch::<f64>(self.g.nrows(), ncols),
            temp_mat_scratch::<f64>(self.wall.b.ncols(), ncols),
        ])
    }

    /// `out = M rhs`, the temporaries taken from `stack` (no allocation per iteration).
    fn apply_to(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, stack: &mut MemStack) {
        let n = self.free.len();
        let (mut masked, stack) = temp_mat_zeroed::<f64, _, _>(n, rhs.ncols(), stack);
        let mut masked = masked.as_mat_mut();
        for c in 0..rhs.ncols() {
            for i in 0..n {
                if self.free[i] {
                    masked[(i, c)] = rhs[(i, c)];
                }
            }
        }
        let (mut t, stack) = temp_mat_zeroed::<f64, _, _>(self.g.nrows(), rhs.ncols(), stack);
        let mut t = t.as_mat_mut();
        sparse_dense_matmul(
            t.rb_mut(),
            Accum::Replace,
            self.g.as_ref(),
            masked.as_ref(),
            1.0,
            Par::Seq,
        );
        let wall = self.wall;
        let (mut p_wall, _) = temp_mat_zeroed::<f64, _, _>(wall.b.ncols(), rhs.ncols(), stack);
        let mut p_wall = p_wall.as_mat_mut();
        sparse_dense_matmul(
            p_wall.rb_mut(),
            Accum::Replace,
            wall.c_transpose.as_ref().transpose(),
            masked.as_ref(),
            1.0,
            Par::Seq,
        );
        sparse_dense_matmul(
            t.rb_mut(),
            Accum::Add,
            wall.b.as_ref(),
            p_wall.as_ref(),
            1.0,
            Par::Seq,
        );
        for c in 0..rhs.ncols() {
            for (k, w) in self.w.iter().enumerate() {
                t[(k, c)] *= w;
            }
        }
        sparse_dense_matmul(
            out.rb_mut(),
            Accum::Replace,
            self.g.as_ref().transpose(),
            t.as_ref(),
            self.dt2,
            Par::Seq,
        );
        for c in 0..rhs.ncols() {
            for i in 0..n {
                if self.free[i] {
                    out[(i, c)] += self.proximal * self.diag[i] * masked[(i, c)];
                } else {
                    out[(i, c)] = 0.0;
                }
            }
        }
    }
}

impl LinOp<f64> for ReducedSystem<'_> {
    fn apply_scratch(&self, rhs_ncols: usize, _par: Par) -> StackReq {
        self.scratch(rhs_ncols)
    }
    fn nrows(&self) -> usize {
        self.free.len()
    }
    fn ncols(&self) -> usize {
        self.free.len()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, stack: &mut MemStack) {
        self.apply_to(out, rhs, stack);
    }
    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        _par: Par,
        stack: &mut MemStack,
    ) {
        // Real: the conjugate is the operator itself.
        self.apply_to(out, rhs, stack);
    }
}

/// Particle `i`'s rows of `G`: its columns (neighbours and itself, ascending), the `D`
/// components of each entry, and its rows of `B`.
struct RowBlock<const D: usize> {
    cols: Vec<usize>,
    vals: Vec<[f64; D]>,
    /// The contributors and their `Psi_b / rho0^2 grad W_ib`.
    wall_cols: Vec<usize>,
    wall_vals: Vec<[f64; D]>,
}

/// Assembles `G` (row `D i + k`, component `k` of particle `i`'s pressure gradient) in
/// `f64`: each row holds particle `i`'s fluid neighbours and `i` itself, in column order.
fn assemble_gradient<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    rho: &[R],
    extrapolation: &WallPressure<R>,
) -> (SparseRowMat<usize, f64>, WallTerm) {
    let n = it.len();
    let rho0 = it.eos.rho0();
    // One block of rows per particle, built in parallel, joined in particle order.
    let blocks: Vec<RowBlock<D>> = (0..n)
        .into_par_iter()
        .with_min_len(PARTICLES_PER_TASK)
        .map(|i| {
            let inv_rho2_i = 1.0 / (rho[i].to_f64() * rho[i].to_f64());
            let mut cols = Vec::new();
            let mut vals: Vec<[f64; D]> = Vec::new();
            let mut diag = [0.0; D];
            let (mut wall_cols, mut wall_vals) = (Vec::new(), Vec::new());
            let inv_rho0_2 = 1.0 / (rho0.to_f64() * rho0.to_f64());
            it.for_each_pair(i, |pair| {
                let g = pair.grad_w.map(|c| c.to_f64());
                let psi = partner_mass(pair, rho0).to_f64();
                for k in 0..D {
                    diag[k] += psi * inv_rho2_i * g[k];
                }
                if let Partner::Boundary(b) = pair.partner {
                    wall_cols.push(b as usize);
                    wall_vals.push(std::array::from_fn(|k| psi * inv_rho0_2 * g[k]));
                }
                if let Partner::Fluid(j) = pair.partner {
                    let j = j as usize;
                    let c = pair.mass.to_f64() / (rho[j].to_f64() * rho[j].to_f64());
                    cols.push(j);
                    vals.push(std::array::from_fn(|k| c * g[k]));
                }
            });
            // Neighbour rows are sorted; a periodic image may repeat a column, which faer
            // sums, so only the diagonal needs placing.
            let at = cols.partition_point(|&j| j < i);
            cols.insert(at, i);
            vals.insert(at, diag);
            RowBlock {
                cols,
                vals,
                wall_cols,
                wall_vals,
            }
        })
        .collect();
    let nnz: usize = blocks.iter().map(|b| b.cols.len()).sum::<usize>() * D;
    let mut row_ptr = Vec::with_capacity(n * D + 1);
    let mut col_idx = Vec::with_capacity(nnz);
    let mut values = Vec::with_capacity(nnz);
    row_ptr.push(0);
    for block in &blocks {
        for k in 0..D {
            col_idx.extend_from_slice(&block.cols);
            values.extend(block.vals.iter().map(|v| v[k]));
            row_ptr.push(col_idx.len());
        }
    }
    let symbolic = SymbolicSparseRowMat::new_checked(n * D, n, row_ptr, None, col_idx);
    let g = SparseRowMat::new(symbolic, values);
    // Wall columns are not sorted in a row; faer wants them sorted, so each row's pairs
    // are sorted (and repeats, from periodic images, summed by faer).
    let n_wall = it.boundary.len();
    let (mut row_ptr, mut col_idx, mut values) = (vec![0], Vec::new(), Vec::new());
    for block in &blocks {
        let mut order: Vec<usize> = (0..block.wall_cols.len()).collect();
        order.sort_by_key(|&e| block.wall_cols[e]);
        for k in 0..D {
            for &e in &order {
                col_idx.push(block.wall_cols[e]);
                values.push(block.wall_vals[e][k]);
            }
            row_ptr.push(col_idx.len());
        }
    }
    let b = SparseRowMat::new(
        SymbolicSparseRowMat::new_checked(n * D, n_wall, row_ptr, None, col_idx),
        values,
    );
    let (mut row_ptr, mut col_idx, mut values) = (vec![0], Vec::new(), Vec::new());
    for i in 0..n {
        let mut pairs: Vec<(usize, f64)> = extrapolation
            .pairs(i)
            .iter()
            .map(|&(k, w)| (k as usize, extrapolation.share(k as usize, w).to_f64()))
            .collect();
        pairs.sort_by_key(|&(k, _)| k);
        for (k, c) in pairs {
            col_idx.push(k);
            values.push(c);
        }
        row_ptr.push(col_idx.len());
    }
    let c_transpose = SparseRowMat::new(
        SymbolicSparseRowMat::new_checked(n, n_wall, row_ptr, None, col_idx),
        values,
    );
    (g, WallTerm { b, c_transpose })
}

/// Solves the step's system with BiCGSTAB (proximal weight `proximal`, see
/// [`crate::IisphSolver::Bicgstab`]), from the warm start in `b.p`.
pub(crate) fn krylov_solve<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    b: &mut IisphBuffers<R, D>,
    dt: R,
    tolerance: &PressureTolerance<R>,
    proximal: f64,
) -> SolveReport {
    let n = it.len();
    let rho0 = it.eos.rho0();
    let (g, wall) = assemble_gradient(it, &b.rho, &b.wall);
    // The walls' hydrostatic pressure is independent of p: its density change joins the
    // source term, and the system stays linear.
    let zeros = vec![R::zero(); n];
    fill_pressure_acceleration(it, &b.gradients, &zeros, &b.rho, &mut b.wall, &mut b.a_p);
    let rho_source: Vec<R> = (0..n)
        .map(|i| b.rho_adv[i] + density_change(it, &b.gradients, i, &b.a_p, rho0, dt))
        .collect();
    let w: Vec<f64> = (0..n * D)
        .map(|k| (it.fluid.m[k / D] / it.gamma(k / D)).to_f64())
        .collect();
    // sigma_i = m_i / rho_i^2; M_ii = -sigma_i a_ii; r = sigma (rho_adv - rho0).
    let sigma: Vec<f64> = (0..n)
        .map(|i| (it.fluid.m[i] / (b.rho[i] * b.rho[i])).to_f64())
        .collect();
    let diag: Vec<f64> = (0..n).map(|i| -sigma[i] * b.a_ii[i].to_f64()).collect();
    let r: Vec<f64> = (0..n)
        .map(|i| sigma[i] * (rho_source[i] - rho0).to_f64())
        .collect();
    // A residual of sigma_i rho0 eta per particle is a root-mean-square density error of
    // eta. BiCGSTAB is stopped at a tenth of that: stopped at eta itself, its
    // minimal-residual iterates leave errors that the Jacobi loop spreads more evenly,
    // and a hydrostatic tank keeps far more kinetic energy and pressure error than with
    // the tenth.
    let sigma_min = sigma.iter().fold(f64::INFINITY, |m, s| m.min(*s));
    let abs_tolerance =
        0.1 * tolerance.average.to_f64() * rho0.to_f64() * sigma_min * (n as f64).sqrt();
    // (r - M p)_i / (sigma_i rho0) = rho_pred,i / rho0 - 1.
    let error_scale: Vec<f64> = sigma.iter().map(|s| 1.0 / (s * rho0.to_f64())).collect();
    let problem = ClampedSystem {
        g: &g,
        wall: &wall,
        w: &w,
        diag: &diag,
        r: &r,
        dt2: (dt * dt).to_f64(),
        abs_tolerance,
        max_iterations: tolerance.max_iterations,
        proximal,
        error_scale: &error_scale,
        average_error: tolerance.average.to_f64(),
        measure: tolerance.measure,
    };
    let mut p: Vec<f64> = b.p.iter().map(|p| p.to_f64()).collect();
    let mut report = problem.solve(&mut p);
    for (bp, p) in b.p.iter_mut().zip(&p) {
        *bp = R::of(*p);
    }
    fill_pressure_acceleration(it, &b.gradients, &b.p, &b.rho, &mut b.wall, &mut b.a_p);
    fill_predicted_density(it, &b.gradients, &b.rho_adv, &b.a_p, dt, &mut b.rho_pred);
    report.errors = DensityErrors::measure_with(tolerance.measure, &b.rho_pred, &b.p, rho0);
    report.converged = tolerance.met(&report.errors);
    report
}

/// The assembled system `M p = r` with the clamp `p >= 0`, in `f64`: independent of the
/// precision, dimension and kernel, so faer's BiCGSTAB is compiled once, in this crate,
/// rather than once per simulation type of every crate that uses IISPH.
struct ClampedSystem<'a> {
    g: &'a SparseRowMat<usize, f64>,
    wall: &'a WallTerm,
    w: &'a [f64],
    /// `M_ii`.
    diag: &'a [f64],
    r: &'a [f64],
    dt2: f64,
    /// BiCGSTAB's residual norm.
    abs_tolerance: f64,
    /// The BiCGSTAB iterations of the whole solve.
    max_iterations: u32,
    /// `eps` of the proximal steps; 0 solves `M p = r` in one pass.
    proximal: f64,
    /// `1 / (sigma_i rho0)`: turns a residual `(r - M p)_i` into `rho_pred,i / rho0 - 1`.
    error_scale: &'a [f64],
    /// `eta`: the proximal steps stop at this average density error.
    average_error: f64,
    /// How that error is measured.
    measure: DensityErrorMeasure,
}

impl ClampedSystem<'_> {
    /// Solves from the warm start `p` (overwritten with the clamped solution); the
    /// report's errors are left for the caller.
    ///
    /// With `eps > 0`, proximal-point steps (Rockafellar 1976): step `k` solves the
    /// complementarity problem of `(M + eps diag M) p_k = r + eps diag(M) p_{k-1}`, until
    /// the average density error of `p_k` on `M` itself is at most `eta`. Each step damps
    /// the error in an eigendirection of `M` with eigenvalue `lambda` (in units of
    /// `diag M`) by `eps / (eps + lambda)`: the smooth, stiff part of the pressure is
    /// solved in a step or two, the near-null checkerboard modes hardly move.
    fn solve(&self, p_out: &mut [f64]) -> SolveReport {
        let (n, diag, r) = (self.diag.len(), self.diag, self.r);
        let scale = diag.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        let mut p = Col::<f64>::from_fn(n, |i| p_out[i]);
        let mut free: Vec<bool> = (0..n).map(|i| diag[i] > scale * 1e-9).collect();
        let mut report = SolveReport::default();
        let all = vec![true; n];
        let unshifted = ReducedSystem {
            g: self.g,
            wall: self.wall,
            w: self.w,
            free: &all,
            dt2: self.dt2,
            diag,
            proximal: 0.0,
        };
        let mut buffer = MemBuffer::new(unshifted.scratch(1));
        let mut mp = Mat::<f64>::zeros(n, 1);
        loop {
            let rhs: Vec<f64> = (0..n)
                .map(|i| r[i] + self.proximal * diag[i] * p[i])
                .collect();
            self.active_set(&rhs, &mut p, &mut free, &mut report);
            if self.proximal == 0.0 || report.iterations >= self.max_iterations {
                break;
            }
            unshifted.apply_to(mp.as_mut(), p.as_mat(), MemStack::new(&mut buffer));
            let density: Vec<f64> = (0..n)
                .map(|i| 1.0 + (r[i] - mp[(i, 0)]) * self.error_scale[i])
                .collect();
            let pressure: Vec<f64> = (0..n)
                .map(|i| if free[i] { p[i].max(0.0) } else { 0.0 })
                .collect();
            if DensityErrors::measure_with(self.measure, &density, &pressure, 1.0).average
                <= self.average_error
            {
                break;
            }
        }
        for i in 0..n {
            p_out[i] = if free[i] { p[i].max(0.0) } else { 0.0 };
        }
        report
    }

    /// The complementarity problem `(M + eps diag M) p = rhs`, `p >= 0`, by BiCGSTAB
    /// (Jacobi preconditioner) inside a primal-dual active set, from `p` and the set
    /// `free`, both updated.
    fn active_set(
        &self,
        rhs: &[f64],
        p: &mut Col<f64>,
        free: &mut Vec<bool>,
        report: &mut SolveReport,
    ) {
        let (n, diag) = (self.diag.len(), self.diag);
        let scale = diag.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        let abs_tolerance = self.abs_tolerance;
        let max_rounds = 64;
        let mut readmit = true;
        let mut rounds = 0;
        let mut mp = Mat::<f64>::zeros(n, 1);
        loop {
            rounds += 1;
            report.rounds += 1;
            let system = ReducedSystem {
                g: self.g,
                wall: self.wall,
                w: self.w,
                free,
                dt2: self.dt2,
                diag,
                proximal: self.proximal,
            };
            let masked = Col::<f64>::from_fn(n, |i| if free[i] { rhs[i] } else { 0.0 });
            let precond = Col::<f64>::from_fn(n, |i| {
                if free[i] {
                    1.0 / ((1.0 + self.proximal) * diag[i])
                } else {
                    0.0
                }
            })
            .into_diagonal();
            for i in 0..n {
                if !free[i] {
                    p[i] = 0.0;
                }
            }
            let budget = self.max_iterations.saturating_sub(report.iterations).max(1);
            let params = BicgParams {
                initial_guess: InitialGuessStatus::MaybeNonZero,
                abs_tolerance,
                rel_tolerance: 0.0,
                max_iters: budget as usize,
                ..BicgParams::default()
            };
            let identity = faer::matrix_free::IdentityPrecond { dim: n };
            let mut buffer =
                MemBuffer::new(bicgstab_scratch(&precond, identity, &system, 1, Par::Seq));
            let result = bicgstab(
                p.as_mat_mut(),
                &precond,
                identity,
                &system,
                masked.as_mat(),
                params,
                |_| {},
                Par::Seq,
                MemStack::new(&mut buffer),
            );
            report.iterations += match result {
                Ok(info) => info.iter_count as u32,
                Err(_) => budget,
            };
            // w = (M + eps diag M) p - rhs over all particles: negative where a clamped
            // particle is compressed.
            let all = vec![true; n];
            let full = ReducedSystem {
                free: &all,
                ..system
            };
            full.apply_to(mp.as_mut(), p.as_mat(), MemStack::new(&mut buffer));
            // Readmission needs a compression beyond the solve's own residual per
            // particle, or round-off in the residual makes the set cycle.
            let slack = abs_tolerance / (n.max(1) as f64).sqrt();
            let next: Vec<bool> = (0..n)
                .map(|i| {
                    let admissible = diag[i] > scale * 1e-9;
                    admissible
                        && if free[i] {
                            p[i] > 0.0
                        } else {
                            readmit && mp[(i, 0)] - rhs[i] < -slack
                        }
                })
                .collect();
            let settled = next == *free;
            // Readmitting as well as dropping can cycle; after a few rounds the set only
            // shrinks, which terminates.
            readmit = rounds < 16;
            *free = next;
            if settled || rounds >= max_rounds || report.iterations >= self.max_iterations {
                break;
            }
        }
        for i in 0..n {
            if !free[i] {
                p[i] = 0.0;
            }
        }
    }
}
