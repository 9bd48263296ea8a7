//! The neighbour-search property suite.

use std::cell::RefCell;

use proptest::prelude::*;
use sph_core::{Domain, Error, NeighborList, Real, Vector};
use sph_neighbors::{BruteForce, NeighborSearch};

use crate::{PointSet, PointSetKind, PropertyFailure, run_property};

/// Sample counts of [`check_neighbor_search`].
#[derive(Clone, Debug, PartialEq)]
pub struct NeighborCheckConfig {
    /// Proptest cases per point-set kind.
    pub cases: u32,
    /// The most points in a generated set (brute force is quadratic in it).
    pub max_points: usize,
}

impl Default for NeighborCheckConfig {
    fn default() -> Self {
        NeighborCheckConfig {
            cases: 48,
            max_points: 400,
        }
    }
}

/// What [`check_neighbor_search`] compared.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NeighborReport {
    /// Generated cases.
    pub cases: usize,
    /// Neighbour pairs compared against brute force.
    pub pairs: usize,
    /// Of which at exactly the search radius.
    pub pairs_at_radius: usize,
    /// The longest row seen.
    pub max_row: usize,
}

impl std::fmt::Display for NeighborReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} cases, {} pairs matched brute force ({} at exactly r), longest row {}",
            self.cases, self.pairs, self.pairs_at_radius, self.max_row
        )
    }
}

fn first_difference(expected: &NeighborList, got: &NeighborList) -> Option<String> {
    if expected.len() != got.len() {
        return Some(format!("{} rows, expected {}", got.len(), expected.len()));
    }
    (0..expected.len()).find_map(|i| {
        (expected.neighbors(i) != got.neighbors(i)).then(|| {
            format!(
                "row {i}: got {:?}, brute force {:?}",
                got.neighbors(i),
                expected.neighbors(i)
            )
        })
    })
}

fn kinds() -> impl Strategy<Value = PointSetKind> {
    prop_oneof![
        Just(PointSetKind::Uniform),
        Just(PointSetKind::Clustered),
        Just(PointSetKind::Lattice),
        Just(PointSetKind::Coincident),
        Just(PointSetKind::ExactRadius),
    ]
}

/// Runs the neighbour-search suite on the finder that `make` builds for a domain.
///
/// Properties: `matches brute force` (CSR rows for the indexed set itself, for another
/// query set, for per-query radii, and single queries, all equal to [`BruteForce`]'s,
/// in the same order, also after rebuilding the same finder over another set),
/// `thread independence` (identical lists in pools of 1, 2 and 4 threads), and
/// `input errors` (non-finite points and queries, bad radii, points outside a bounded
/// domain, queries before a build are errors, never panics).
pub fn check_neighbor_search<R, N, const D: usize>(
    name: &str,
    make: impl Fn(Domain<R, D>) -> N,
    config: &NeighborCheckConfig,
) -> Result<NeighborReport, PropertyFailure>
where
    R: Real,
    N: NeighborSearch<R, D>,
{
    let report = RefCell::new(NeighborReport::default());
    let pools: Vec<rayon::ThreadPool> = [1, 2, 4]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .expect("a thread pool")
        })
        .collect();
    let strategy = (kinds(), 1..=config.max_points, any::<u8>(), any::<u64>());
    run_property(
        name,
        "matches brute force",
        config.cases,
        strategy,
        |(kind, n, axes, seed)| {
            let set = PointSet::<R, D>::generate(kind, n, axes, seed);
            let mut brute = BruteForce::new(set.domain);
            let mut finder = make(set.domain);
            brute
                .build(&set.points, set.radius)
                .map_err(|e| TestCaseError::fail(format!("brute force build: {e}")))?;
            finder
                .build(&set.points, set.radius)
                .map_err(|e| TestCaseError::fail(format!("build: {e}")))?;
            let (mut expected, mut got) = (NeighborList::new(), NeighborList::new());

            let compare = |what: &str, expected: &NeighborList, got: &NeighborList| {
                if let Some(diff) = first_difference(expected, got) {
                    return Err(TestCaseError::fail(format!("{what}: {diff}")));
                }
                let mut rep = report.borrow_mut();
                rep.pairs += expected.num_pairs();
                rep.max_row = rep
                    .max_row
                    .max(expected.rows().map(<[u32]>::len).max().unwrap_or(0));
                Ok(())
            };

            // Fills the list of both finders for the same queries (and per-query radii, if
            // given) and compares them.
            let mut both = |what: &str,
                            brute: &BruteForce<R, D>,
                            finder: &N,
                            queries: &[Vector<R, D>],
                            radii: Option<&[R]>| {
                let fail = |e: Error| TestCaseError::fail(format!("{what}: {e}"));
                match radii {
                    None => {
                        brute.fill(queries, &mut expected).map_err(fail)?;
                        finder.fill(queries, &mut got).map_err(fail)?;
                    }
                    Some(radii) => {
                        brute
                            .fill_with_radii(queries, radii, &mut expected)
                            .map_err(fail)?;
                        finder
                            .fill_with_radii(queries, radii, &mut got)
                            .map_err(fail)?;
                    }
                }
                compare(what, &expected, &got)?;
                Ok::<NeighborList, TestCaseError>(expected.clone())
            };

            let own = both("indexed set", &brute, &finder, &set.points, None)?;
            let r2 = set.radius * set.radius;
            let at_radius = (0..own.len())
                .flat_map(|i| own.neighbors(i).iter().map(move |&j| (i, j as usize)))
                .filter(|&(i, j)| {
                    set.domain
                        .separation(&set.points[i], &set.points[j])
                        .norm_squared()
                        == r2
                })
                .count();
            report.borrow_mut().pairs_at_radius += at_radius;

            let mut row = Vec::new();
            for (i, q) in set.points.iter().enumerate().take(8) {
                finder
                    .query(q, &mut row)
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(&row[..], own.neighbors(i), "single query of point {}", i);
            }

            both("other query set", &brute, &finder, &set.queries, None)?;
            both(
                "per-query radii",
                &brute,
                &finder,
                &set.points,
                Some(&set.radii),
            )?;

            // Rebuilding the same finder over part of the set must forget the old points.
            let half = &set.points[..set.points.len().div_ceil(2)];
            brute
                .build(half, set.radius)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            finder
                .build(half, set.radius)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            both("after rebuild", &brute, &finder, &set.points, None)?;

            report.borrow_mut().cases += 1;
            Ok(())
        },
    )?;

    let strategy = (kinds(), 1..=config.max_points, any::<u8>(), any::<u64>());
    run_property(
        name,
        "thread independence",
        config.cases.min(12),
        strategy,
        |(kind, n, axes, seed)| {
            let set = PointSet::<R, D>::generate(kind, n, axes, seed);
            let lists: Vec<Result<NeighborList, Error>> = pools
                .iter()
                .map(|pool| {
                    let mut finder = make(set.domain);
                    let mut list = NeighborList::new();
                    pool.install(|| {
                        finder.build(&set.points, set.radius)?;
                        finder.fill(&set.points, &mut list)
                    })?;
                    Ok(list)
                })
                .collect();
            let first = lists[0]
                .as_ref()
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            for (list, threads) in lists[1..].iter().zip([2, 4]) {
                let list = list
                    .as_ref()
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert!(list == first, "{} threads differ from 1 thread", threads);
            }
            Ok(())
        },
    )?;

    check_input_errors::<R, N, D>(name, &make)?;
    Ok(report.into_inner())
}

