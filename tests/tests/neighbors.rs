//! Every finder of `sph-neighbors` in 1, 2 and 3 dimensions and both precisions through
//! `check_neighbor_search`, and a deliberately wrong finder that the suite must reject.

use sph_core::{Domain, Error, NeighborList, Permute, Real, Vector};
use sph_neighbors::{BruteForce, CellGrid, KdTree, NeighborSearch};
use sph_tests::{NeighborCheckConfig, PointSet, PointSetKind, check_neighbor_search};

fn run<R: Real, N: NeighborSearch<R, D>, const D: usize>(
    name: &str,
    make: impl Fn(Domain<R, D>) -> N,
) {
    let config = NeighborCheckConfig::default();
    let label = format!("{name} {D}D {}", std::any::type_name::<R>());
    match check_neighbor_search::<R, N, D>(&label, make, &config) {
        Ok(report) => println!("{label}: {report}"),
        Err(failure) => panic!("{failure}"),
    }
}

macro_rules! finder_tests {
    ($($name:ident: $finder:ident;)*) => {
        $(
            #[test]
            fn $name() {
                run::<f64, _, 1>(stringify!($finder), $finder::new);
                run::<f64, _, 2>(stringify!($finder), $finder::new);
                run::<f64, _, 3>(stringify!($finder), $finder::new);
                run::<f32, _, 2>(stringify!($finder), $finder::new);
                run::<f32, _, 3>(stringify!($finder), $finder::new);
            }
        )*
    };
}

finder_tests! {
    brute_force: BruteForce;
    cell_grid: CellGrid;
    kd_tree: KdTree;
}

#[test]
fn cell_grid_other_subdivisions() {
    for k in 1..=4 {
        let name = format!("CellGrid k={k}");
        run::<f64, _, 2>(&name, |d| CellGrid::with_subdivision(d, k));
        run::<f64, _, 3>(&name, |d| CellGrid::with_subdivision(d, k));
        run::<f32, _, 3>(&name, |d| CellGrid::with_subdivision(d, k));
    }
}

/// After the grid's own cell-order permutation the fill skips its sort: the rows must
/// still equal brute force's, for every kind of point set and domain.
fn cell_order_matches_brute_force<R: Real, const D: usize>() {
    let kinds = [
        PointSetKind::Uniform,
        PointSetKind::Clustered,
        PointSetKind::Lattice,
        PointSetKind::Coincident,
        PointSetKind::ExactRadius,
    ];
    let mut sorted_fills = 0;
    for seed in 0..60u64 {
        let kind = kinds[seed as usize % kinds.len()];
        let set = PointSet::<R, D>::generate(kind, 50 + 7 * seed as usize, (seed * 37) as u8, seed);
        for k in [1, 2, 3] {
            let mut grid = CellGrid::with_subdivision(set.domain, k);
            grid.build(&set.points, set.radius).unwrap();
            let mut points = set.points.clone();
            points
                .permute(&grid.cell_order_permutation().unwrap())
                .unwrap();
            grid.build(&points, set.radius).unwrap();
            assert!(
                grid.is_in_cell_order(),
                "not in cell order after the permutation ({kind:?}, seed {seed})"
            );
            let mut brute = BruteForce::new(set.domain);
            brute.build(&points, set.radius).unwrap();
            let (mut expected, mut got) = (NeighborList::new(), NeighborList::new());
            brute.fill(&points, &mut expected).unwrap();
            grid.fill(&points, &mut got).unwrap();
            assert_eq!(
                got, expected,
                "{kind:?} seed {seed} k {k}: cell-ordered fill differs"
            );
            brute
                .fill_with_radii(&points, &set.radii, &mut expected)
                .unwrap();
            grid.fill_with_radii(&points, &set.radii, &mut got).unwrap();
            assert_eq!(
                got, expected,
                "{kind:?} seed {seed} k {k}: cell-ordered radii fill differs"
            );
            sorted_fills += 1;
        }
    }
    println!(
        "{D}D {}: {sorted_fills} sort-free fills matched brute force",
        std::any::type_name::<R>()
    );
}

#[test]
fn cell_grid_in_cell_order_needs_no_sort() {
    cell_order_matches_brute_force::<f64, 1>();
    cell_order_matches_brute_force::<f64, 2>();
    cell_order_matches_brute_force::<f64, 3>();
    cell_order_matches_brute_force::<f32, 3>();
}

