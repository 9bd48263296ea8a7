//! Full CSR neighbour-list builds (index build + parallel fill) at SPH density: a
//! jittered lattice of spacing dx, h = 1.3 dx, search radius 2h.
//!
//! `cargo bench -p sph-neighbors` runs everything; pass a filter such as
//! `cargo bench -p sph-neighbors -- cell_grid/3d` to run part of it. Each benchmark prints
//! its neighbours per particle once; throughput is in particles, so criterion's
//! "elem/s" inverts to nanoseconds per particle.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use sph_core::{Domain, NeighborList, Permute, Real, Vector};
use sph_neighbors::{BruteForce, CellGrid, KdTree, NeighborSearch};

/// A lattice of about `n` points with spacing 1, each moved by up to 0.1 along each axis.
fn jittered_lattice<R: Real, const D: usize>(n: usize) -> Vec<Vector<R, D>> {
    let side = (n as f64).powf(1.0 / D as f64).round() as usize;
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut jitter = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 0.2 - 0.1
    };
    (0..side.pow(D as u32))
        .map(|i| {
            let mut rest = i;
            Vector::<R, D>::from_fn(|_, _| {
                let c = rest % side;
                rest /= side;
                R::of(c as f64 + jitter())
            })
        })
        .collect()
}

const RADIUS: f64 = 2.0 * 1.3;

/// How the benchmark stores the points before building.
#[derive(Clone, Copy, PartialEq)]
enum Order {
    /// Lattice order (axis 0 fastest), as generated.
    Lattice,
    /// The cell grid's own cell order: fills need no sort.
    Cells,
    /// Z-order of the cells.
    Morton,
}

fn bench_finder<R: Real, N: NeighborSearch<R, D>, const D: usize>(
    c: &mut Criterion,
    group_name: &str,
    n: usize,
    mut finder: N,
    order: Order,
) {
    let mut points = jittered_lattice::<R, D>(n);
    let radius = R::of(RADIUS);
    if order != Order::Lattice {
        let mut grid = CellGrid::<R, D>::new(Domain::unbounded());
        grid.build(&points, radius).expect("grid");
        let permutation = if order == Order::Cells {
            grid.cell_order_permutation()
        } else {
            grid.morton_permutation()
        };
        points
            .permute(&permutation.expect("order"))
            .expect("permute");
    }
    let mut list = NeighborList::new();
    finder.build(&points, radius).expect("build");
    finder.fill(&points, &mut list).expect("fill");
    let precision = std::any::type_name::<R>();
    println!(
        "{group_name}/{precision}/{}: {:.2} neighbours per particle",
        points.len(),
        list.num_pairs() as f64 / points.len() as f64
    );
    let mut group = c.benchmark_group(group_name);
    group.throughput(Throughput::Elements(points.len() as u64));
    if points.len() >= 500_000 {
        group.sample_size(10);
    }
    group.bench_function(BenchmarkId::new(precision, points.len()), |b| {
        b.iter(|| {
            finder.build(black_box(&points), radius).expect("build");
            finder.fill(&points, &mut list).expect("fill");
            black_box(list.num_pairs())
        })
    });
    group.finish();
}

fn grid<R: Real, const D: usize>() -> CellGrid<R, D> {
    CellGrid::new(Domain::unbounded())
}

fn tree<R: Real, const D: usize>() -> KdTree<R, D> {
    KdTree::new(Domain::unbounded())
}

fn neighbors(c: &mut Criterion) {
    use Order::{Cells, Lattice, Morton};
    for n in [10_000, 100_000, 1_000_000] {
        bench_finder(c, "cell_grid/3d", n, grid::<f32, 3>(), Lattice);
        bench_finder(c, "cell_grid/3d", n, grid::<f64, 3>(), Lattice);
        bench_finder(c, "cell_grid_cell_order/3d", n, grid::<f32, 3>(), Cells);
        bench_finder(c, "cell_grid_cell_order/3d", n, grid::<f64, 3>(), Cells);
        bench_finder(c, "kd_tree/3d", n, tree::<f32, 3>(), Lattice);
        bench_finder(c, "kd_tree/3d", n, tree::<f64, 3>(), Lattice);
    }
    let k1 = || CellGrid::<f64, 3>::with_subdivision(Domain::unbounded(), 1);
    bench_finder(c, "cell_grid_k1/3d", 1_000_000, k1(), Lattice);
    bench_finder(c, "cell_grid_k1_cell_order/3d", 1_000_000, k1(), Cells);
    bench_finder(
        c,
        "cell_grid_morton_order/3d",
        1_000_000,
        grid::<f64, 3>(),
        Morton,
    );
    bench_finder(c, "cell_grid/2d", 100_000, grid::<f32, 2>(), Lattice);
    bench_finder(c, "cell_grid/2d", 100_000, grid::<f64, 2>(), Lattice);
    bench_finder(
        c,
        "cell_grid_cell_order/2d",
        100_000,
        grid::<f32, 2>(),
        Cells,
    );
    bench_finder(
        c,
        "cell_grid_cell_order/2d",
        100_000,
        grid::<f64, 2>(),
        Cells,
    );
    bench_finder(c, "kd_tree/2d", 100_000, tree::<f32, 2>(), Lattice);
    bench_finder(c, "kd_tree/2d", 100_000, tree::<f64, 2>(), Lattice);
    let brute = || BruteForce::<f64, 3>::new(Domain::unbounded());
    bench_finder(
        c,
        "brute_force/3d",
        10_000,
        BruteForce::<f32, 3>::new(Domain::unbounded()),
        Lattice,
    );
    bench_finder(c, "brute_force/3d", 10_000, brute(), Lattice);
}

criterion_group!(benches, neighbors);
criterion_main!(benches);