fn check_input_errors<R: Real, N: NeighborSearch<R, D>, const D: usize>(
    name: &str,
    make: &impl Fn(Domain<R, D>) -> N,
) -> Result<(), PropertyFailure> {
    let fail = |detail: String| PropertyFailure {
        component: name.to_string(),
        property: "input errors",
        detail,
    };
    let good: Vec<Vector<R, D>> = (0..5)
        .map(|i| Vector::<R, D>::from_element(R::of(0.1 * i as f64)))
        .collect();
    let mut finder = make(Domain::unbounded());
    let mut list = NeighborList::new();
    if !matches!(finder.fill(&good, &mut list), Err(Error::NotBuilt)) {
        return Err(fail(
            "a fill before any build was not Error::NotBuilt".into(),
        ));
    }
    for bad in [f64::NAN, f64::INFINITY] {
        let mut points = good.clone();
        points[3][D - 1] = R::of(bad);
        match finder.build(&points, R::one()) {
            Err(Error::NonFinite { index: 3, .. }) => {}
            other => {
                return Err(fail(format!(
                    "a point with {bad} gave {other:?}, not NonFinite at 3"
                )));
            }
        }
        finder
            .build(&good, R::one())
            .map_err(|e| fail(e.to_string()))?;
        match finder.fill(&points, &mut list) {
            Err(Error::NonFinite { index: 3, .. }) => {}
            other => {
                return Err(fail(format!(
                    "a query with {bad} gave {other:?}, not NonFinite at 3"
                )));
            }
        }
    }
    for radius in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        if finder.build(&good, R::of(radius)).is_ok() {
            return Err(fail(format!("radius {radius} was accepted")));
        }
    }
    finder
        .build(&good, R::one())
        .map_err(|e| fail(e.to_string()))?;
    let mut radii = vec![R::one(); good.len()];
    radii[2] = R::of(2.0);
    if finder.fill_with_radii(&good, &radii, &mut list).is_ok() {
        return Err(fail(
            "a per-query radius above the built radius was accepted".into(),
        ));
    }
    radii[2] = R::zero();
    if finder.fill_with_radii(&good, &radii, &mut list).is_ok() {
        return Err(fail("a zero per-query radius was accepted".into()));
    }
    let unit = Domain::periodic(
        Vector::<R, D>::zeros(),
        Vector::<R, D>::from_element(R::one()),
    )
    .map_err(|e| fail(e.to_string()))?;
    let mut periodic = make(unit);
    match periodic.build(&good, R::of(0.75)) {
        Err(Error::RadiusExceedsHalfPeriod { .. }) => {}
        other => return Err(fail(format!("radius 0.75 in a unit period gave {other:?}"))),
    }
    let mut outside = good.clone();
    outside[1][0] = R::of(1.5);
    match periodic.build(&outside, R::of(0.25)) {
        Err(Error::OutsideDomain {
            index: 1, axis: 0, ..
        }) => {}
        other => return Err(fail(format!("a point outside the box gave {other:?}"))),
    }
    Ok(())
}
