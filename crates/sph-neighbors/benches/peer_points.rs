//! Our cell grid on a peer's point set: the per-step neighbour work of an SPH step with
//! walls, timed on the points SPlisHSPlasH searched (`benches/peers/run`).
//!
//! `SPH_PEER_POINTS` names the file `benches/peers/splishsplash.py --dump` writes (two u64
//! counts, fluid and wall points, then little-endian f64 x, y, z for each) and
//! `SPH_PEER_RADIUS` the search radius in metres. Timed: the index over the fluid, the
//! fluid's CSR rows (fluid neighbours) and the wall points' rows (their fluid neighbours),
//! which is what `Simulation` builds each step; throughput is in points (fluid plus wall),
//! as the peer's figure. The points are first put in the grid's cell order, as a
//! simulation's periodic reordering keeps them.
//!
//! `SPH_PEER_POINTS=/tmp/points.bin SPH_PEER_RADIUS=0.025 cargo bench -p sph-neighbors
//! --features bench --bench peer_points`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sph_core::{Domain, NeighborList, Permute, Vector};
use sph_neighbors::{CellGrid, NeighborSearch};

/// The fluid and wall points of a dump.
fn read_points(path: &str) -> (Vec<Vector<f64, 3>>, Vec<Vector<f64, 3>>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let word = |k: usize| u64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().unwrap());
    let (fluid, walls) = (word(0) as usize, word(1) as usize);
    assert_eq!(
        bytes.len(),
        16 + 24 * (fluid + walls),
        "{path}: not a point dump"
    );
    let real = |k: usize| f64::from_le_bytes(bytes[16 + 8 * k..24 + 8 * k].try_into().unwrap());
    let points: Vec<Vector<f64, 3>> = (0..fluid + walls)
        .map(|i| Vector::<f64, 3>::new(real(3 * i), real(3 * i + 1), real(3 * i + 2)))
        .collect();
    let walls = points[fluid..].to_vec();
    (points[..fluid].to_vec(), walls)
}

fn peer_points(c: &mut Criterion) {
    let (Ok(path), Ok(radius)) = (
        std::env::var("SPH_PEER_POINTS"),
        std::env::var("SPH_PEER_RADIUS"),
    ) else {
        println!("SPH_PEER_POINTS and SPH_PEER_RADIUS unset: nothing to time");
        return;
    };
    let radius: f64 = radius.parse().expect("SPH_PEER_RADIUS: a number");
    let (mut fluid, mut walls) = read_points(&path);
    let mut grid = CellGrid::<f64, 3>::new(Domain::unbounded());
    for set in [&mut fluid, &mut walls] {
        grid.build(set, radius).expect("finite points");
        let order = grid.cell_order_permutation().expect("built");
        set.permute(&order).expect("same length");
    }
    let (mut fluid_rows, mut wall_rows) = (NeighborList::new(), NeighborList::new());
    grid.build(&fluid, radius).expect("finite points");
    grid.fill(&fluid, &mut fluid_rows).expect("built");
    grid.fill(&walls, &mut wall_rows).expect("built");
    println!(
        "{} fluid and {} wall points, radius {radius}: {:.1} fluid and {:.1} wall neighbours per fluid point",
        fluid.len(),
        walls.len(),
        fluid_rows.num_pairs() as f64 / fluid.len() as f64,
        wall_rows.num_pairs() as f64 / fluid.len() as f64,
    );
    let mut group = c.benchmark_group("peer_points");
    group.sample_size(20);
    group.throughput(Throughput::Elements((fluid.len() + walls.len()) as u64));
    group.bench_function("cell_grid", |b| {
        b.iter(|| {
            grid.build(&fluid, radius).expect("finite points");
            grid.fill(&fluid, &mut fluid_rows).expect("built");
            grid.fill(&walls, &mut wall_rows).expect("built");
            black_box(fluid_rows.num_pairs() + wall_rows.num_pairs())
        })
    });
    group.finish();
}

criterion_group!(benches, peer_points);
criterion_main!(benches);
