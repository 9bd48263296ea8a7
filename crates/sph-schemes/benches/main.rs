//! One full step (neighbour search, pressures, pair sums, integration) per formulation on a
//! block of 10^5 particles in 2D and 3D, f32 and f64.
//!
//! The block is a lattice of spacing dx = 1 jittered by 0.1 dx, h = 1.3 dx, Wendland C2
//! (support 2h), moving with a smooth vortical velocity of magnitude up to 1, c0 = 20, at
//! rest density 1000; the particles are stored in the cell grid's order. Each step is the
//! kick-drift-kick leapfrog (one rate evaluation) at a fixed dt = 0.25 h / (c0 + 1).
//! Throughput is in particles, so criterion's "elem/s" inverts to ns per particle-step.
//!
//! `cargo bench -p sph-schemes` runs everything; `cargo bench -p sph-schemes -- 3d/f32`
//! runs part of it.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use sph_core::operators::ArtificialViscosity;
use sph_core::{
    Domain, EquationOfState, Particles, Permute, Real, RegisteredFields, SmoothingLength, Vector,
};
use sph_kernels::WendlandC2;
use sph_neighbors::{CellGrid, NeighborSearch};
use sph_schemes::{
    DeltaSph, Formulation, HeatConduction, RiemannSph, SimulationBuilder, TimeStep, Viscosity,
    Wcsph, WithFieldEquation,
};

const N: usize = 100_000;

fn block<R: Real, const D: usize>() -> Particles<R, D> {
    let side = (N as f64).powf(1.0 / D as f64).round() as usize;
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut jitter = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 0.2 - 0.1
    };
    let n = side.pow(D as u32);
    let mut x = Vec::with_capacity(n);
    let mut v = Vec::with_capacity(n);
    for i in 0..n {
        let mut rest = i;
        let p = Vector::<f64, D>::from_fn(|_, _| {
            let c = rest % side;
            rest /= side;
            c as f64 + jitter()
        });
        let k = std::f64::consts::PI / side as f64;
        v.push(Vector::<R, D>::from_fn(|a, _| {
            let b = (a + 1) % D;
            R::of(if a % 2 == 0 { 1.0 } else { -1.0 } * (k * p[a]).sin() * (k * p[b]).cos())
        }));
        x.push(p.map(R::of));
    }
    let mut particles = Particles::new(
        x,
        v,
        vec![R::of(1000.0); n],
        vec![R::of(1000.0); n],
        SmoothingLength::Uniform(R::of(1.3)),
    )
    .expect("valid block");
    let mut grid = CellGrid::<R, D>::new(Domain::unbounded());
    grid.build(particles.x(), R::of(2.6)).expect("finite");
    let order = grid.cell_order_permutation().expect("built");
    particles.permute(&order).expect("same length");
    particles
}

fn bench_step<R: Real, F: Formulation<R, D>, const D: usize>(
    c: &mut Criterion,
    precision: &str,
    formulation: F,
) {
    let name = formulation.name();
    bench_step_with(c, precision, name, formulation, |_| None);
}

/// [`bench_step`] under the label `name`, with the registered fields `fields` makes for the
/// block's particles.
fn bench_step_with<R: Real, F: Formulation<R, D>, const D: usize>(
    c: &mut Criterion,
    precision: &str,
    name: &str,
    formulation: F,
    fields: impl Fn(&Particles<R, D>) -> Option<RegisteredFields<R, D>>,
) {
    let particles = block::<R, D>();
    let n = particles.len();
    let eos = EquationOfState::cole(R::of(1000.0), R::of(20.0)).expect("valid");
    let dt = R::of(0.25 * 1.3 / 21.0);
    let mut builder = SimulationBuilder::new(particles.clone(), formulation, eos)
        .kernel(WendlandC2)
        .time_step(TimeStep::Fixed(dt));
    if let Some(fields) = fields(&particles) {
        builder = builder.fields(fields);
    }
    let mut sim = builder.build().expect("valid");
    println!(
        "{name} {D}d/{precision}: {n} particles, {:.1} neighbours per particle",
        sim.neighbor_list().num_pairs() as f64 / n as f64
    );
    let mut group = c.benchmark_group(format!("step/{D}d/{precision}"));
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function(BenchmarkId::from_parameter(name), |b| {
        b.iter(|| black_box(sim.step().expect("stable")))
    });
    group.finish();
}

fn all<R: Real, const D: usize>(c: &mut Criterion, precision: &str) {
    let av = Viscosity::Artificial(ArtificialViscosity::new(R::of(0.1), R::zero()));
    bench_step::<R, _, D>(c, precision, Wcsph::new(av));
    bench_step::<R, _, D>(
        c,
        precision,
        DeltaSph::<R, D>::new(R::of(0.02)).expect("valid"),
    );
    bench_step::<R, _, D>(c, precision, RiemannSph::<R>::new());
    // WCSPH carrying a temperature with heat conduction (Cleary & Monaghan 1999): the
    // cost of a field equation and of the driver's registered fields.
    bench_step_with::<R, _, D>(
        c,
        precision,
        "WCSPH + heat conduction",
        WithFieldEquation::new(Wcsph::new(av), HeatConduction::new()),
        |p| {
            let n = p.len();
            let mut f = RegisteredFields::new(n);
            let t = p.x().iter().map(|x| R::of(300.0) + x[0]).collect();
            f.register_scalar("temperature", t).ok()?;
            f.register_scalar("conductivity", vec![R::of(0.6); n])
                .ok()?;
            f.register_scalar("heat_capacity", vec![R::of(4200.0); n])
                .ok()?;
            Some(f)
        },
    );
}

fn steps(c: &mut Criterion) {
    all::<f32, 2>(c, "f32");
    all::<f64, 2>(c, "f64");
    all::<f32, 3>(c, "f32");
    all::<f64, 3>(c, "f64");
}

criterion_group!(benches, steps);
criterion_main!(benches);