/// A cell grid that (wrongly) treats the radius as exclusive: it drops neighbours at
/// exactly `r`, the edge case the suite's lattice and exact-radius sets are built for.
struct ExclusiveRadius<R: Real, const D: usize>(CellGrid<R, D>);

impl<R: Real, const D: usize> NeighborSearch<R, D> for ExclusiveRadius<R, D> {
    fn build(&mut self, points: &[Vector<R, D>], radius: R) -> Result<(), Error> {
        self.0.build(points, radius)
    }
    fn domain(&self) -> &Domain<R, D> {
        self.0.domain()
    }
    fn radius(&self) -> Option<R> {
        self.0.radius()
    }
    fn num_points(&self) -> usize {
        self.0.num_points()
    }
    fn for_each_within_radius<F: FnMut(u32)>(&self, q: &Vector<R, D>, radius: R, visit: F) {
        let shrunk = radius * (R::one() - R::EPSILON * R::of(4.0));
        self.0.for_each_within_radius(q, shrunk, visit);
    }
}

#[test]
fn suite_rejects_an_exclusive_radius() {
    let result = check_neighbor_search::<f64, _, 2>(
        "exclusive radius",
        |d| ExclusiveRadius(CellGrid::new(d)),
        &NeighborCheckConfig::default(),
    );
    match result {
        Ok(report) => panic!("the suite accepted a finder that drops pairs at r: {report}"),
        Err(failure) => {
            println!("rejected as expected: {failure}");
            assert_eq!(failure.property, "matches brute force", "{failure}");
        }
    }
}

#[test]
fn morton_permutation_orders_cells_along_the_z_curve() {
    // A 4 x 4 lattice of spacing 1 and radius 0.9: one point per cell, so the Z-order of the
    // points is the Z-order of their cells.
    let points: Vec<Vector<f64, 2>> = (0..16)
        .map(|i| Vector::<f64, 2>::new((i % 4) as f64 + 0.5, (i / 4) as f64 + 0.5))
        .collect();
    let mut grid = CellGrid::with_subdivision(Domain::unbounded(), 1);
    grid.build(&points, 0.9).unwrap();
    assert_eq!(grid.dims(), [4, 4]);
    let order = grid.morton_permutation().unwrap();
    assert_eq!(
        order.order(),
        &[0, 1, 4, 5, 2, 3, 6, 7, 8, 9, 12, 13, 10, 11, 14, 15]
    );
}

fn assert_same_as_brute_force<R: Real, N: NeighborSearch<R, D>, const D: usize>(
    mut finder: N,
    points: &[Vector<R, D>],
    radius: R,
    what: &str,
) {
    let mut brute = BruteForce::new(*finder.domain());
    brute.build(points, radius).unwrap();
    finder.build(points, radius).unwrap();
    let (mut expected, mut got) = (NeighborList::new(), NeighborList::new());
    brute.fill(points, &mut expected).unwrap();
    finder.fill(points, &mut got).unwrap();
    assert_eq!(got, expected, "{what}: differs from brute force");
    assert!(
        expected.num_pairs() > points.len(),
        "{what}: the case has no pairs to compare"
    );
}

/// Far from the origin, f32 rounding of the separation is about 1e-4 of the radius: the
/// rounding slack of the cell layout and of the k-d tree's candidate radius must cover it.
#[test]
fn far_from_the_origin_in_f32() {
    let mut rng = sph_tests::SplitMix64(7);
    let points: Vec<Vector<f32, 3>> = (0..3000)
        .map(|_| Vector::<f32, 3>::from_fn(|_, _| 4096.0 + rng.unit() as f32))
        .collect();
    let radius = 0.1_f32;
    assert_same_as_brute_force(
        CellGrid::new(Domain::unbounded()),
        &points,
        radius,
        "cell grid",
    );
    assert_same_as_brute_force(
        KdTree::new(Domain::unbounded()),
        &points,
        radius,
        "k-d tree",
    );
}

