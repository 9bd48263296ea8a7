//! The kernel property suite.

use std::cell::RefCell;

use proptest::prelude::*;
use sph_core::lane::{Lane, WithLanes, on_every_lanes};
use sph_core::{Real, Vector, unit_ball_volume};
use sph_kernels::{Kernel, lattice_sums};

use crate::{PropertyFailure, run_property};

/// Tolerances and sample counts of [`check_kernel`].
///
/// The lattice tolerances depend on the kernel (a kernel with a small support in units of
/// `dx` is less consistent at `h/dx = 1`): pass the bound you claim for yours. The other
/// tolerances depend only on the precision; [`KernelCheckConfig::for_precision`] sets them.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelCheckConfig {
    /// Proptest cases per property.
    pub cases: u32,
    /// Bound on `|integral of W - 1|` (Gauss-Legendre quadrature over the support).
    pub integral_tolerance: f64,
    /// Bound on `|dW/dr - central difference|`, relative to `max |dW/dr|`.
    pub derivative_tolerance: f64,
    /// Finite-difference step in units of `h`.
    pub derivative_step: f64,
    /// Allowed increase of `W` with `r` (rounding), relative to `W(0)`.
    pub monotonicity_slack: f64,
    /// Bound on `|sum_j V_j W_ij - 1|` on a lattice, anywhere in a cell, `h/dx` in range.
    pub shepard_tolerance: f64,
    /// Bound on `|h sum_j V_j grad W_ij|` anywhere in a cell.
    pub gradient_tolerance: f64,
    /// Bound on `|h sum_j V_j grad W_ij|` at a lattice node, where it cancels pairwise.
    pub node_gradient_tolerance: f64,
    /// The range of `h/dx` sampled on the lattice.
    pub h_over_dx: (f64, f64),
}

impl KernelCheckConfig {
    /// Measure-only: the precision's exact-property bounds of [`Self::for_precision`],
    /// without bounds on the lattice sums, whose maxima the report gives. For a new kernel
    /// whose lattice consistency is yet to be stated.
    pub fn measure_only<R: Real>() -> Self {
        Self::for_precision::<R>(f64::INFINITY, f64::INFINITY)
    }

    /// Precision-dependent defaults with the kernel's lattice tolerances.
    ///
    /// `f64`: integral 1e-10, derivative 1e-6 (step 1e-4 h), node gradient 1e-12.
    /// `f32`: integral 2e-5, derivative 2e-3 (step 1e-2 h), node gradient 1e-4.
    pub fn for_precision<R: Real>(shepard_tolerance: f64, gradient_tolerance: f64) -> Self {
        let single = R::EPSILON.to_f64() > 1e-10;
        KernelCheckConfig {
            cases: 128,
            integral_tolerance: if single { 2e-5 } else { 1e-10 },
            derivative_tolerance: if single { 2e-3 } else { 1e-6 },
            derivative_step: if single { 1e-2 } else { 1e-4 },
            monotonicity_slack: 8.0 * R::EPSILON.to_f64(),
            shepard_tolerance,
            gradient_tolerance,
            node_gradient_tolerance: if single { 1e-4 } else { 1e-12 },
            h_over_dx: (1.0, 2.0),
        }
    }

    /// The same with another number of cases per property.
    pub fn with_cases(mut self, cases: u32) -> Self {
        self.cases = cases;
        self
    }
}

/// What [`check_kernel`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelReport {
    /// The kernel's name.
    pub name: &'static str,
    /// The dimension.
    pub dim: usize,
    /// The largest `|integral of W - 1|` over the sampled `h`.
    pub integral_error: f64,
    /// The largest relative derivative discrepancy seen.
    pub derivative_error: f64,
    /// The largest Shepard error seen on the lattice, and the `h/dx` where it was.
    pub shepard_error: (f64, f64),
    /// The largest gradient-sum error seen inside a cell, and the `h/dx` where it was.
    pub gradient_error: (f64, f64),
    /// The largest gradient-sum error seen at a lattice node.
    pub node_gradient_error: f64,
}

