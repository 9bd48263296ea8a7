//! A step allocates nothing once the simulation is warmed up (its own test binary: the
//! counting allocator is global, and no other test may run beside it).

// A global allocator cannot be written without `unsafe impl GlobalAlloc`; this file is
// the workspace's only exception to `unsafe_code = "deny"`, and it only forwards to
// `System`.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use sph_core::EquationOfState;
use sph_core::operators::ArtificialViscosity;
use sph_kernels::QuinticSpline;
use sph_schemes::{
    DeltaSph, DensityFilter, Formulation, Integrator, RiemannSph, SimulationBuilder, Viscosity,
    Wcsph,
};
use sph_tests::validation::elliptical_drop_particles;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call forwards to the system allocator with the caller's arguments.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by 10 steps (MLS filter every 3) after 40 warm-up steps, all inside a
/// rayon pool: a parallel call from outside a pool goes through rayon's global injector,
/// which allocates a queue block every few dozen calls (seen in a backtrace of the
/// first version of this test); from a worker the jobs go to its own, warmed-up deque.
fn allocations_in_ten_steps<F: Formulation<f64, 2> + Send>(
    formulation: F,
    integrator: Integrator,
) -> usize {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let eos = EquationOfState::cole(1.0, 1400.0).unwrap();
        let particles = elliptical_drop_particles(0.05, 1.3, &eos).unwrap();
        let mut sim = SimulationBuilder::new(particles, formulation, eos)
            .kernel(QuinticSpline)
            .integrator(integrator)
            .density_filter(DensityFilter::Mls, 3)
            .reorder_interval(None)
            .build()
            .unwrap();
        for _ in 0..40 {
            sim.step().unwrap();
        }
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for _ in 0..10 {
            sim.step().unwrap();
        }
        ALLOCATIONS.load(Ordering::Relaxed) - before
    })
}

#[test]
fn a_warmed_up_step_allocates_nothing() {
    let av = Viscosity::Artificial(ArtificialViscosity::new(0.1, 0.0));
    for integrator in [
        Integrator::KickDriftKick,
        Integrator::PositionVerlet,
        Integrator::PredictorCorrector,
    ] {
        let counts = [
            allocations_in_ten_steps(Wcsph::new(av), integrator),
            allocations_in_ten_steps(DeltaSph::new(0.0).unwrap(), integrator),
            allocations_in_ten_steps(RiemannSph::new(), integrator),
        ];
        println!(
            "{integrator:?}: allocations in 10 steps (WCSPH, delta-SPH, Riemann-SPH) {counts:?}"
        );
        assert_eq!(counts, [0, 0, 0], "{integrator:?}");
    }
}
