//! Boundary models with the weakly compressible formulations: the hydrostatic tank,
//! Poiseuille flow, the boundary integral's renormalisation.

use sph_boundaries::{
    BoundaryIntegral, DummyParticles, GhostPressure, MirroredGhosts, Polyline, WallBox, WallSlip,
};
use sph_core::operators::ArtificialViscosity;
use sph_core::{
    Error, Kernel, SurfaceClosure, TangentialRenormalisation, Vector, WallContact, WallShear,
};
use sph_kernels::{QuinticSpline, WendlandC2};
use sph_schemes::{DeltaSph, Formulation, RiemannSph, Viscosity, Wcsph};
use sph_tests::{
    ChannelGeometry, CollapsingColumnConfig, CollapsingColumnReport, HydrostaticBounds,
    HydrostaticReport, HydrostaticTankConfig, PoiseuilleConfig, SlopedTankConfig,
    SlopedTankGeometry, SuiteError, TankGeometry, check_boundary_hydrostatic,
    lattice_gradient_moment, morris_lattice_response, run_collapsing_column, run_hydrostatic_tank,
    run_poiseuille, run_sloped_tank,
};

fn dummies<const D: usize>(tank: &TankGeometry<D>) -> Result<DummyParticles<f64, D>, Error> {
    let walls = WallBox::new(tank.lower, tank.upper)?.layers(tank.dx, tank.support)?;
    DummyParticles::fixed(walls, tank.dx.powi(D as i32))
}

fn mirrored<const D: usize>(
    pressure: GhostPressure,
) -> impl Fn(&TankGeometry<D>) -> Result<MirroredGhosts<f64, D>, Error> {
    move |tank| {
        let planes = WallBox::new(tank.lower, tank.upper)?.planes();
        MirroredGhosts::new(planes, tank.support, WallSlip::NoSlip, pressure)
    }
}

fn wcsph() -> Wcsph<f64> {
    Wcsph::new(Viscosity::Artificial(ArtificialViscosity::new(0.02, 0.0)))
}

fn delta_sph<const D: usize>() -> DeltaSph<f64, D> {
    DeltaSph::new(0.02).unwrap()
}

/// The tank for Wendland C2: `h = 1.8 dx` gives its support (2 h) the quintic's 3.6 dx at
/// `h = 1.2 dx`; at `h = 1.2 dx` (18 neighbours in 2D) WCSPH is unstable with either wall.
fn wendland(config: &HydrostaticTankConfig) -> HydrostaticTankConfig {
    HydrostaticTankConfig {
        h_over_dx: 1.8,
        ..*config
    }
}

/// The suite's coarse tank, H/dx = 22.
fn coarse_tank() -> HydrostaticTankConfig {
    HydrostaticTankConfig {
        rows: 22,
        ..HydrostaticTankConfig::default()
    }
}

/// The bounds the particle walls meet at H/dx = 22: the issue's, with the wall band at
/// 1.5 % and E_k/(M g H) at 2e-6.
fn coarse_bounds() -> HydrostaticBounds {
    HydrostaticBounds {
        wall_linf: 0.015,
        kinetic_floor: 2e-6,
        ..HydrostaticBounds::default()
    }
}

/// The boundary integral closed for the particles: the lattice-corrected wall terms and
/// the tangential moment renormalisation.
fn closed_integral(tank: &TankGeometry<2>) -> Result<BoundaryIntegral<f64, 2>, Error> {
    Ok(integral::<2>(tank)?
        .with_closure(SurfaceClosure::LatticeCorrected)
        .with_tangential(TangentialRenormalisation::ParticleMoment))
}