impl std::fmt::Display for KernelReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {}D: |int W - 1| = {:.1e}, dW/dr vs FD = {:.1e}, \
             max |Shepard - 1| = {:.2e} (h/dx {:.3}), max |h sum V grad W| = {:.2e} (h/dx {:.3}), \
             at nodes {:.1e}",
            self.name,
            self.dim,
            self.integral_error,
            self.derivative_error,
            self.shepard_error.0,
            self.shepard_error.1,
            self.gradient_error.0,
            self.gradient_error.1,
            self.node_gradient_error
        )
    }
}

/// Four-point Gauss-Legendre nodes and weights on [-1, 1].
const GAUSS_4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// `integral of W dV` over the ball of radius `SUPPORT h`, as a radial integral
/// `D V_D r^(D-1) W(r)` by composite Gauss-Legendre with panel edges at whole multiples
/// of `h/64`, so the spline breakpoints at `q = 1, 2` fall on panel edges.
fn kernel_integral<R: Real, K: Kernel<R, D>, const D: usize>(kernel: K, h: f64) -> f64 {
    let panels = (K::SUPPORT * 64.0).round() as usize;
    let width = h / 64.0;
    let shell = D as f64 * unit_ball_volume::<D>();
    let mut total = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * width;
        for (x, w) in GAUSS_4 {
            let r = mid + 0.5 * width * x;
            let wr = kernel.w(R::of(r), R::of(h)).to_f64();
            total += 0.5 * width * w * shell * r.powi(D as i32 - 1) * wr;
        }
    }
    total
}

fn unit_vector<const D: usize>(angles: &[f64]) -> [f64; D] {
    match D {
        1 => std::array::from_fn(|_| if angles[0] < 0.0 { -1.0 } else { 1.0 }),
        2 => {
            let a = angles[0] * std::f64::consts::PI;
            let v = [a.cos(), a.sin()];
            std::array::from_fn(|k| v[k])
        }
        _ => {
            let (a, z) = (angles[0] * std::f64::consts::PI, angles[1]);
            let s = (1.0 - z * z).sqrt();
            let v = [s * a.cos(), s * a.sin(), z];
            std::array::from_fn(|k| v[k])
        }
    }
}

