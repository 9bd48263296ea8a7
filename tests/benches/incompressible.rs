//! One step of every formulation on the same dam breaks, 2D and 3D (f64): WCSPH, delta-SPH,
//! PCISPH, IISPH with relaxed Jacobi and IISPH with faer's BiCGSTAB.
//!
//! The dam break: a water column `a x 2a` (`x a` in 3D), `a = 1`, at the left of a tank
//! `4a x 3a` (`x a`), `g = 9.81`, `rho0 = 1000`, fixed ghosts (Adami et al. 2012),
//! quintic spline with `h = 1.2 dx`, artificial viscosity `alpha = 0.02`, `c0 = 10
//! sqrt(2 g 2a)` for the weakly compressible schemes; `dx = a / 40` in 2D (3200 particles),
//! `a / 12` in 3D (3456). Each scheme first runs from rest to `t sqrt(g / 2a) = 1` with its
//! own adaptive step (printed: steps, mean dt, mean solver iterations per step); the bench
//! then times one step from that state, of that mean dt. Wall time per simulated second
//! is the step time divided by the mean dt.
//!
//! `cargo bench -p sph-tests --bench incompressible` runs everything; `-- 2d` part of it.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use sph_boundaries::{DummyParticles, WallBox};
use sph_core::operators::ArtificialViscosity;
use sph_core::{EquationOfState, Kernel, Vector};
use sph_kernels::QuinticSpline;
use sph_neighbors::CellGrid;
use sph_schemes::{
    BodyForce, DeltaSph, Formulation, Iisph, IisphSolver, Pcisph, Simulation, SimulationBuilder,
    Viscosity, Wcsph,
};
use sph_tests::{lattice_points, particles_at};

type DamBreak<F, const D: usize> =
    Simulation<f64, D, F, QuinticSpline, CellGrid<f64, D>, DummyParticles<f64, D>>;

fn dam_break<F: Formulation<f64, D>, const D: usize>(
    formulation: F,
    cells_per_a: usize,
) -> DamBreak<F, D> {
    let (a, g, rho0) = (1.0, 9.81, 1000.0);
    let dx = a / cells_per_a as f64;
    let h = 1.2 * dx;
    let cells: [usize; D] =
        std::array::from_fn(|k| if k == 1 { 2 * cells_per_a } else { cells_per_a });
    let particles = particles_at(lattice_points(cells, dx), dx, rho0, h).unwrap();
    let upper = Vector::<f64, D>::from_fn(|k, _| match k {
        0 => 4.0 * a,
        1 => 3.0 * a,
        _ => a,
    });
    let support = <QuinticSpline as Kernel<f64, D>>::support_radius(&QuinticSpline, h);
    let walls = WallBox::new(Vector::<f64, D>::zeros(), upper)
        .unwrap()
        .layers(dx, support)
        .unwrap();
    let eos = EquationOfState::cole(rho0, 10.0 * (2.0 * g * 2.0 * a).sqrt()).unwrap();
    let mut gravity = Vector::<f64, D>::zeros();
    gravity[1] = -g;
    SimulationBuilder::new(particles, formulation, eos)
        .kernel(QuinticSpline)
        .boundary(DummyParticles::fixed(walls, dx.powi(D as i32)).unwrap())
        .body_force(BodyForce::Constant(gravity))
        .build()
        .unwrap()
}

fn bench_scheme<F: Formulation<f64, D>, const D: usize>(
    c: &mut Criterion,
    label: &str,
    formulation: F,
    cells_per_a: usize,
) {
    let mut sim = dam_break::<F, D>(formulation, cells_per_a);
    let end = (2.0_f64 / 9.81).sqrt();
    let (mut steps, mut iterations) = (0u64, 0u64);
    while sim.time() < end {
        sim.step_towards(end).unwrap();
        steps += 1;
        iterations += sim.last_solve().map_or(0, |r| u64::from(r.iterations));
    }
    let dt = end / steps as f64;
    eprintln!(
        "{D}d/{label}: {} particles, {steps} steps to t* = 1, mean dt {dt:.3e} s, {:.1} solver iterations per step",
        sim.particles().len(),
        iterations as f64 / steps as f64
    );
    let state = sim.state();
    c.bench_function(&format!("dam_break/{D}d/{label}"), |b| {
        b.iter_batched(
            || state.clone(),
            |s| {
                sim.restore(s).unwrap();
                sim.step_with(dt).unwrap();
            },
            BatchSize::LargeInput,
        )
    });
}

fn all<const D: usize>(c: &mut Criterion, cells_per_a: usize)
where
    DeltaSph<f64, D>: Formulation<f64, D>,
    Pcisph<f64, D>: Formulation<f64, D>,
    Iisph<f64, D>: Formulation<f64, D>,
{
    let av = Viscosity::Artificial(ArtificialViscosity::new(0.02, 0.0));
    bench_scheme::<_, D>(c, "wcsph", Wcsph::new(av), cells_per_a);
    bench_scheme::<_, D>(
        c,
        "delta_sph",
        DeltaSph::<f64, D>::new(0.02).unwrap(),
        cells_per_a,
    );
    bench_scheme::<_, D>(c, "pcisph", Pcisph::<f64, D>::new(av), cells_per_a);
    bench_scheme::<_, D>(c, "iisph_jacobi", Iisph::<f64, D>::new(av), cells_per_a);
    let krylov = Iisph::<f64, D>::new(av)
        .with_solver(IisphSolver::bicgstab())
        .unwrap();
    bench_scheme::<_, D>(c, "iisph_bicgstab", krylov, cells_per_a);
}

fn dam_breaks(c: &mut Criterion) {
    all::<2>(c, 40);
    all::<3>(c, 12);
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = dam_breaks
}
criterion_main!(benches);