/// Every formulation with one boundary model and kernel; panics with the report of the
/// first combination that misses `bounds`.
fn every_formulation<K, B, M, const D: usize>(
    kernel: K,
    make: M,
    config: &HydrostaticTankConfig,
    bounds: &HydrostaticBounds,
) -> Vec<HydrostaticReport>
where
    K: Kernel<f64, D>,
    B: sph_core::BoundaryModel<f64, D>,
    M: Fn(&TankGeometry<D>) -> Result<B, Error>,
    DeltaSph<f64, D>: Formulation<f64, D>,
{
    let reports = [
        check_boundary_hydrostatic(wcsph(), kernel, &make, config, bounds),
        check_boundary_hydrostatic(delta_sph(), kernel, &make, config, bounds),
        check_boundary_hydrostatic(RiemannSph::new(), kernel, &make, config, bounds),
    ];
    reports
        .into_iter()
        .map(|r| {
            let r = r.unwrap_or_else(|e| panic!("{e}"));
            println!("{r}");
            r
        })
        .collect()
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn fixed_ghosts_hold_a_hydrostatic_tank() {
    // H/dx = 22 to keep the suite fast, both kernels.
    let (config, bounds) = (coarse_tank(), coarse_bounds());
    every_formulation::<_, _, _, 2>(QuinticSpline, dummies, &config, &bounds);
    every_formulation::<_, _, _, 2>(WendlandC2, dummies, &wendland(&config), &bounds);
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn mirrored_ghosts_hold_a_hydrostatic_tank() {
    let (config, bounds) = (coarse_tank(), coarse_bounds());
    {
        let pressure = GhostPressure::Hydrostatic;
        every_formulation::<_, _, _, 2>(QuinticSpline, mirrored(pressure), &config, &bounds);
        every_formulation::<_, _, _, 2>(
            WendlandC2,
            mirrored(pressure),
            &wendland(&config),
            &bounds,
        );
    }
}

fn channel_dummies(c: &ChannelGeometry) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = WallBox::new(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(c.length, c.width),
    )?
    .open(0)?
    .layers(c.dx, c.support)?;
    DummyParticles::fixed(walls, c.dx * c.dx)
}

fn channel_mirrored(c: &ChannelGeometry) -> Result<MirroredGhosts<f64, 2>, Error> {
    let planes = WallBox::new(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(c.length, c.width),
    )?
    .open(0)?
    .planes();
    MirroredGhosts::new(planes, c.support, WallSlip::NoSlip, GhostPressure::Copied)
}

fn integral<const D: usize>(tank: &TankGeometry<D>) -> Result<BoundaryIntegral<f64, D>, Error> {
    let surface = WallBox::new(tank.lower, tank.upper)?.surface_quadrature(tank.dx, 3)?;
    BoundaryIntegral::new(surface)
}

fn channel_integral(c: &ChannelGeometry) -> Result<BoundaryIntegral<f64, 2>, Error> {
    let surface = WallBox::new(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(c.length, c.width),
    )?
    .open(0)?
    .surface_quadrature(c.dx, 3)?;
    BoundaryIntegral::new(surface)
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn boundary_integral_in_the_hydrostatic_tank() {
    // The boundary integral does NOT meet the goals in the tank. Measured at H/dx = 22
    //, period-averaged: WCSPH interior 4.7 %, wall band 11 %, the first rows
    // disorder and come within dx/4.5 of the bottom; delta-SPH interior 0.18 %, wall band
    // 3.1 %; Riemann-SPH 0.63 % and 6.7 %. The cause, measured on the lattice: beside a plane
    // wall the discrete closure sum_j V_j grad W_ij + sum_s S_s W_is n_s is +4 % (first row)
    // and -3.5 % (second row) of |grad gamma|, and the symmetric pressure gradient multiplies
    // it by 2 p_i. What is asserted is what holds: delta-SPH keeps the interior within
    // 0.5 % and no particle crosses a wall with any formulation.
    // With the wall terms closed for the lattice (SurfaceClosure::LatticeCorrected, the
    // leading Euler-Maclaurin term of that error removed), measured the same day: WCSPH
    // interior 0.62 %, wall band 0.81 %, closest approach 0.46 dx; delta-SPH 0.027 %,
    // 1.2 %, 0.46 dx; Riemann-SPH 0.60 %, 5.1 %, 0.30 dx. Asserted: nobody within dx/4 of
    // a wall; WCSPH within 1 % / 1.5 %, delta-SPH within 0.2 % / 2 %. (At H/dx = 45,
    // MODELS.md: delta-SPH 0.067 % / 0.96 %, inside the 0.5 % / 1 %; E_k/(M g H)
    // 2.2e-6 misses its 1e-6; the tangential moment, below, removes that.)
    let config = coarse_tank();
    let reports = [
        sph_tests::run_hydrostatic_tank(wcsph(), QuinticSpline, integral::<2>, &config).unwrap(),
        sph_tests::run_hydrostatic_tank(delta_sph::<2>(), QuinticSpline, integral::<2>, &config)
            .unwrap(),
        sph_tests::run_hydrostatic_tank(RiemannSph::new(), QuinticSpline, integral::<2>, &config)
            .unwrap(),
    ];
    for r in &reports {
        println!("{r}");
        assert!(r.min_wall_distance > 0.0, "a particle crossed a wall: {r}");
    }
    assert!(reports[1].mean_linf < 0.005, "{}", reports[1]);
    let lattice = |tank: &TankGeometry<2>| {
        Ok(integral::<2>(tank)?.with_closure(SurfaceClosure::LatticeCorrected))
    };
    let corrected = [
        sph_tests::run_hydrostatic_tank(wcsph(), QuinticSpline, lattice, &config).unwrap(),
        sph_tests::run_hydrostatic_tank(delta_sph::<2>(), QuinticSpline, lattice, &config).unwrap(),
        sph_tests::run_hydrostatic_tank(RiemannSph::new(), QuinticSpline, lattice, &config)
            .unwrap(),
    ];
    let dx = 0.9 / config.rows as f64;
    for r in &corrected {
        println!("{r}");
        assert!(
            r.min_wall_distance > 0.25 * dx,
            "closer than dx/4 to a wall: {r}"
        );
    }
    // The kinetic-energy floor, and what removes it. With the lattice-corrected closure
    // E_k/(M g H) grows in time (3.1e-6 at t = 1.5, 5.4e-6 at 2, 1.5e-5 at 4, delta-SPH):
    // the column beside each side wall settles 0.43 dx from it, where its particles'
    // vertical moment differs from gamma_i, and sinks. Renormalising the gradient along
    // the walls by that moment (TangentialRenormalisation::ParticleMoment) carries it:
    // measured 1.27e-6 at t = 2 and 1.9e-6 at t = 4. Asserted: at least three times less.
    let moment =
        sph_tests::run_hydrostatic_tank(delta_sph::<2>(), QuinticSpline, closed_integral, &config)
            .unwrap();
    println!("{moment}");
    for (r, interior, wall) in [
        (&corrected[0], 0.01, 0.015),
        (&corrected[1], 0.002, 0.02),
        (&moment, 0.002, 0.02),
    ] {
        assert!(
            r.mean_linf < interior && r.mean_wall_linf < wall,
            "interior {:.3} % (bound {:.1} %), wall band {:.3} % (bound {:.1} %): {r}",
            100.0 * r.mean_linf,
            100.0 * interior,
            100.0 * r.mean_wall_linf,
            100.0 * wall
        );
    }
    assert!(
        moment.min_wall_distance > 0.25 * dx
            && moment.kinetic_floor < corrected[1].kinetic_floor / 3.0,
        "E_k/(M g H) {:.2e} with the tangential moment against {:.2e} without (expected a third or less): {moment}",
        moment.kinetic_floor,
        corrected[1].kinetic_floor
    );
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn boundary_integral_holds_the_tank_with_wendland_c2() {
    // The cross product's second kernel (h = 1.8 dx, the quintic's support), H/dx = 22,
    // the lattice-corrected closure with the tangential moment. Measured,
    // period-averaged interior / wall band / E_k/(M g H) / closest approach: WCSPH 0.33 % /
    // 0.51 % / 1.8e-6 / 0.45 dx, delta-SPH 0.24 % / 1.46 % / 1.2e-6 / 0.43 dx, Riemann-SPH
    // 0.66 % / 5.5 % / 1.6e-5 / 0.31 dx. WCSPH and delta-SPH are held to the bounds the
    // particle walls meet at this resolution (interior 0.5 %, wall band 1.5 %, E_k 2e-6);
    // Riemann-SPH, whose wall band misses them with every closure, only to staying inside.
    let (config, bounds) = (wendland(&coarse_tank()), coarse_bounds());
    for r in [
        check_boundary_hydrostatic(wcsph(), WendlandC2, closed_integral, &config, &bounds),
        check_boundary_hydrostatic(
            delta_sph::<2>(),
            WendlandC2,
            closed_integral,
            &config,
            &bounds,
        ),
    ] {
        println!("{}", r.unwrap_or_else(|e| panic!("{e}")));
    }
    let riemann =
        sph_tests::run_hydrostatic_tank(RiemannSph::new(), WendlandC2, closed_integral, &config)
            .unwrap();
    println!("{riemann}");
    let dx = 0.9 / config.rows as f64;
    assert!(
        riemann.min_wall_distance > 0.25 * dx,
        "closer than dx/4 to a wall: {riemann}"
    );
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn boundary_integral_meets_the_hydrostatic_goals_at_h_over_dx_45() {
    // The resolution and goals (interior 0.5 %, wall band 1 %, E_k/(M g H) 1e-6 by
    // t = 2, nobody within dx/4 of a wall), delta-SPH, with the wall terms closed for the
    // lattice and the gradient renormalised along the walls by the particles' moment.
    // Measured: interior 0.041 %, wall band 0.989 %, E_k/(M g H) 3.8e-7,
    // closest approach 0.45 dx. Without the tangential renormalisation E_k/(M g H) is
    // 2.2e-6 (MODELS.md).
    let report = check_boundary_hydrostatic(
        delta_sph::<2>(),
        QuinticSpline,
        closed_integral,
        &HydrostaticTankConfig::default(),
        &HydrostaticBounds::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    println!("{report}");
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn no_slip_walls_drive_poiseuille_flow() {
    // Morris, Fox & Zhu (1997): 40 particles across, WCSPH with their viscous term,
    // quintic spline at h = dx. Two corrections of the paper's setup are needed to meet the
    // issue's 0.2 % steady goal, and each is checked here against the alternative:
    //
    // 1. With the paper's eta^2 = 0.01 h^2 the operator itself answers a lattice Laplacian
    //    0.6 % low (computed), so the steady flow runs that much fast whatever the wall.
    //    The walls are held to the goals with eta^2 = 1e-4 h^2 (bias 0.07 %), and a pair of
    //    runs at 20 across checks the explanation: the centreline errors differ by the
    //    difference of the computed biases.
    // 2. The boundary integral's wall shear as Ferrand et al. (2013) give it is closed
    //    against the kernel integral, not the particle sums: the steady profile runs
    //    0.43 % slow at 40 across, 0.73 % at 20 (a slip, first order in dx). Closed against
    //    the particles (WallShear::ParticleClosed) it is 0.06 %, 0.03 %; the 20-across pair
    //    checks that the closure is what removes it.
    //
    // Measured (errors against the series interpolated quadratically, steady
    // and worst start-up): fixed ghosts 0.126 % and 0.125 %, mirrored 0.079 % and 0.080 %,
    // boundary integral (closed) 0.058 % and 0.059 %. At h = 1.2 dx fixed ghosts miss the
    // goal: 0.207 % (PoiseuilleConfig's doc).
    // The flow is uniform along x, so the row averages do not depend on the periodic
    // length once it exceeds twice the support (3 dx at h = dx): 8 dx.
    let config = PoiseuilleConfig {
        along: 8,
        ..PoiseuilleConfig::default()
    };
    let (paper, small) = (0.01, 1e-4);
    let bias = |regularisation| {
        1.0 / morris_lattice_response(QuinticSpline, config.h_over_dx, regularisation) - 1.0
    };
    let morris = |regularisation| {
        Wcsph::new(Viscosity::Morris {
            mu: 1e-3,
            regularisation,
        })
    };
    let closed =
        |c: &ChannelGeometry| Ok(channel_integral(c)?.with_wall_shear(WallShear::ParticleClosed));
    let reports = [
        run_poiseuille(morris(small), QuinticSpline, channel_dummies, &config).unwrap(),
        run_poiseuille(morris(small), QuinticSpline, channel_mirrored, &config).unwrap(),
        run_poiseuille(morris(small), QuinticSpline, closed, &config).unwrap(),
    ];
    // The checks of the explanations run at 20 across (an eighth of the cost): the
    // operator bias depends on h/dx alone, and both runs of a pair share the resolution.
    let coarse = PoiseuilleConfig {
        across: 20,
        ..config
    };
    let paper_mirrored =
        run_poiseuille(morris(paper), QuinticSpline, channel_mirrored, &coarse).unwrap();
    let small_mirrored =
        run_poiseuille(morris(small), QuinticSpline, channel_mirrored, &coarse).unwrap();
    let ferrand = run_poiseuille(morris(small), QuinticSpline, channel_integral, &coarse).unwrap();
    let closed_coarse = run_poiseuille(morris(small), QuinticSpline, closed, &coarse).unwrap();
    println!(
        "Morris operator bias on u_max: {:.3} % (eta^2 = 0.01 h^2), {:.3} % (1e-4 h^2)",
        100.0 * bias(paper),
        100.0 * bias(small)
    );
    for r in &reports {
        println!("{r}");
    }
    println!("20 across, mirrored, eta^2 = 0.01 h^2: {paper_mirrored}");
    println!("20 across, mirrored, eta^2 = 1e-4 h^2: {small_mirrored}");
    println!("20 across, boundary integral, Ferrand's wall shear: {ferrand}");
    println!("20 across, boundary integral, closed wall shear: {closed_coarse}");
    assert!(
        (0.004..0.012).contains(&bias(paper)) && bias(small).abs() < 0.001,
        "Morris lattice bias {:.4} (0.01), {:.4} (1e-4)",
        bias(paper),
        bias(small)
    );
    let shift = paper_mirrored.centre() - small_mirrored.centre();
    let expected = bias(paper) - bias(small);
    assert!(
        (shift - expected).abs() < 0.0005,
        "the paper's eta moves the centreline error by {:.3} %, the computed bias by {:.3} %",
        100.0 * shift,
        100.0 * expected
    );
    assert!(
        ferrand.centre() < -0.005 && closed_coarse.steady < ferrand.steady / 5.0,
        "Ferrand's wall shear: steady {:.3} % (centreline {:+.3} %, expected below -0.5 %); closed: {:.3} % (expected below a fifth)",
        100.0 * ferrand.steady,
        100.0 * ferrand.centre(),
        100.0 * closed_coarse.steady
    );
    for r in &reports {
        assert!(
            r.steady < 0.002,
            "steady error {:.3} % (goal 0.2 %): {r}",
            100.0 * r.steady
        );
        assert!(
            r.worst_start_up() < 0.005,
            "start-up error {:.3} % (goal 0.5 %): {r}",
            100.0 * r.worst_start_up()
        );
    }
}

/// `gamma_i` of the boundary integral over `surface` at `points` (smoothing length `h`,
/// quintic spline, particle spacing 0.1), from one rate evaluation.
fn gamma_at<const D: usize>(
    points: &[Vector<f64, D>],
    surface: sph_boundaries::SurfaceQuadrature<f64, D>,
    h: f64,
    closure: SurfaceClosure,
) -> Vec<f64>
where
    Wcsph<f64>: Formulation<f64, D>,
{
    let particles = sph_tests::particles_at(points.to_vec(), 0.1, 1.0, h).unwrap();
    let eos = sph_core::EquationOfState::cole(1.0, 10.0).unwrap();
    let mut sim = sph_schemes::SimulationBuilder::new(particles, wcsph(), eos)
        .kernel(QuinticSpline)
        .boundary(
            BoundaryIntegral::new(surface)
                .unwrap()
                .with_closure(closure),
        )
        .reorder_interval(None)
        .build()
        .unwrap();
    sim.rates().unwrap();
    sim.boundary().gamma().to_vec()
}

/// `gamma_i` of the boundary integral against a brute-force integral of the kernel over the
/// fluid side of a unit box, for points at several depths below a face and near a corner.
#[test]
fn boundary_integral_gamma_matches_the_kernel_volume_in_2d() {
    let h = 0.03;
    let kernel = QuinticSpline;
    let support = Kernel::<f64, 2>::support_radius(&kernel, h);
    // Negative depths are beyond the walls (a particle that crossed one), where gamma
    // falls from 1/2 to 0 a support away.
    let points: Vec<Vector<f64, 2>> = [0.0, 0.1, 0.25, 0.5, 0.75, 1.0, 1.2, -0.1, -0.5]
        .iter()
        .flat_map(|&d| {
            [
                Vector::<f64, 2>::new(0.5, d * support + 1e-9),
                Vector::<f64, 2>::new(d * support + 1e-9, d * support + 1e-9),
            ]
        })
        .collect();
    let surface = WallBox::new(Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(1.0, 1.0))
        .unwrap()
        .surface_quadrature(0.25 * h, 3)
        .unwrap();
    let gamma = gamma_at(&points, surface, h, SurfaceClosure::Exact);
    // Midpoint rule on a grid of spacing h/200 over the part of the support inside the box.
    let cells = 1200;
    let step = 2.0 * support / cells as f64;
    for (x, &g) in points.iter().zip(&gamma) {
        let mut exact = 0.0;
        for a in 0..cells {
            for b in 0..cells {
                let y = Vector::<f64, 2>::new(
                    x[0] - support + (a as f64 + 0.5) * step,
                    x[1] - support + (b as f64 + 0.5) * step,
                );
                if (0..2).all(|k| (0.0..=1.0).contains(&y[k])) {
                    exact += Kernel::<f64, 2>::w(&kernel, (x - y).norm(), h) * step * step;
                }
            }
        }
        assert!(
            (g - exact).abs() < 2e-4,
            "gamma at {:?}: {g:.6}, brute force {exact:.6}",
            x.as_slice()
        );
    }
    assert!((gamma[0] - 0.5).abs() < 1e-3, "on a face: {}", gamma[0]);
    assert!((gamma[1] - 0.25).abs() < 1e-3, "in a corner: {}", gamma[1]);
}

/// The largest `|sum_j V_j W_ij + 1 - gamma_i - 1|` over a particle lattice filling a box
/// (spacing 0.1, last rows 0.05 from the walls, quintic spline at `h = 1.2 dx`): what
/// the projection schemes read as the rest-state density error, `rho_i / rho0 - 1`.
fn lattice_density_error<const D: usize>(closure: SurfaceClosure) -> f64
where
    Wcsph<f64>: Formulation<f64, D>,
{
    let dx = 0.1;
    let h = 1.2 * dx;
    let points = sph_tests::lattice_points([10; D], dx);
    let surface = WallBox::new(Vector::<f64, D>::zeros(), Vector::<f64, D>::repeat(1.0))
        .unwrap()
        .surface_quadrature(dx, if D == 3 { 3 } else { 2 })
        .unwrap();
    let gamma = gamma_at(&points, surface, h, closure);
    let kernel = QuinticSpline;
    points
        .iter()
        .zip(&gamma)
        .map(|(x, g)| {
            let fluid: f64 = points
                .iter()
                .map(|y| Kernel::<f64, D>::w(&kernel, (x - y).norm(), h) * dx.powi(D as i32))
                .sum();
            (fluid - g).abs()
        })
        .fold(0.0, f64::max)
}

/// The lattice closure leaves the rest lattice at its rest density to about 0.2 % at the
/// faces, edges and corners of a box, where the exact wall terms leave it 1.2-2 % dense.
#[test]
fn lattice_corrected_closure_keeps_a_wall_lattice_at_rest_density() {
    for (d, exact, corrected) in [
        (
            2,
            lattice_density_error::<2>(SurfaceClosure::Exact),
            lattice_density_error::<2>(SurfaceClosure::LatticeCorrected),
        ),
        (
            3,
            lattice_density_error::<3>(SurfaceClosure::Exact),
            lattice_density_error::<3>(SurfaceClosure::LatticeCorrected),
        ),
    ] {
        println!("{d}D: largest rest density error, exact {exact:.4}, corrected {corrected:.4}");
        assert!(exact > 0.01, "{d}D exact closure: {exact:.4}");
        assert!(corrected < 0.003, "{d}D corrected closure: {corrected:.4}");
    }
}

fn slope_dummies(tank: &SlopedTankGeometry) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = Polyline::new(tank.vertices.clone())?.layers(
        Vector::<f64, 2>::zeros(),
        tank.dx,
        tank.support,
    )?;
    DummyParticles::fixed(walls, tank.dx * tank.dx)
}

fn slope_mirrored(tank: &SlopedTankGeometry) -> Result<MirroredGhosts<f64, 2>, Error> {
    let planes = Polyline::new(tank.vertices.clone())?.planes();
    MirroredGhosts::new(
        planes,
        tank.support,
        WallSlip::NoSlip,
        GhostPressure::Hydrostatic,
    )
}

fn slope_integral(tank: &SlopedTankGeometry) -> Result<BoundaryIntegral<f64, 2>, Error> {
    let surface = Polyline::new(tank.vertices.clone())?.surface_quadrature(tank.dx, 3)?;
    BoundaryIntegral::new(surface)
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn still_water_settles_beside_a_sloped_wall() {
    // H/dx = 20 (SlopedTankConfig's default), delta-SPH, t = 2. Fixed ghosts fill the wall
    // region on the fluid's lattice behind the polyline, corners included. Mirrored ghosts
    // let particles reach the wall (their image repulsion fades as a particle nears the
    // wall, and particles arrive along the slope), so they are reported, not held to the
    // bound. At H/dx = 14 the same checks pass at a fifth of the cost; the printed reports
    // give the closest approaches and kinetic-energy floors.
    let config = SlopedTankConfig::default();
    let fixed = run_sloped_tank(delta_sph::<2>(), QuinticSpline, slope_dummies, &config).unwrap();
    let mirrored =
        run_sloped_tank(delta_sph::<2>(), QuinticSpline, slope_mirrored, &config).unwrap();
    let integral =
        run_sloped_tank(delta_sph::<2>(), QuinticSpline, slope_integral, &config).unwrap();
    for r in [&fixed, &mirrored, &integral] {
        println!("{r}");
    }
    for r in [&fixed, &integral] {
        assert!(r.min_wall_distance > 0.1, "penetration: {r}");
        assert!(r.kinetic_floor < 1e-3, "not settling: {r}");
    }
    for r in [&fixed, &mirrored, &integral] {
        assert!(
            r.max_height_above_surface < 1.0,
            "a particle above the water: {r}"
        );
    }
}

/// Fixed ghosts and mirrored ghosts (hydrostatic pressure) with delta-SPH and the quintic
/// spline, held to `bounds`; prints both reports and returns them in that order.
fn particle_walls_with_delta_sph<const D: usize>(
    config: &HydrostaticTankConfig,
    bounds: &HydrostaticBounds,
) -> [HydrostaticReport; 2]
where
    DeltaSph<f64, D>: Formulation<f64, D>,
{
    let fixed = check_boundary_hydrostatic(
        delta_sph::<D>(),
        QuinticSpline,
        dummies::<D>,
        config,
        bounds,
    );
    let mirrored = check_boundary_hydrostatic(
        delta_sph::<D>(),
        QuinticSpline,
        mirrored::<D>(GhostPressure::Hydrostatic),
        config,
        bounds,
    );
    [fixed, mirrored].map(|r| {
        let r = r.unwrap_or_else(|e| panic!("{e}"));
        println!("{r}");
        r
    })
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn boundary_models_meet_the_hydrostatic_goals_at_h_over_dx_45() {
    // The resolution, once per particle model, with delta-SPH. The bounds (interior
    // 0.5 %, wall band 1 %, E_k/(M g H) 1e-6) are on the pressure averaged over whole
    // periods of the column's ringing; the end-state errors, which carry that ringing
    // (about 1 % at this resolution, growing with resolution as the schemes' dissipation
    // falls), are printed beside them.
    let config = HydrostaticTankConfig::default();
    let bounds = HydrostaticBounds::default();
    let [fixed, _] = particle_walls_with_delta_sph::<2>(&config, &bounds);

    // What is left of the interior error is a pressure gradient off by about 1 / M - 1,
    // with M the quintic spline's gradient moment on the lattice: 0.99938 at h = 1.2 dx, so
    // the gradient is too steep, the same at H/dx = 22 and 45 (zeroth order in dx at a
    // fixed h / dx); 1.00061 at h = 1.3 dx, so there it is too shallow by as much. The
    // column's compression (up to 1 % at the floor) shortens the vertical spacing, which
    // moves the moment by up to 17 % of 1 - M (computed on the compressed lattice), hence
    // the bands.
    let lattice = |h_over_dx| 1.0 / lattice_gradient_moment(QuinticSpline, h_over_dx) - 1.0;
    let coarse = |h_over_dx| {
        let tank = HydrostaticTankConfig {
            h_over_dx,
            ..coarse_tank()
        };
        let r = run_hydrostatic_tank(delta_sph::<2>(), QuinticSpline, dummies::<2>, &tank)
            .unwrap_or_else(|e| panic!("{e}"));
        println!("{r}");
        r.mean_fit.gradient_excess
    };
    let (at_22, at_45) = (coarse(config.h_over_dx), fixed.mean_fit.gradient_excess);
    let (wider, expected, expected_wider) = (coarse(1.3), lattice(config.h_over_dx), lattice(1.3));
    println!(
        "gradient excess of the averaged pressure, fixed ghosts + delta-SPH: h = 1.2 dx {at_22:.3e} at H/dx = 22, {at_45:.3e} at 45 (1 / M - 1 = {expected:.3e}); h = 1.3 dx {wider:.3e} at 22 (1 / M - 1 = {expected_wider:.3e})"
    );
    for (h_over_dx, measured, expected) in [(1.2, at_22, expected), (1.3, wider, expected_wider)] {
        assert!(
            (0.6..1.3).contains(&(measured / expected)),
            "at h = {h_over_dx} dx, H/dx = 22, the gradient excess {measured:.3e} is not the lattice's 1 / M - 1 = {expected:.3e}"
        );
    }
    assert!(
        (0.8..1.25).contains(&(at_45 / at_22)),
        "the gradient excess changed with dx at a fixed h / dx: {at_22:.3e} at H/dx = 22, {at_45:.3e} at 45"
    );
}

/// The 3D counterpart: triangles with the Van Oosterom-Strackee solid angle, at a face, an
/// edge and a corner of a unit box, inside and beyond the walls.
#[test]
fn boundary_integral_gamma_matches_the_kernel_volume_in_3d() {
    let h = 0.05;
    let kernel = QuinticSpline;
    let support = Kernel::<f64, 3>::support_radius(&kernel, h);
    let points: Vec<Vector<f64, 3>> = [0.05, 0.3, 0.6, 1.1, -0.05, -0.3]
        .iter()
        .flat_map(|&d| {
            let d = d * support;
            [
                Vector::<f64, 3>::new(0.5, 0.5, d),
                Vector::<f64, 3>::new(0.5, d, d),
                Vector::<f64, 3>::new(d, d, d),
            ]
        })
        .collect();
    let surface = WallBox::new(Vector::<f64, 3>::zeros(), Vector::<f64, 3>::repeat(1.0))
        .unwrap()
        .surface_quadrature(0.5 * h, 3)
        .unwrap();
    let gamma = gamma_at(&points, surface, h, SurfaceClosure::Exact);
    let cells = 120;
    let step = 2.0 * support / cells as f64;
    for (x, &g) in points.iter().zip(&gamma) {
        let mut exact = 0.0;
        for a in 0..cells {
            for b in 0..cells {
                for c in 0..cells {
                    let y = x - Vector::<f64, 3>::repeat(support)
                        + Vector::<f64, 3>::new(a as f64 + 0.5, b as f64 + 0.5, c as f64 + 0.5)
                            * step;
                    if (0..3).all(|k| (0.0..=1.0).contains(&y[k])) {
                        exact += Kernel::<f64, 3>::w(&kernel, (x - y).norm(), h) * step.powi(3);
                    }
                }
            }
        }
        assert!(
            (g - exact).abs() < 2e-3,
            "gamma at {:?}: {g:.6}, brute force {exact:.6}",
            x.as_slice()
        );
    }
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn particle_walls_hold_a_hydrostatic_tank_in_3d() {
    // The 3D variant: a 2 x 0.5 tank (x, y), water depth 0.9 along z, H/dx = 12 to fit the
    // suite's budget, delta-SPH, quintic spline; fixed ghosts on every face, mirrored ghosts
    // with edge and corner images (up to 7 per corner particle).
    let config = HydrostaticTankConfig {
        rows: 12,
        ..HydrostaticTankConfig::default()
    };
    let bounds = HydrostaticBounds {
        wall_linf: 0.015,
        kinetic_floor: 2e-6,
        ..HydrostaticBounds::default()
    };
    particle_walls_with_delta_sph::<3>(&config, &bounds);
}

#[test]
fn boundary_models_give_bit_identical_results_for_1_and_2_threads() {
    // A short, coarse tank (t = 0.6, mid-ramp, everything moving): every figure of the
    // report, computed from the whole state, must agree to the bit. Large enough that the
    // pair passes split into tasks (below two tasks' worth a pass runs on one thread).
    let config = HydrostaticTankConfig {
        rows: 16,
        end_time: 0.6,
        ..HydrostaticTankConfig::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            [
                sph_tests::run_hydrostatic_tank(wcsph(), QuinticSpline, dummies::<2>, &config),
                sph_tests::run_hydrostatic_tank(
                    wcsph(),
                    QuinticSpline,
                    mirrored::<2>(GhostPressure::Hydrostatic),
                    &config,
                ),
                sph_tests::run_hydrostatic_tank(wcsph(), QuinticSpline, integral::<2>, &config),
            ]
            .map(|r| r.unwrap())
        })
    };
    let (one, two) = (run(1), run(2));
    for (a, b) in one.iter().zip(&two) {
        assert!(
            a.particles >= 2 * sph_core::parallel::PARTICLES_PER_TASK,
            "{} particles: too few to split a pass",
            a.particles
        );
        assert_eq!(a, b, "1 thread: {a}\n2 threads: {b}");
    }
}

/// A particle carried through a mirror is replaced by its image: across a face, across
/// both faces at a corner, and not at all inside the fluid or behind a bounded segment's
/// ends.
#[test]
fn mirrored_ghosts_swap_a_particle_carried_through_a_wall_with_its_image() {
    use sph_core::BoundaryModel;
    let planes = WallBox::new(Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(1.0, 1.0))
        .unwrap()
        .planes();
    let ghosts = MirroredGhosts::new(planes, 0.1, WallSlip::NoSlip, GhostPressure::Copied).unwrap();
    let v = Vector::<f64, 2>::new(-1.0, -2.0);
    let face = ghosts.confine(&Vector::<f64, 2>::new(0.5, -0.02), &v);
    assert_eq!(
        face,
        Some((
            Vector::<f64, 2>::new(0.5, 0.02),
            Vector::<f64, 2>::new(-1.0, 2.0)
        ))
    );
    let (x, u) = ghosts
        .confine(&Vector::<f64, 2>::new(-0.01, -0.02), &v)
        .expect("a particle behind a corner has an image");
    assert!(
        (x - Vector::<f64, 2>::new(0.01, 0.02)).norm() < 1e-15 && u == -v,
        "corner image {x:?}, {u:?}"
    );
    assert_eq!(ghosts.confine(&Vector::<f64, 2>::new(0.5, 0.02), &v), None);
    // Beyond the reach of the ghosts the particle is not the fluid's: it is left alone.
    assert_eq!(ghosts.confine(&Vector::<f64, 2>::new(0.5, -0.2), &v), None);
    let segment = Polyline::new(vec![
        Vector::<f64, 2>::new(0.0, 0.0),
        Vector::<f64, 2>::new(1.0, 0.0),
    ])
    .unwrap()
    .segment_planes();
    let bounded =
        MirroredGhosts::new(segment, 0.1, WallSlip::NoSlip, GhostPressure::Copied).unwrap();
    assert_eq!(
        bounded.confine(&Vector::<f64, 2>::new(1.05, -0.02), &v),
        None
    );
    assert!(
        bounded
            .confine(&Vector::<f64, 2>::new(0.95, -0.02), &v)
            .is_some()
    );
}

/// Mirrored ghosts' slip options on a uniform stream along a periodic channel with the
/// Morris viscous term: free slip exerts no shear on it, no slip brakes it.
#[test]
fn mirrored_ghosts_free_slip_leaves_a_uniform_stream_alone() {
    use sph_schemes::SimulationBuilder;
    let (dx, across, along) = (0.05, 20, 12);
    let (u0, nu) = (0.1, 1e-2);
    let run = |slip: WallSlip| {
        let mut particles = sph_tests::particles_at(
            sph_tests::lattice_points([along, across], dx),
            dx,
            1.0,
            1.2 * dx,
        )
        .unwrap();
        particles.v_mut().fill(Vector::<f64, 2>::new(u0, 0.0));
        let (length, width) = (along as f64 * dx, across as f64 * dx);
        let planes = WallBox::new(
            Vector::<f64, 2>::zeros(),
            Vector::<f64, 2>::new(length, width),
        )
        .unwrap()
        .open(0)
        .unwrap()
        .planes();
        let support = 3.0 * 1.2 * dx;
        let ghosts = MirroredGhosts::new(planes, support, slip, GhostPressure::Copied).unwrap();
        let domain = periodic_along_x(length);
        let eos = sph_core::EquationOfState::cole(1.0, 10.0 * u0).unwrap();
        let mut sim = SimulationBuilder::new(particles, Wcsph::new(Viscosity::morris(nu)), eos)
            .kernel(QuinticSpline)
            .finder(sph_neighbors::CellGrid::new(domain))
            .boundary(ghosts)
            .build()
            .unwrap();
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let v = sim.particles().v();
        let mean = v.iter().map(|v| v[0]).sum::<f64>() / v.len() as f64;
        let spread = v
            .iter()
            .map(|v| (v[0] - u0).abs().max(v[1].abs()))
            .fold(0.0, f64::max);
        (mean, spread, sim.time())
    };
    let (free_mean, free_spread, t) = run(WallSlip::FreeSlip);
    let (no_slip_mean, _, _) = run(WallSlip::NoSlip);
    println!(
        "uniform stream u0 = {u0} after t = {t:.4}: free slip mean {free_mean:.15}, max deviation {free_spread:.2e}; no slip mean {no_slip_mean:.6}"
    );
    assert!(
        free_spread < 1e-12 * u0.max(1.0),
        "free slip disturbed the stream: {free_spread:e}"
    );
    assert!(
        no_slip_mean < 0.99 * u0,
        "no slip did not brake the stream: {no_slip_mean}"
    );
}

/// A unit cube given as an in-memory triangle mesh (12 triangles) gives the boundary
/// integral the same `gamma` as the box's own faces, and its normals point out of the fluid.
#[test]
fn a_triangle_mesh_cube_matches_the_wall_box() {
    use sph_boundaries::TriangleMesh;
    let corner =
        |k: u32| Vector::<f64, 3>::new((k & 1) as f64, ((k >> 1) & 1) as f64, (k >> 2) as f64);
    let vertices: Vec<_> = (0..8).map(corner).collect();
    let centre = Vector::<f64, 3>::repeat(0.5);
    let mut triangles = Vec::new();
    for axis in 0..3u32 {
        for side in 0..2u32 {
            // The face's four corners in cyclic order.
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let at = |a: u32, b: u32| (side << axis) | (a << u) | (b << v);
            let quad = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)];
            for [a, b, c] in [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]] {
                let (pa, pb, pc) = (
                    vertices[a as usize],
                    vertices[b as usize],
                    vertices[c as usize],
                );
                let n = (pb - pa).cross(&(pc - pa));
                let outward = n.dot(&((pa + pb + pc) / 3.0 - centre)) > 0.0;
                triangles.push(if outward { [a, b, c] } else { [a, c, b] });
            }
        }
    }
    let mesh = TriangleMesh::new(vertices, triangles).unwrap();
    for t in 0..12 {
        let [a, b, c] = mesh.triangles()[t].map(|k| mesh.vertices()[k as usize]);
        assert!(
            mesh.normal(t).dot(&((a + b + c) / 3.0 - centre)) > 0.0,
            "triangle {t}"
        );
    }
    // The two halves of each face give one mirror plane: the box's six.
    let planes = mesh.planes();
    let box_planes = WallBox::new(Vector::<f64, 3>::zeros(), Vector::<f64, 3>::repeat(1.0))
        .unwrap()
        .planes();
    assert_eq!(planes.len(), box_planes.len(), "distinct mesh planes");
    for p in &box_planes {
        let found = planes
            .iter()
            .any(|q| (q.normal() - p.normal()).norm() < 1e-12 && q.depth(&p.point()).abs() < 1e-12);
        assert!(found, "box plane {:?} among the mesh's", p.normal());
    }
    let h = 0.05;
    let mesh_surface = mesh.surface_quadrature(0.5 * h).unwrap();
    assert!(
        (mesh_surface.measure() - 6.0).abs() < 1e-9,
        "area {}",
        mesh_surface.measure()
    );
    let points: Vec<Vector<f64, 3>> = [0.02, 0.05, 0.1]
        .iter()
        .flat_map(|&d| {
            [
                Vector::<f64, 3>::new(0.37, 0.61, d),
                Vector::<f64, 3>::new(d, d, 0.5),
                Vector::<f64, 3>::repeat(d),
            ]
        })
        .collect();
    let gamma_of = |surface| gamma_at(&points, surface, h, SurfaceClosure::Exact);
    let from_mesh = gamma_of(mesh_surface);
    let from_box = gamma_of(
        WallBox::new(Vector::<f64, 3>::zeros(), Vector::<f64, 3>::repeat(1.0))
            .unwrap()
            .surface_quadrature(0.5 * h, 3)
            .unwrap(),
    );
    for (m, b) in from_mesh.iter().zip(&from_box) {
        assert!((m - b).abs() < 2e-4, "mesh {m:.6}, box {b:.6}");
    }
}

/// Couette flow with a moving wall: the top plate's dummy particles slide at `U` along a
/// periodic channel, the bottom ones stay, Morris viscosity; the steady profile is linear,
/// `u = U y / L`, which the Morris operator reproduces without the bias it has on curved
/// profiles.
/// A sliding lid (the driven cavity's) stays where it is while it drags the fluid: after
/// 0.5 lid-units of time on a 20 x 20 cavity at Re = 100 the top row runs along the lid and
/// the bottom row is nearly still, and the wall particles have not moved.
#[test]
fn a_sliding_lid_drags_the_fluid_and_stays_in_place() {
    use sph_core::BoundaryModel;
    use sph_schemes::SimulationBuilder;
    let (n, rho0, mu) = (20usize, 1.0, 0.01);
    let dx = 1.0 / n as f64;
    let h = dx;
    let particles =
        sph_tests::particles_at(sph_tests::lattice_points([n, n], dx), dx, rho0, h).unwrap();
    let walls = WallBox::new(Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(1.0, 1.0))
        .unwrap()
        .layers(dx, 3.0 * h)
        .unwrap();
    let velocity: Vec<_> = walls
        .iter()
        .map(|x| Vector::<f64, 2>::new(if x[1] > 1.0 { 1.0 } else { 0.0 }, 0.0))
        .collect();
    let lid = DummyParticles::sliding(walls.clone(), dx * dx, velocity).unwrap();
    let eos = sph_core::EquationOfState::cole(rho0, 10.0).unwrap();
    let mut sim = SimulationBuilder::new(particles, Wcsph::new(Viscosity::morris(mu)), eos)
        .kernel(QuinticSpline)
        .boundary(lid)
        .build()
        .unwrap();
    sim.run_until(0.5, |_| {}).unwrap();
    assert_eq!(
        sim.boundary().positions(),
        walls.as_slice(),
        "a sliding wall's particles moved"
    );
    let row_mean = |row: usize| {
        let p = sim.particles();
        let (sum, count) = p
            .x()
            .iter()
            .zip(p.v())
            .filter(|(x, _)| ((x[1] / dx).floor() as usize) == row)
            .fold((0.0, 0), |(s, c), (_, v)| (s + v[0], c + 1));
        sum / count as f64
    };
    let (top, bottom) = (row_mean(n - 1), row_mean(0));
    println!("mean u: top row {top:.4}, bottom row {bottom:.4}");
    // The top row sits dx/2 below a lid at speed 1; by t = 0.5 the viscous layer
    // (sqrt(nu t) = 0.07, 1.4 dx) carries it at about half the lid's speed.
    assert!(
        (0.2..0.9).contains(&top) && bottom.abs() < 0.05,
        "top row {top:.4} (expected 0.2 to 0.9), bottom row {bottom:.4} (expected about 0)"
    );
}

/// A 2D domain periodic along x over `[0, length)`, unbounded along y.
fn periodic_along_x(length: f64) -> sph_core::Domain<f64, 2> {
    use sph_core::{Axis, Domain};
    Domain::new([
        Axis::Periodic {
            lower: 0.0,
            upper: length,
        },
        Axis::Unbounded,
    ])
    .unwrap()
}

/// A Couette channel of `along x across` particles between plates `width` apart,
/// periodic along x, the upper plate moving at `speed`: WCSPH with the Morris term
/// (kinematic viscosity `nu`), quintic spline at h = 1.2 dx, fixed ghosts 3h deep.
struct CouetteChannel {
    width: f64,
    across: usize,
    along: usize,
    nu: f64,
    speed: f64,
}

impl CouetteChannel {
    fn simulation(
        &self,
        skin: f64,
    ) -> sph_schemes::Simulation<
        f64,
        2,
        Wcsph<f64>,
        QuinticSpline,
        sph_neighbors::CellGrid<f64, 2>,
        DummyParticles<f64, 2>,
    > {
        let rho0 = 1000.0;
        let dx = self.width / self.across as f64;
        let h = 1.2 * dx;
        let length = self.along as f64 * dx;
        let particles = sph_tests::particles_at(
            sph_tests::lattice_points([self.along, self.across], dx),
            dx,
            rho0,
            h,
        )
        .unwrap();
        let domain = periodic_along_x(length);
        let walls = WallBox::new(
            Vector::<f64, 2>::zeros(),
            Vector::<f64, 2>::new(length, self.width),
        )
        .unwrap()
        .open(0)
        .unwrap()
        .layers(dx, 3.0 * h)
        .unwrap();
        let velocity: Vec<_> = walls
            .iter()
            .map(|x| Vector::<f64, 2>::new(if x[1] > self.width { self.speed } else { 0.0 }, 0.0))
            .collect();
        let plates = DummyParticles::moving(walls, dx * dx, velocity)
            .unwrap()
            .wrapped_in(domain);
        let eos = sph_core::EquationOfState::cole(rho0, 10.0 * self.speed).unwrap();
        sph_schemes::SimulationBuilder::new(
            particles,
            Wcsph::new(Viscosity::morris(rho0 * self.nu)),
            eos,
        )
        .kernel(QuinticSpline)
        .finder(sph_neighbors::CellGrid::new(domain))
        .boundary(plates)
        .verlet_skin(skin)
        .build()
        .unwrap()
    }
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn a_moving_wall_drives_couette_flow() {
    let (width, nu, speed) = (1e-3, 1e-6, 2.5e-5);
    let channel = CouetteChannel {
        width,
        across: 40,
        along: 8,
        nu,
        speed,
    };
    let mut sim = channel.simulation(sph_schemes::DEFAULT_SKIN);
    let n = sim.particles().len();
    let steps = sim.run_until(1.0, |_| {}).unwrap();
    let p = sim.particles();
    let worst = p
        .x()
        .iter()
        .zip(p.v())
        .map(|(x, v)| (v[0] - speed * x[1] / width).abs().max(v[1].abs()) / speed)
        .fold(0.0, f64::max);
    println!(
        "Couette flow, {n} particles, {steps} steps to t = 1 s (t nu / L^2 = 1): max |u - U y / L| / U = {:.3} %",
        100.0 * worst
    );
    // Start-up decays as exp(-pi^2 nu t / L^2): 5e-5 of U left at t = 1 s.
    assert!(
        worst < 0.005,
        "Couette profile error {:.3} %",
        100.0 * worst
    );
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn walls_hold_a_collapsing_column_where_its_surface_meets_them() {
    // The Martin & Moyce column at a/dx = 20 to T = 2 (quintic spline, h = 1.2 dx): where
    // the free surface meets the back wall the column stretches and its corner particles
    // go into tension. With the papers' bilateral pair term (the default) the fixed ghosts
    // pull them in (delta-SPH and Riemann-SPH, from T = 1.0); with unilateral contact no
    // particle gets behind a wall, with fixed ghosts or the boundary integral. Measured:
    // bilateral 4 and 1 particles crossed (up to 0.43 and 0.22 dx deep);
    // unilateral closest approach 0.11 dx (delta-SPH), 0.32 dx (Riemann-SPH), 0.12 dx
    // (boundary integral).
    // Mirrored ghosts: the mirror alone lost the surge tip through the floor from T = 0.6
    // (a particle's force from its own image vanishes as it reaches the plane,
    // grad W(0) = 0); the model now swaps a crossing particle with its image, so nothing
    // stays behind a wall, and the test checks that the swap is what holds it.
    // Not held here (measured with run_collapsing_column, to T = 3): WCSPH
    // without density diffusion (pressure noise of -20 rho0 g a at the walls pushes one
    // particle through the back wall at T = 1.8).
    let config = CollapsingColumnConfig {
        columns: 20,
        end_time: 2.0,
        ..CollapsingColumnConfig::default()
    };
    let run = |r: Result<CollapsingColumnReport, SuiteError>| {
        let r = r.unwrap_or_else(|e| panic!("{e}"));
        println!("{r}");
        r
    };
    let fixed = |t: &TankGeometry<2>| Ok(dummies(t)?.with_contact(WallContact::Unilateral));
    let integral = |t: &TankGeometry<2>| Ok(integral(t)?.with_contact(WallContact::Unilateral));
    let unilateral = [
        run(run_collapsing_column(
            delta_sph::<2>(),
            QuinticSpline,
            fixed,
            &config,
        )),
        run(run_collapsing_column(
            RiemannSph::new(),
            QuinticSpline,
            fixed,
            &config,
        )),
        run(run_collapsing_column(
            delta_sph::<2>(),
            QuinticSpline,
            integral,
            &config,
        )),
    ];
    let bilateral = [
        run(run_collapsing_column(
            delta_sph::<2>(),
            QuinticSpline,
            dummies::<2>,
            &config,
        )),
        run(run_collapsing_column(
            RiemannSph::new(),
            QuinticSpline,
            dummies::<2>,
            &config,
        )),
    ];
    for r in &unilateral {
        assert!(
            r.crossed == 0 && r.min_wall_distance > 0.0,
            "fluid behind a wall: {r}"
        );
        assert!(
            r.front > 2.2,
            "the surge stalled (Martin & Moyce: Z = 2.33 at T = 1.98): {r}"
        );
    }
    for r in &bilateral {
        assert!(r.crossed > 0, "bilateral walls no longer pull: {r}");
    }
    let mirrored = run(run_collapsing_column(
        delta_sph::<2>(),
        QuinticSpline,
        mirrored::<2>(GhostPressure::Hydrostatic),
        &config,
    ));
    assert!(
        mirrored.crossed == 0 && mirrored.min_wall_distance >= 0.0,
        "fluid behind a mirror: {mirrored}"
    );
    assert!(
        mirrored.wall_images > 0,
        "no particle reached a mirror, so the test no longer sees the surge tip: {mirrored}"
    );
    assert!(
        mirrored.front > 2.2,
        "the surge stalled (Martin & Moyce: Z = 2.33 at T = 1.98): {mirrored}"
    );
}

/// Every particle's position, velocity, density and pressure, as bits.
fn state_bits<const D: usize>(p: &sph_core::Particles<f64, D>) -> Vec<u64> {
    p.x()
        .iter()
        .chain(p.v())
        .flat_map(|v| v.iter().map(|c| c.to_bits()))
        .chain(p.rho().iter().chain(p.p()).map(|r| r.to_bits()))
        .collect()
}

#[test]
fn a_verlet_skin_builds_the_lists_less_often_and_changes_no_bit() {
    use sph_schemes::{BodyForce, SimulationBuilder};
    // A 2D dam break: a 0.4 x 0.8 column (dx = 0.02, 800 particles) collapsing in a 1.6 x
    // 1.0 box of fixed ghosts, delta-SPH, to t = 0.3 (the surge runs at about 1.7 m/s);
    // reordered every 25 evaluations as by default. The lists, the reorders and every sum
    // must be those of building at every evaluation.
    let (dx, rho0) = (0.02, 1000.0);
    let run = |skin: f64| {
        let particles =
            sph_tests::particles_at(sph_tests::lattice_points([20, 40], dx), dx, rho0, 1.3 * dx)
                .unwrap();
        let walls = WallBox::new(Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(1.6, 1.0))
            .unwrap()
            .layers(dx, 2.6 * dx)
            .unwrap();
        let eos =
            sph_core::EquationOfState::cole(rho0, 10.0 * (2.0 * 9.81 * 0.8_f64).sqrt()).unwrap();
        let mut sim = SimulationBuilder::new(particles, delta_sph::<2>(), eos)
            .kernel(WendlandC2)
            .boundary(DummyParticles::fixed(walls, dx * dx).unwrap())
            .body_force(BodyForce::Constant(Vector::<f64, 2>::new(0.0, -9.81)))
            .verlet_skin(skin)
            .build()
            .unwrap();
        let steps = sim.run_until(0.3, |_| {}).unwrap();
        (state_bits(sim.particles()), sim.list_builds(), steps)
    };
    let (fresh, fresh_builds, steps) = run(0.0);
    assert_eq!(
        fresh_builds,
        steps + 1,
        "without a skin: one build per evaluation"
    );
    for skin in [0.1, 0.5] {
        let (bits, builds, skin_steps) = run(skin);
        println!(
            "skin {skin}: {builds} list builds in {skin_steps} steps (no skin: {fresh_builds})"
        );
        assert_eq!(skin_steps, steps, "skin {skin}: a different step count");
        let differing = bits.iter().zip(&fresh).filter(|(a, b)| a != b).count();
        assert!(
            bits == fresh,
            "skin {skin}: {differing} of {} values differ from building every evaluation",
            fresh.len()
        );
        assert!(
            builds * 3 < fresh_builds,
            "skin {skin}: {builds} builds against {fresh_builds}: the lists were not reused"
        );
    }
}

/// A slow periodic channel stays in cell order, so the finder has no new order to give
/// when a reorder falls due: the lists must still be reused while the skin covers the
/// motion (they were rebuilt at every evaluation once the first reorder interval passed).
#[test]
fn a_slow_periodic_channel_reuses_its_lists() {
    let channel = CouetteChannel {
        width: 1e-3,
        across: 20,
        along: 8,
        nu: 1e-6,
        speed: 2.5e-5,
    };
    let mut sim = channel.simulation(sph_schemes::DEFAULT_SKIN);
    let steps = sim.run_until(0.3, |_| {}).unwrap();
    let builds = sim.list_builds();
    assert!(steps > 500, "{steps} steps");
    assert!(
        builds * 20 < steps,
        "{builds} list builds in {steps} steps: the lists were not reused"
    );
}

#[test]
fn a_verlet_skin_follows_moving_walls_and_periodic_wraps_to_the_bit() {
    // A Couette channel 8 dx long and periodic, the upper plate moving at 0.05 m/s: the
    // fluid crosses the periodic bound (a wrap is a jump of one period, which must force a
    // build) and the plate's particles move through the lists.
    let channel = CouetteChannel {
        width: 1e-3,
        across: 20,
        along: 8,
        nu: 1e-6,
        speed: 0.05,
    };
    let length = channel.along as f64 * channel.width / channel.across as f64;
    let run = |skin: f64| {
        let mut sim = channel.simulation(skin);
        // Long enough for the plate to travel 1.5 channel lengths.
        let steps = sim.run_until(1.5 * length / channel.speed, |_| {}).unwrap();
        (state_bits(sim.particles()), sim.list_builds(), steps)
    };
    let (fresh, fresh_builds, steps) = run(0.0);
    let (bits, builds, _) = run(0.2);
    println!(
        "Couette: {builds} list builds with a skin of 0.2, {fresh_builds} without, {steps} steps"
    );
    let differing = bits.iter().zip(&fresh).filter(|(a, b)| a != b).count();
    assert!(
        bits == fresh,
        "{differing} of {} values differ from building every evaluation",
        fresh.len()
    );
    assert!(
        builds * 2 < fresh_builds,
        "{builds} builds against {fresh_builds}: the lists were not reused"
    );
}

#[test]
fn every_boundary_model_passes_check_boundary_model() {
    use sph_tests::{BoundaryCheckConfig, check_boundary_model};
    let config = BoundaryCheckConfig::default();
    let reports = [
        check_boundary_model(channel_dummies, &config).map(|r| r.to_string()),
        check_boundary_model(channel_mirrored, &config).map(|r| r.to_string()),
        check_boundary_model(channel_integral, &config).map(|r| r.to_string()),
        check_boundary_model(
            |c: &ChannelGeometry| {
                Ok(channel_integral(c)?.with_closure(SurfaceClosure::LatticeCorrected))
            },
            &config,
        )
        .map(|r| r.to_string()),
    ];
    let mut failures = Vec::new();
    for report in reports {
        match report {
            Ok(line) => println!("{line}"),
            Err(failure) => failures.push(failure.to_string()),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn check_boundary_model_rejects_a_wall_lattice_shifted_along_the_wall() {
    use sph_tests::{BoundaryCheckConfig, check_boundary_model};
    // Fixed ghosts whose layers are shifted by 0.3 dx along the wall: the still lattice
    // is pushed sideways.
    let shifted = |c: &ChannelGeometry| {
        let walls = WallBox::new(
            Vector::<f64, 2>::zeros(),
            Vector::<f64, 2>::new(c.length, c.width),
        )?
        .open(0)?
        .layers(c.dx, c.support)?
        .into_iter()
        .map(|x| Vector::<f64, 2>::new((x[0] + 0.3 * c.dx) % c.length, x[1]))
        .collect();
        DummyParticles::fixed(walls, c.dx * c.dx)
    };
    match check_boundary_model(shifted, &BoundaryCheckConfig::default()) {
        Ok(report) => panic!("the suite accepted a shifted wall: {report}"),
        Err(failure) => {
            println!("rejected as expected: {failure}");
            assert_eq!(
                failure.property, "no tangential force on a still lattice",
                "{failure}"
            );
        }
    }
}