/// Runs the kernel property suite on `kernel` in `D` dimensions and precision `R`.
///
/// Properties, each over `config.cases` proptest cases with `h` in [0.01, 10]:
/// `normalisation` (quadrature of `W` over its support is 1), `non-negative`,
/// `compact support` (`W = dW/dr = 0` for `r >= SUPPORT h`), `non-increasing`,
/// `derivative` (`dW/dr` against a central difference of `W`), `gradient`
/// (antisymmetric to the bit, along `r_ij`, magnitude `|dW/dr|`), `gradient factor`
/// (`df_dq_over_q` is `df_dq / q` to 16 ulp), `lanes`
/// (`w_and_grad_lanes` has the bits of `w_and_grad`, `w_lanes` those of `w`, on every
/// instruction set), `Shepard sum`,
/// `lattice gradient sum` and `node gradient sum` on regular lattices.
pub fn check_kernel<R: Real, K: Kernel<R, D>, const D: usize>(
    kernel: K,
    config: &KernelCheckConfig,
) -> Result<KernelReport, PropertyFailure> {
    let name = K::NAME;
    let support = K::SUPPORT;
    let report = RefCell::new(KernelReport {
        name,
        dim: D,
        integral_error: 0.0,
        derivative_error: 0.0,
        shepard_error: (0.0, 0.0),
        gradient_error: (0.0, 0.0),
        node_gradient_error: 0.0,
    });
    let h_range = 0.01_f64..10.0;

    run_property(
        name,
        "normalisation",
        config.cases.min(32),
        h_range.clone(),
        |h| {
            let err = (kernel_integral::<R, K, D>(kernel, h) - 1.0).abs();
            let mut rep = report.borrow_mut();
            rep.integral_error = rep.integral_error.max(err);
            prop_assert!(
                err <= config.integral_tolerance,
                "|integral W - 1| = {err:.3e} > {:.1e} at h = {h}",
                config.integral_tolerance
            );
            Ok(())
        },
    )?;

    run_property(
        name,
        "non-negative",
        config.cases,
        (h_range.clone(), 0.0..1.5 * support),
        |(h, q)| {
            let w = kernel.w(R::of(q * h), R::of(h));
            prop_assert!(w >= R::zero(), "W({q} h) = {w} < 0");
            Ok(())
        },
    )?;

    run_property(
        name,
        "compact support",
        config.cases,
        (h_range.clone(), support..3.0 * support),
        |(h, q)| {
            let (h, r) = (R::of(h), R::of(h) * R::of(q));
            for r in [r, R::of(support) * h] {
                let (w, dw) = (kernel.w(r, h), kernel.dw_dr(r, h));
                prop_assert!(
                    w == R::zero() && dw == R::zero(),
                    "W = {w}, dW/dr = {dw} at r/h = {}, not 0",
                    (r / h).to_f64()
                );
            }
            Ok(())
        },
    )?;

    run_property(
        name,
        "non-increasing",
        config.cases,
        (h_range.clone(), 0.0..1.2 * support, 0.0..1.2 * support),
        |(h, a, b)| {
            let (q1, q2) = if a <= b { (a, b) } else { (b, a) };
            let hr = R::of(h);
            let w0 = kernel.w(R::zero(), hr).to_f64();
            let w1 = kernel.w(R::of(q1 * h), hr).to_f64();
            let w2 = kernel.w(R::of(q2 * h), hr).to_f64();
            prop_assert!(
                w2 <= w1 + config.monotonicity_slack * w0,
                "W({q2} h) = {w2:e} > W({q1} h) = {w1:e} by {:.2e} of W(0)",
                (w2 - w1) / w0
            );
            Ok(())
        },
    )?;

    let step = config.derivative_step;
    // Peak |dW/dr| h^(D+1) / sigma, sampled once on a fine grid, to scale the comparison.
    let peak = (0..4000)
        .map(|i| K::df_dq(R::of(i as f64 / 4000.0 * support)).to_f64().abs())
        .fold(0.0, f64::max)
        * K::sigma();
    run_property(
        name,
        "derivative",
        config.cases,
        (h_range.clone(), 2.0 * step..support - 2.0 * step),
        |(h, q)| {
            let hr = R::of(h);
            let e = step * h;
            let fd = (kernel.w(R::of(q * h + e), hr).to_f64()
                - kernel.w(R::of(q * h - e), hr).to_f64())
                / (2.0 * e);
            let dw = kernel.dw_dr(R::of(q * h), hr).to_f64();
            let scale = peak / h.powi(D as i32 + 1);
            let err = (dw - fd).abs() / scale;
            let mut rep = report.borrow_mut();
            rep.derivative_error = rep.derivative_error.max(err);
            prop_assert!(
                err <= config.derivative_tolerance,
                "dW/dr = {dw:e} vs central difference {fd:e} at q = {q}: relative error {err:.2e} > {:.1e}",
                config.derivative_tolerance
            );
            Ok(())
        },
    )
    .map_err(|f| with_worst(f, "relative error", report.borrow().derivative_error))?;

    run_property(
        name,
        "gradient",
        config.cases,
        (
            h_range.clone(),
            0.0..1.2 * support,
            -1.0..1.0f64,
            -1.0..1.0f64,
        ),
        |(h, q, a, b)| {
            let u = unit_vector::<D>(&[a, b]);
            let r_ij = Vector::<R, D>::from_fn(|k, _| R::of(u[k] * q * h));
            let r = r_ij.norm();
            let hr = R::of(h);
            let g = kernel.grad(&r_ij, r, hr);
            let gm = kernel.grad(&-r_ij, r, hr);
            prop_assert!(
                (0..D).all(|k| g[k].bits() == (-gm[k]).bits()),
                "grad W(r_ij) = {g:?} but grad W(-r_ij) = {gm:?}"
            );
            if r <= R::EPSILON * hr {
                prop_assert!(
                    g == Vector::<R, D>::zeros(),
                    "grad W = {g:?} at r = {r} (inside the r -> 0 guard)"
                );
                return Ok(());
            }
            let dw = kernel.dw_dr(r, hr).to_f64();
            let along = g.dot(&r_ij).to_f64() / r.to_f64();
            let tol = 16.0 * R::EPSILON.to_f64() * dw.abs().max(f64::MIN_POSITIVE);
            prop_assert!(
                (along - dw).abs() <= tol && (g.norm().to_f64() - dw.abs()).abs() <= tol,
                "grad W . r_ij / r = {along:e}, |grad W| = {:e}, dW/dr = {dw:e}",
                g.norm().to_f64()
            );
            Ok(())
        },
    )?;

    run_property(
        name,
        "gradient factor",
        config.cases,
        1e-3 * support..=support,
        |q| {
            let qr = R::of(q);
            let (closed, divided) = (K::df_dq_over_q(qr).to_f64(), (K::df_dq(qr) / qr).to_f64());
            let scale = closed.abs().max(divided.abs());
            let err = (closed - divided).abs();
            prop_assert!(
                err <= 16.0 * R::EPSILON.to_f64() * scale,
                "f'(q) / q = {closed:e} but f'(q) divided by q = {divided:e} at q = {q}: {:.1} ulp",
                err / (R::EPSILON.to_f64() * scale.max(f64::MIN_POSITIVE))
            );
            Ok(())
        },
    )?;

    run_property(
        name,
        "lanes",
        config.cases,
        (
            h_range.clone(),
            proptest::collection::vec(0.0..1.5 * support, 12),
            -1.0..1.0f64,
            -1.0..1.0f64,
        ),
        |(h, qs, a, b)| {
            let u = unit_vector::<D>(&[a, b]);
            let hr = R::of(h);
            // Sampled distances, and the edges where `w_and_grad` returns early: r = 0,
            // the r -> 0 guard, the support radius; one per lane, repeated.
            let mut rs: Vec<R> = vec![R::zero(), R::EPSILON * hr, R::of(support) * hr];
            rs.extend(qs.iter().map(|&q| R::of(q * h)));
            let pairs: Vec<(Vector<R, D>, R)> = rs
                .iter()
                .map(|&r| {
                    let r_ij = Vector::<R, D>::from_fn(|k, _| R::of(u[k]) * r);
                    (r_ij, r_ij.norm())
                })
                .collect();
            let reference: Vec<(R, Vector<R, D>)> = pairs
                .iter()
                .map(|(r_ij, r)| kernel.w_and_grad(r_ij, *r, hr))
                .collect();
            for (isa, lanes) in on_every_lanes(KernelLanes {
                kernel,
                pairs: &pairs,
                h: hr,
            }) {
                for (k, ((w, g), (wl, gl, wp))) in reference.iter().zip(&lanes).enumerate() {
                    let r = pairs[k].1;
                    prop_assert!(
                        w.bits() == wl.bits() && (0..D).all(|d| g[d].bits() == gl[d].bits()),
                        "{isa}, at r = {r}: w_and_grad gives ({w}, {g:?}), w_and_grad_lanes ({wl}, {gl:?})"
                    );
                    let plain = kernel.w(r, hr);
                    prop_assert!(
                        plain.bits() == wp.bits(),
                        "{isa}, at r = {r}: w gives {plain}, w_lanes {wp}"
                    );
                }
            }
            Ok(())
        },
    )?;

    let (lo, hi) = config.h_over_dx;
    let lattice_case = (lo..=hi, proptest::array::uniform3(0.0..1.0f64));
    run_property(
        name,
        "Shepard sum",
        config.cases,
        lattice_case.clone(),
        |(ratio, offset)| {
            let offset: [f64; D] = std::array::from_fn(|k| offset[k]);
            let s = lattice_sums::<R, K, D>(kernel, ratio, offset).shepard_error();
            let mut rep = report.borrow_mut();
            if s > rep.shepard_error.0 {
                rep.shepard_error = (s, ratio);
            }
            prop_assert!(
                s <= config.shepard_tolerance,
                "|sum V W - 1| = {s:.3e} > {:.1e} at h/dx = {ratio}, offset {offset:?}",
                config.shepard_tolerance
            );
            Ok(())
        },
    )
    .map_err(|f| with_worst(f, "|sum V W - 1|", report.borrow().shepard_error.0))?;

    run_property(
        name,
        "lattice gradient sum",
        config.cases,
        lattice_case,
        |(ratio, offset)| {
            let offset: [f64; D] = std::array::from_fn(|k| offset[k]);
            let g = lattice_sums::<R, K, D>(kernel, ratio, offset).gradient_error();
            let mut rep = report.borrow_mut();
            if g > rep.gradient_error.0 {
                rep.gradient_error = (g, ratio);
            }
            prop_assert!(
                g <= config.gradient_tolerance,
                "|h sum V grad W| = {g:.3e} > {:.1e} at h/dx = {ratio}, offset {offset:?}",
                config.gradient_tolerance
            );
            Ok(())
        },
    )
    .map_err(|f| with_worst(f, "|h sum V grad W|", report.borrow().gradient_error.0))?;

    run_property(
        name,
        "node gradient sum",
        config.cases.min(32),
        lo..=hi,
        |ratio| {
            let g = lattice_sums::<R, K, D>(kernel, ratio, [0.0; D]).gradient_error();
            let mut rep = report.borrow_mut();
            rep.node_gradient_error = rep.node_gradient_error.max(g);
            prop_assert!(
                g <= config.node_gradient_tolerance,
                "|h sum V grad W| = {g:.3e} at a node, h/dx = {ratio}"
            );
            Ok(())
        },
    )?;

    Ok(report.into_inner())
}

