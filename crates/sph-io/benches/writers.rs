//! Output cost per frame: VTU, PLY and checkpoint writes (and the checkpoint read) of
//! 10^5 particles in 3D, f64, to the system's temporary directory. Throughput is in
//! particles, so criterion's "elem/s" inverts to ns per particle written.
//!
//! `cargo bench -p sph-io`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sph_core::{CachedRates, Particles, SimulationState, SmoothingLength, Vector};
use sph_io::{Checkpoint, OutputState, PointCloud};

const N: usize = 100_000;

fn particles() -> Particles<f64, 3> {
    let x: Vec<Vector<f64, 3>> = (0..N)
        .map(|k| Vector::<f64, 3>::new((k % 46) as f64, (k / 46 % 46) as f64, (k / 2116) as f64))
        .collect();
    let v = x
        .iter()
        .map(|p| Vector::<f64, 3>::new(p[1], -p[0], 0.1))
        .collect();
    let rho = (0..N).map(|k| 1000.0 + (k % 7) as f64).collect();
    Particles::new(x, v, vec![1.0; N], rho, SmoothingLength::Uniform(1.3)).expect("valid")
}

fn writers(c: &mut Criterion) {
    let p = particles();
    let ids: Vec<u32> = (0..N as u32).collect();
    let cloud = PointCloud::from_particles(&p, &ids);
    let dir = std::env::temp_dir().join(format!("sph-io-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary directory");
    let mut group = c.benchmark_group("write 1e5 particles, 3D f64");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(20);
    group.bench_function("vtu", |b| {
        b.iter(|| sph_io::write_vtu(&dir.join("f.vtu"), black_box(&cloud)).expect("written"))
    });
    group.bench_function("ply", |b| {
        b.iter(|| sph_io::write_ply(&dir.join("f.ply"), black_box(&cloud)).expect("written"))
    });
    let checkpoint = Checkpoint {
        case_text: String::new(),
        case_dir: String::new(),
        output: OutputState::default(),
        state: SimulationState {
            particles: p.clone(),
            time: 0.5,
            step: 1000,
            original_index: ids.clone(),
            evaluations_since_reorder: 3,
            fields: sph_core::RegisteredFields::new(p.len()),
            rates: Some(CachedRates {
                acceleration: p.v().to_vec(),
                density_rate: p.rho().to_vec(),
                fields: sph_core::RegisteredFields::new(p.len()),
            }),
        },
    };
    let path = dir.join("c.sphc");
    group.bench_function("checkpoint write", |b| {
        b.iter(|| black_box(&checkpoint).write(&path).expect("written"))
    });
    group.bench_function("checkpoint read", |b| {
        b.iter(|| Checkpoint::<f64, 3>::read(black_box(&path)).expect("read"))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, writers);
criterion_main!(benches);