/// Two clusters 1e6 radii apart: a dense grid over the bounding box would need 1e12 cells;
/// the grid widens its cells instead and stays exact.
#[test]
fn sparse_clusters_do_not_explode_the_grid() {
    let mut rng = sph_tests::SplitMix64(11);
    let points: Vec<Vector<f64, 2>> = (0..2000)
        .map(|i| {
            let base = if i % 2 == 0 { 0.0 } else { 1.0e6 };
            Vector::<f64, 2>::new(base + rng.unit() * 2.0, base + rng.unit() * 2.0)
        })
        .collect();
    let mut grid = CellGrid::new(Domain::unbounded());
    grid.build(&points, 0.1).unwrap();
    let cells: usize = grid.dims().iter().product();
    assert!(
        cells <= 4 * points.len() + 64,
        "{cells} cells for {} points",
        points.len()
    );
    assert_same_as_brute_force(grid, &points, 0.1, "sparse clusters");
}

/// Across a periodic face of a long f32 axis, `x_i - x_j` rounds by up to half an ulp of
/// the period (1.2e-4 here, 0.1 % of the radius): pairs just beyond `r` are accepted by the
/// neighbour rule, and the finders must still propose them (the rounding slack).
#[test]
fn minimum_image_rounding_on_a_long_periodic_axis() {
    let period = 4096.0_f32;
    let domain =
        Domain::<f32, 1>::periodic(Vector::<f32, 1>::new(0.0), Vector::<f32, 1>::new(period))
            .unwrap();
    let mut rng = sph_tests::SplitMix64(3);
    let points: Vec<Vector<f32, 1>> = (0..4000)
        .map(|i| {
            let t = (rng.unit() * 0.15) as f32;
            Vector::<f32, 1>::new(if i % 2 == 0 { t } else { period - t })
        })
        .map(|x| domain.wrap(&x))
        .collect();
    // Near 4096 the separations are multiples of 2^-12; a radius on that grid makes the
    // rule accept pairs whose exact separation exceeds it by up to 2^-13.
    let radius = 410.0 / 4096.0;
    for k in [1, 2] {
        let what = format!("cell grid k={k}");
        assert_same_as_brute_force(
            CellGrid::with_subdivision(domain, k),
            &points,
            radius,
            &what,
        );
    }
    assert_same_as_brute_force(KdTree::new(domain), &points, radius, "k-d tree");
}

/// Queries around the indexed points' bounding box, as the wall particles of a simulation
/// query the fluid's grid: queries outside the grid's cells (near enough to have
/// neighbours, or beyond reach) must find exactly the brute-force rows.
fn queries_around_the_box<R: Real, const D: usize>() {
    let mut rng = sph_tests::SplitMix64(23 + D as u64);
    let points: Vec<Vector<R, D>> = (0..400 * D)
        .map(|_| Vector::<R, D>::from_fn(|_, _| R::of(rng.unit())))
        .collect();
    let queries: Vec<Vector<R, D>> = (0..600 * D)
        .map(|_| Vector::<R, D>::from_fn(|_, _| R::of(1.6 * rng.unit() - 0.3)))
        .collect();
    let radius = R::of(0.06 * D as f64);
    let radii: Vec<R> = (0..queries.len())
        .map(|_| radius * R::of(0.2 + 0.8 * rng.unit()))
        .collect();
    let mut brute = BruteForce::new(Domain::unbounded());
    brute.build(&points, radius).unwrap();
    let (mut expected, mut expected_radii) = (NeighborList::new(), NeighborList::new());
    brute.fill(&queries, &mut expected).unwrap();
    brute
        .fill_with_radii(&queries, &radii, &mut expected_radii)
        .unwrap();
    let outside_with_pairs = (0..queries.len())
        .filter(|&i| {
            (0..D).any(|k| queries[i][k] < R::zero() || queries[i][k] > R::one())
                && !expected.neighbors(i).is_empty()
        })
        .count();
    assert!(
        outside_with_pairs > 10,
        "{D}D: only {outside_with_pairs} queries outside the box have neighbours"
    );
    for k in 1..=4 {
        let mut grid = CellGrid::with_subdivision(Domain::unbounded(), k);
        grid.build(&points, radius).unwrap();
        let mut got = NeighborList::new();
        grid.fill(&queries, &mut got).unwrap();
        assert_eq!(got, expected, "{D}D, k = {k}: differs from brute force");
        grid.fill_with_radii(&queries, &radii, &mut got).unwrap();
        assert_eq!(
            got, expected_radii,
            "{D}D, k = {k}, per-query radii: differs from brute force"
        );
    }
}

#[test]
fn cell_grid_queries_around_the_points_box() {
    queries_around_the_box::<f64, 1>();
    queries_around_the_box::<f64, 2>();
    queries_around_the_box::<f64, 3>();
    queries_around_the_box::<f32, 3>();
}