/// `failure` with the worst value of `what` seen over all cases (the shrunk input's value
/// is in its detail already).
fn with_worst(mut failure: PropertyFailure, what: &str, worst: f64) -> PropertyFailure {
    failure.detail = format!("{}; worst {what} seen: {worst:.3e}", failure.detail);
    failure
}

/// `w_and_grad_lanes` and `w_lanes` over `pairs`, a vector of lanes at a time (the last
/// padded with the first pair), for the `lanes` property.
#[derive(Clone, Copy)]
struct KernelLanes<'p, K, R: Real, const D: usize> {
    kernel: K,
    pairs: &'p [(Vector<R, D>, R)],
    h: R,
}

impl<R: Real, K: Kernel<R, D>, const D: usize> WithLanes<R> for KernelLanes<'_, K, R, D> {
    /// `w_and_grad_lanes`' pair and `w_lanes`, per pair.
    type Output = Vec<(R, Vector<R, D>, R)>;

    fn with<L: Lane<R>>(self) -> Self::Output {
        let n = self.pairs.len();
        let mut out = Vec::with_capacity(n);
        for first in (0..n).step_by(L::WIDTH) {
            let at = |l: usize| &self.pairs[if first + l < n { first + l } else { 0 }];
            let r_ij: [L; D] = core::array::from_fn(|d| L::from_fn(|l| at(l).0[d]));
            let r = L::from_fn(|l| at(l).1);
            let (w, g) = self.kernel.w_and_grad_lanes(
                &r_ij,
                r,
                L::splat(self.h),
                L::splat(R::one() / self.h),
            );
            let h = L::splat(self.h);
            let plain = self
                .kernel
                .w_lanes(r, h, L::splat(self.kernel.normalisation(self.h)));
            for l in 0..L::WIDTH.min(n - first) {
                out.push((
                    w.lane(l),
                    Vector::<R, D>::from_fn(|d, _| g[d].lane(l)),
                    plain.lane(l),
                ));
            }
        }
        out
    }
}
