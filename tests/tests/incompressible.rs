//! PCISPH and IISPH (both solver paths): the reusable conservation suite and hydrostatic
//! tank, the two IISPH solvers against each other, a dam break, determinism across thread
//! counts.

use sph_boundaries::{BoundaryIntegral, DummyParticles, WallBox};
use sph_core::operators::ArtificialViscosity;
use sph_core::{EquationOfState, Kernel, Real, SurfaceClosure, Vector};
use sph_kernels::{QuinticSpline, WendlandC2};
use sph_schemes::{
    AdaptiveTimeStep, BodyForce, DensityErrorMeasure, Formulation, Iisph, IisphSolver, Pcisph,
    PressureTolerance, SimulationBuilder, TimeStep, Viscosity,
};
use sph_tests::{
    HydrostaticReport, HydrostaticTankConfig, SchemeCheckConfig, TankGeometry,
    check_scheme_conservation, lattice_points, particles_at, run_hydrostatic_tank,
};

fn av<R: Real>() -> Viscosity<R> {
    Viscosity::Artificial(ArtificialViscosity::new(R::of(0.02), R::zero()))
}

fn jacobi() -> Iisph<f64, 2> {
    Iisph::new(av())
}

/// The Jacobi sweeps at the same `omega` with Chebyshev weights.
fn chebyshev() -> Iisph<f64, 2> {
    Iisph::new(av())
        .with_solver(IisphSolver::ChebyshevJacobi {
            omega: 0.25,
            spectral_radius: IisphSolver::default_spectral_radius(),
        })
        .unwrap()
}

fn bicgstab() -> Iisph<f64, 2> {
    Iisph::new(av())
        .with_solver(IisphSolver::bicgstab())
        .unwrap()
}

#[test]
fn incompressible_schemes_conserve_momentum_and_are_galilean_invariant() {
    // Pressure forces are antisymmetric pair forces and the step is symplectic Euler, so
    // linear and angular momentum are conserved to round-off over a projection step.
    let c = SchemeCheckConfig {
        cases: 12,
        ..SchemeCheckConfig::default()
    };
    for report in [
        check_scheme_conservation::<f64, _, _, 2>(|| Pcisph::<f64, 2>::new(av()), WendlandC2, &c),
        check_scheme_conservation::<f64, _, _, 2>(jacobi, QuinticSpline, &c),
        check_scheme_conservation::<f64, _, _, 2>(bicgstab, QuinticSpline, &c),
    ] {
        println!("{}", report.unwrap());
    }
}

#[test]
fn incompressible_schemes_conserve_in_single_precision() {
    let c = SchemeCheckConfig {
        cases: 8,
        ..SchemeCheckConfig::for_precision::<f32>()
    };
    for report in [
        check_scheme_conservation::<f32, _, _, 2>(|| Pcisph::<f32, 2>::new(av()), WendlandC2, &c),
        check_scheme_conservation::<f32, _, _, 2>(|| Iisph::<f32, 2>::new(av()), QuinticSpline, &c),
    ] {
        println!("{}", report.unwrap());
    }
}

/// IISPH's BiCGSTAB path with Wendland C2 beside the boundary integral does not hold a
/// still column: its first solves kick the particles by the walls, and the kick grows
/// (the cross product in `sph-cli/tests/registry.rs` lists it in `KNOWN_UNSTILL`). The
/// suite must keep catching it until it is fixed; with dummy walls it holds.
#[test]
fn iisph_with_wendland_beside_the_boundary_integral_is_caught_unbalanced() {
    let c = SchemeCheckConfig {
        cases: 4,
        ..SchemeCheckConfig::default()
    };
    let failure = check_scheme_conservation::<f64, _, _, 2>(bicgstab, WendlandC2, &c).unwrap_err();
    println!("{failure}");
    assert_eq!(
        failure.property,
        "a still column beside walls is in balance"
    );
    assert!(failure.detail.contains("BoundaryIntegral"), "{failure}");
}

/// A water column `a x 2a` (`a = 1`) at the left of a tank 4 wide and 3 tall, `g = 9.81`,
/// fixed ghosts, quintic spline, `h = 1.2 dx`, `dx = a / 20`, run to `t sqrt(g / H) = end`
/// (`H = 2a`). Returns the largest average and maximum density errors of the solves, the
/// number of steps and of solves that missed the tolerance, and the final particles.
struct DamBreak {
    steps: u64,
    worst_average: f64,
    worst_maximum: f64,
    unconverged: u64,
    mean_iterations: f64,
    min_wall_distance: f64,
    x: Vec<Vector<f64, 2>>,
    p: Vec<f64>,
}

type DamBreakSimulation<F> = sph_schemes::Simulation<
    f64,
    2,
    F,
    QuinticSpline,
    sph_neighbors::CellGrid<f64, 2>,
    DummyParticles<f64, 2>,
>;

/// The dam break's simulation, run to `t sqrt(g / H) = end`.
fn dam_break_simulation<F: Formulation<f64, 2>>(
    formulation: F,
    end: f64,
) -> Result<DamBreakSimulation<F>, String> {
    let (a, g, rho0) = (1.0, 9.81, 1000.0);
    let dx = a / 20.0;
    let h = 1.2 * dx;
    let x = lattice_points([20, 40], dx);
    let particles = particles_at(x, dx, rho0, h).map_err(|e| e.to_string())?;
    let upper = Vector::<f64, 2>::new(4.0 * a, 3.0 * a);
    let support = <QuinticSpline as Kernel<f64, 2>>::support_radius(&QuinticSpline, h);
    let walls = WallBox::new(Vector::<f64, 2>::zeros(), upper)
        .and_then(|w| w.layers(dx, support))
        .map_err(|e| e.to_string())?;
    let boundary = DummyParticles::fixed(walls, dx * dx).map_err(|e| e.to_string())?;
    // The equation of state only sets the artificial viscosity's sound speed here.
    let eos = EquationOfState::cole(rho0, 10.0 * (2.0 * g * 2.0 * a).sqrt())
        .map_err(|e| e.to_string())?;
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(QuinticSpline)
        .boundary(boundary)
        .body_force(BodyForce::Constant(Vector::<f64, 2>::new(0.0, -g)))
        .build()
        .map_err(|e| e.to_string())?;
    let end_time = end * (2.0 * a / g).sqrt();
    while sim.time() < end_time {
        sim.step_towards(end_time).map_err(|e| e.to_string())?;
    }
    Ok(sim)
}

fn dam_break<F: Formulation<f64, 2>>(formulation: F, end: f64) -> Result<DamBreak, String> {
    let (a, g) = (1.0, 9.81);
    let upper = Vector::<f64, 2>::new(4.0 * a, 3.0 * a);
    let mut sim = dam_break_simulation(formulation, 0.0)?;
    let end_time = end * (2.0 * a / g).sqrt();
    let mut run = DamBreak {
        steps: 0,
        worst_average: 0.0,
        worst_maximum: 0.0,
        unconverged: 0,
        mean_iterations: 0.0,
        min_wall_distance: f64::MAX,
        x: Vec::new(),
        p: Vec::new(),
    };
    while sim.time() < end_time {
        sim.step_towards(end_time).map_err(|e| e.to_string())?;
        run.steps += 1;
        if let Some(report) = sim.last_solve() {
            run.worst_average = run.worst_average.max(report.errors.average);
            run.worst_maximum = run.worst_maximum.max(report.errors.maximum);
            run.unconverged += u64::from(!report.converged);
            run.mean_iterations += f64::from(report.iterations);
        }
        for x in sim.particles().x() {
            let d = x[0].min(x[1]).min(upper[0] - x[0]).min(upper[1] - x[1]);
            run.min_wall_distance = run.min_wall_distance.min(d);
        }
    }
    run.mean_iterations /= run.steps as f64;
    let order = sim.original_indices();
    let mut x = vec![Vector::<f64, 2>::zeros(); order.len()];
    let mut p = vec![0.0; order.len()];
    for (i, &o) in order.iter().enumerate() {
        x[o as usize] = sim.particles().x()[i];
        p[o as usize] = sim.particles().p()[i];
    }
    run.x = x;
    run.p = p;
    Ok(run)
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn incompressible_dam_breaks_run_to_t_star_3_with_bounded_density_error() {
    let eta = 1e-3;
    // WCSPH's largest step on this case is its step at rest, 0.25 h / c0 with
    // c0 = 10 sqrt(2 g H): it takes at least end / that many steps (6773 measured).
    let (g, h) = (9.81_f64, 1.2 / 20.0);
    let wcsph_steps =
        |t_star: f64| t_star * (2.0 / g).sqrt() / (0.25 * h / (10.0 * (2.0 * g * 2.0_f64).sqrt()));
    let runs = [
        ("PCISPH", 3.0, dam_break(Pcisph::<f64, 2>::new(av()), 3.0)),
        ("IISPH Jacobi", 3.0, dam_break(jacobi(), 3.0)),
        ("IISPH Chebyshev", 3.0, dam_break(chebyshev(), 3.0)),
        ("IISPH BiCGSTAB", 3.0, dam_break(bicgstab(), 3.0)),
    ];
    let mut sweeps = Vec::new();
    for (name, t_star, run) in runs {
        let run = run.unwrap_or_else(|e| panic!("{name}: {e}"));
        sweeps.push(run.mean_iterations);
        let wcsph_steps = wcsph_steps(t_star);
        let ratio = wcsph_steps / run.steps as f64;
        println!(
            "{name} to t* = {t_star}: {} steps (WCSPH takes at least {wcsph_steps:.0}: {ratio:.1}x), {:.1} iterations per step, worst average density error {:.2e}, worst maximum {:.2e}, {} solves above the tolerance, closest approach to a wall {:.4} (negative: crossed)",
            run.steps,
            run.mean_iterations,
            run.worst_average,
            run.worst_maximum,
            run.unconverged,
            run.min_wall_distance
        );
        // Every solve that stopped on the tolerance meets it; the few that ran out of
        // iterations (impact) stay within twice it.
        assert!(
            run.worst_average <= 2.0 * eta,
            "{name}: average density error {:.3e} above 2 eta",
            run.worst_average
        );
        assert!(
            run.unconverged * 100 <= run.steps,
            "{name}: {} of {} solves missed the tolerance",
            run.unconverged,
            run.steps
        );
        // CFL 0.4 without a sound speed against WCSPH's 0.25 h / (c0 + v), c0 = 10 sqrt(2 g H).
        assert!(
            ratio > 5.0,
            "{name}: only {ratio:.1}x fewer steps than WCSPH"
        );
    }
    // The same stopping rule in fewer sweeps (2.6 against 3.1 measured; most solves here
    // stop at the 2-iteration minimum).
    let (jacobi, chebyshev) = (sweeps[1], sweeps[2]);
    assert!(
        chebyshev < 0.9 * jacobi,
        "Chebyshev took {chebyshev:.2} sweeps a step, Jacobi {jacobi:.2}"
    );
}

#[test]
fn incompressible_schemes_give_bit_identical_results_for_1_and_2_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            [
                dam_break(Pcisph::<f64, 2>::new(av()), 0.5),
                dam_break(jacobi(), 0.5),
                dam_break(chebyshev(), 0.5),
                dam_break(bicgstab(), 0.5),
            ]
            .map(|r| r.unwrap())
        })
    };
    let (one, two) = (run(1), run(2));
    for (a, b) in one.iter().zip(&two) {
        // Below two tasks' worth a pass runs on one thread and the check would be empty.
        assert!(a.x.len() >= 2 * sph_core::parallel::PARTICLES_PER_TASK);
        assert_eq!(a.steps, b.steps);
        let bits = |r: &DamBreak| -> Vec<u64> {
            r.x.iter()
                .flat_map(|x| [x[0].to_bits(), x[1].to_bits()])
                .chain(r.p.iter().map(|p| p.to_bits()))
                .collect()
        };
        assert!(
            bits(a) == bits(b),
            "positions or pressures differ between 1 and 2 threads"
        );
    }
}

/// A 12 x 12 column at rest under `g = 1` in a tank twice as wide, fixed ghosts: the
/// simulation after `steps` Jacobi steps of 0.01.
fn settling_column<F: Formulation<f64, 2>>(formulation: F) -> DamBreakSimulation<F> {
    settling_column_with(
        formulation,
        TimeStep::Adaptive(AdaptiveTimeStep::projection()),
    )
}

/// The same with the given step control.
fn settling_column_with<F: Formulation<f64, 2>>(
    formulation: F,
    time_step: TimeStep<f64>,
) -> DamBreakSimulation<F> {
    let dx = 0.9 / 12.0;
    let h = 1.2 * dx;
    let particles = particles_at(lattice_points([12, 12], dx), dx, 1000.0, h).unwrap();
    let upper = Vector::<f64, 2>::new(24.0 * dx, (1.0 / dx).round() * dx);
    let support = <QuinticSpline as Kernel<f64, 2>>::support_radius(&QuinticSpline, h);
    let walls = WallBox::new(Vector::<f64, 2>::zeros(), upper)
        .and_then(|w| w.layers(dx, support))
        .unwrap();
    SimulationBuilder::new(
        particles,
        formulation,
        EquationOfState::cole(1000.0, 9.5).unwrap(),
    )
    .kernel(QuinticSpline)
    .boundary(DummyParticles::fixed(walls, dx * dx).unwrap())
    .body_force(BodyForce::Constant(Vector::<f64, 2>::new(0.0, -1.0)))
    .time_step(time_step)
    .build()
    .unwrap()
}

#[test]
fn the_gravity_wave_bounds_the_projection_step_unless_switched_off() {
    // The column at rest: v = 0, so with the gravity wave the Courant condition is
    // 0.4 h / sqrt(|g| H), H the column's extent along g; without it only the distance
    // fallen under a_np bounds the step (Ihmsen et al. 2014's rule), here about 7x longer.
    let first_dt = |gravity_wave: bool| {
        let rule = AdaptiveTimeStep {
            gravity_wave,
            ..AdaptiveTimeStep::projection()
        };
        let mut sim = settling_column_with(Iisph::<f64, 2>::new(av()), TimeStep::Adaptive(rule));
        let ys = sim.particles().x().iter().map(|x| x[1]);
        let extent = ys.clone().fold(f64::MIN, f64::max) - ys.fold(f64::MAX, f64::min);
        (sim.next_dt().unwrap(), extent)
    };
    let (with_wave, extent) = first_dt(true);
    let h = 1.2 * 0.9 / 12.0;
    let courant = 0.4 * h / (1.0 * extent).sqrt();
    assert!(
        (with_wave - courant).abs() <= 1e-12 * courant,
        "with the wave term: dt = {with_wave}, expected 0.4 h / sqrt(g H) = {courant}"
    );
    let (without, _) = first_dt(false);
    assert!(
        without > 3.0 * with_wave && without <= (2.0 * 0.4 * h / 1.0).sqrt() * (1.0 + 1e-12),
        "without the wave term: dt = {without} (with it {with_wave}; the fall bound is {})",
        (2.0 * 0.4 * h).sqrt()
    );
}

#[test]
fn iisph_jacobi_and_bicgstab_give_the_same_pressures_on_a_step() {
    // A column settling under gravity (a free surface, clamped particles), then one step
    // solved both ways to a tight tolerance: BiCGSTAB in one pass, and in proximal steps
    // (which converge to the same solution: 2596 iterations in 1210 active-set rounds,
    // against 883 in 8 in one pass, measured).
    let tight = PressureTolerance {
        average: 1e-11,
        maximum: None,
        min_iterations: 2,
        max_iterations: 40_000,
        measure: DensityErrorMeasure::Complementarity,
    };
    let state = {
        let mut sim = settling_column(jacobi());
        for _ in 0..20 {
            sim.step_with(0.01).unwrap();
        }
        sim.state()
    };
    let step = |solver: IisphSolver| {
        let iisph = Iisph::<f64, 2>::new(av()).with_solver(solver).unwrap();
        let mut sim = settling_column(iisph.with_tolerance(tight).unwrap());
        sim.restore(state.clone()).unwrap();
        sim.step_with(0.01).unwrap();
        (sim.particles().p().to_vec(), sim.last_solve().unwrap())
    };
    let (pa, ra) = step(IisphSolver::RelaxedJacobi { omega: 0.5 });
    // Chebyshev's weights change the path, not the solution, and take fewer sweeps to it.
    let (pc, rc) = step(IisphSolver::ChebyshevJacobi {
        omega: 0.5,
        spectral_radius: IisphSolver::default_spectral_radius(),
    });
    // max |p_J - p| / max |p_J|.
    let p_max = pa.iter().fold(0.0_f64, |m, p| m.max(p.abs()));
    let from_jacobi = |p: &[f64]| {
        pa.iter()
            .zip(p)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / p_max
    };
    let diff = from_jacobi(&pc);
    println!("Chebyshev: {rc:?}\nmax |p_J - p_C| / max p = {diff:.2e}");
    assert!(rc.converged, "{rc:?}");
    assert!(
        diff < 1e-4,
        "Chebyshev's pressures differ by {diff:.3e} of max p"
    );
    assert!(
        2 * rc.iterations < ra.iterations,
        "Chebyshev took {} sweeps, Jacobi {}",
        rc.iterations,
        ra.iterations
    );
    for proximal in [0.0, 1.0] {
        let (pb, rb) = step(IisphSolver::Bicgstab { proximal });
        let diff = from_jacobi(&pb);
        let clamped = |p: &[f64]| p.iter().filter(|&&x| x == 0.0).count();
        println!(
            "Jacobi: {ra:?}\nBiCGSTAB: {rb:?}\nmax |p_J - p_B| / max p = {diff:.2e}, clamped {} / {}",
            clamped(&pa),
            clamped(&pb)
        );
        assert!(ra.converged && rb.converged, "{ra:?} {rb:?}");
        // Both solve the same complementarity problem: the same particles clamped, the
        // pressures equal to what a 1e-11 density tolerance leaves of the pressure (the
        // system's conditioning turns it into about 1e-5 of max p).
        assert_eq!(clamped(&pa), clamped(&pb));
        assert!(diff < 1e-4, "pressures differ by {diff:.3e} of max p");
    }
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn incompressible_schemes_run_a_3d_dam_break() {
    // The 2D test's column as a 1 x 2 x 1 block in a 4 x 3 x 1 tank, dx = a / 8 (1024
    // particles), to t sqrt(g / 2a) = 1: no blow-up, every solve within its tolerance.
    // (The BiCGSTAB path runs in 3D in the hydrostatic tank test.)
    let (g, rho0) = (9.81, 1000.0);
    let dx = 1.0 / 8.0;
    let h = 1.2 * dx;
    fn run3<F: Formulation<f64, 3>>(
        formulation: F,
        dx: f64,
        h: f64,
        g: f64,
        rho0: f64,
    ) -> Result<(f64, u64, u64), String> {
        let particles =
            particles_at(lattice_points([8, 16, 8], dx), dx, rho0, h).map_err(|e| e.to_string())?;
        let upper = Vector::<f64, 3>::new(4.0, 3.0, 1.0);
        let support = <QuinticSpline as Kernel<f64, 3>>::support_radius(&QuinticSpline, h);
        let walls = WallBox::new(Vector::<f64, 3>::zeros(), upper)
            .and_then(|w| w.layers(dx, support))
            .map_err(|e| e.to_string())?;
        let eos =
            EquationOfState::cole(rho0, 10.0 * (4.0 * g).sqrt()).map_err(|e| e.to_string())?;
        let mut sim = SimulationBuilder::new(particles, formulation, eos)
            .kernel(QuinticSpline)
            .boundary(DummyParticles::fixed(walls, dx.powi(3)).map_err(|e| e.to_string())?)
            .body_force(BodyForce::Constant(Vector::<f64, 3>::new(0.0, -g, 0.0)))
            .build()
            .map_err(|e| e.to_string())?;
        let end = (2.0 / g).sqrt();
        let (mut worst, mut steps, mut missed) = (0.0_f64, 0u64, 0u64);
        while sim.time() < end {
            sim.step_towards(end).map_err(|e| e.to_string())?;
            let r = sim.last_solve().ok_or("no solve report")?;
            worst = worst.max(r.errors.average);
            missed += u64::from(!r.converged);
            steps += 1;
        }
        Ok((worst, steps, missed))
    }
    let results = [
        ("PCISPH", run3(Pcisph::<f64, 3>::new(av()), dx, h, g, rho0)),
        (
            "IISPH Jacobi",
            run3(Iisph::<f64, 3>::new(av()), dx, h, g, rho0),
        ),
    ];
    for (name, r) in results {
        let (worst, steps, missed) = r.unwrap_or_else(|e| panic!("{name}: {e}"));
        println!(
            "{name} 3D: {steps} steps, worst average density error {worst:.2e}, {missed} solves above the tolerance"
        );
        assert!(worst <= 2e-3, "{name}: average density error {worst:.3e}");
        assert!(
            missed * 100 <= steps,
            "{name}: {missed} of {steps} solves missed"
        );
    }
}

/// Fixed ghosts filling the kernel support around the tank.
fn dummies<const D: usize>(
    tank: &TankGeometry<D>,
) -> Result<DummyParticles<f64, D>, sph_core::Error> {
    let walls = WallBox::new(tank.lower, tank.upper)?.layers(tank.dx, tank.support)?;
    DummyParticles::fixed(walls, tank.dx.powi(D as i32))
}

/// The tank walls as a boundary integral: elements of size dx, two Gauss points per
/// segment in 2D, the 3-point triangle rule in 3D; the wall terms closed for the
/// particle lattice.
fn integral<const D: usize>(
    tank: &TankGeometry<D>,
) -> Result<BoundaryIntegral<f64, D>, sph_core::Error> {
    let order = if D == 3 { 3 } else { 2 };
    let surface = WallBox::new(tank.lower, tank.upper)?.surface_quadrature(tank.dx, order)?;
    Ok(BoundaryIntegral::new(surface)?.with_closure(SurfaceClosure::LatticeCorrected))
}

/// The same walls with Ferrand et al.'s exact wall terms.
fn exact_integral<const D: usize>(
    tank: &TankGeometry<D>,
) -> Result<BoundaryIntegral<f64, D>, sph_core::Error> {
    Ok(integral(tank)?.with_closure(SurfaceClosure::Exact))
}

/// What the hydrostatic tank must show for an incompressible scheme.
struct TankBounds {
    /// The closest any particle may come to a wall, in dx.
    wall_distance: f64,
    /// Interior L-infinity error of the kernel-smoothed, period-averaged pressure.
    smoothed_linf: f64,
    /// Interior root-mean-square error of the raw period-averaged pressure.
    raw_l2: f64,
    /// `E_k / (M g H)` at the end.
    kinetic_floor: f64,
}

fn check_tank(report: &HydrostaticReport, rows: usize, eta: f64, bounds: &TankBounds) {
    println!("{report}");
    let dx = 0.9 / rows as f64;
    let solves = report
        .solves
        .expect("a projection scheme reports its solves");
    assert!(
        solves.unconverged == 0 && solves.worst_average <= eta,
        "a solve missed the average density tolerance {eta:.1e}: {report}"
    );
    assert!(
        report.min_wall_distance > bounds.wall_distance * dx,
        "a particle came within {} dx of a wall: {report}",
        bounds.wall_distance
    );
    for (what, value, bound) in [
        (
            "smoothed interior L-inf",
            report.smoothed_linf,
            bounds.smoothed_linf,
        ),
        ("raw interior L2", report.mean_l2, bounds.raw_l2),
        ("E_k/(M g H)", report.kinetic_floor, bounds.kinetic_floor),
    ] {
        assert!(
            value <= bound,
            "{what} {value:.3e} above {bound:.1e}: {report}"
        );
    }
}

/// Which projection schemes a tank runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Solvers {
    /// IISPH (relaxed Jacobi), PCISPH and IISPH (BiCGSTAB).
    All,
    /// IISPH (relaxed Jacobi) alone: the 3D tanks, where the three agree to within the
    /// bounds (measured) and a run costs five 2D ones.
    Jacobi,
}

/// Runs the tank with the projection schemes `solvers` in `D` dimensions on the walls
/// `boundary` builds, each held to `bounds`.
fn check_projection_schemes<B, const D: usize>(
    boundary: fn(&TankGeometry<D>) -> Result<B, sph_core::Error>,
    config: &HydrostaticTankConfig,
    bounds: &TankBounds,
    solvers: Solvers,
) where
    B: sph_core::BoundaryModel<f64, D>,
    Iisph<f64, D>: Formulation<f64, D>,
    Pcisph<f64, D>: Formulation<f64, D>,
{
    let eta = 1e-3;
    let jacobi = Iisph::<f64, D>::new(av());
    let report = run_hydrostatic_tank(jacobi.clone(), QuinticSpline, boundary, config).unwrap();
    check_tank(&report, config.rows, eta, bounds);
    if solvers == Solvers::Jacobi {
        return;
    }
    let pcisph = Pcisph::<f64, D>::new(av());
    let report = run_hydrostatic_tank(pcisph, QuinticSpline, boundary, config).unwrap();
    check_tank(&report, config.rows, eta, bounds);
    let bicgstab = jacobi.with_solver(IisphSolver::bicgstab()).unwrap();
    let report = run_hydrostatic_tank(bicgstab, QuinticSpline, boundary, config).unwrap();
    check_tank(&report, config.rows, eta, bounds);
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn incompressible_schemes_hold_the_hydrostatic_tank() {
    // The Adami et al. tank (gravity ramped in over t = 1, end time 2) at H/dx = 22 in 2D
    // and H/dx = 10 in 3D (2 x 0.5 x 1), against rho0 g (H - y). The raw pressure of
    // these schemes carries a particle-scale checkerboard: on a lattice it lies in the
    // null space of the symmetric SPH pressure gradient, so the density constraint leaves
    // it almost undetermined and it exerts no force; the kernel-smoothed pressure is the
    // one the particles feel. Measured (averaged over the last 0.38 s), raw
    // interior L2 / smoothed L-inf / E_k/(M g H):
    //   2D: Jacobi 3.5 % / 0.27 % / 9.7e-6, PCISPH 3.7 % / 0.34 % / 1.0e-5,
    //       BiCGSTAB 3.6 % / 0.27 % / 9.7e-6;
    //   3D: Jacobi 9.4 % / 1.7 % / 3.8e-4, PCISPH 9.9 % / 1.5 % / 3.5e-4,
    //       BiCGSTAB 10.2 % / 1.3 % / 3.8e-4 (10 rows leave three outside the bands
    //       within a support of the surface and floor: resolution-limited).
    // (BiCGSTAB solved in one pass instead of proximal steps, 2D: 9.2 % / 0.44 %: its
    // converged solutions carry more of the checkerboard.)
    // The 3D tank runs IISPH-Jacobi alone (the three agree there; the suite's budget).
    // Bounds: 2D smoothed within 1 %, raw L2 within 6 %, E_k within 1e-4; 3D smoothed
    // within 3 %, raw L2 within 12 %, E_k within 1e-3. The boundary issue's goal
    // E_k <= 1e-6 is not reached: the free-surface corners at the side walls keep moving.
    let config = HydrostaticTankConfig {
        rows: 22,
        ..HydrostaticTankConfig::default()
    };
    let bounds = |smoothed_linf, raw_l2, kinetic_floor| TankBounds {
        wall_distance: 0.25,
        smoothed_linf,
        raw_l2,
        kinetic_floor,
    };
    check_projection_schemes(
        dummies::<2>,
        &config,
        &bounds(0.01, 0.06, 1e-4),
        Solvers::All,
    );
    let config = HydrostaticTankConfig {
        rows: 10,
        ..HydrostaticTankConfig::default()
    };
    check_projection_schemes(
        dummies::<3>,
        &config,
        &bounds(0.03, 0.12, 1e-3),
        Solvers::Jacobi,
    );
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn projection_schemes_hold_the_tank_with_the_boundary_integral() {
    // The tanks of the test above (2D at H/dx = 22, 3D at H/dx = 10) with the walls as a
    // boundary integral: the kernel fraction 1 - gamma_i outside the fluid counts as wall
    // at rest density, the pressure acceleration is divided by gamma_i, and the wall terms
    // are closed for the particle lattice (SurfaceClosure::LatticeCorrected). Measured
    // smoothed L-inf / raw L2 / E_k/(M g H) / closest approach:
    //   2D: Jacobi 0.24 % / 4.0 % / 2.3e-5 / 0.33 dx, PCISPH 0.27 % / 3.9 % / 2.0e-5 /
    //       0.33 dx, BiCGSTAB 0.30 % / 4.1 % / 2.3e-5 / 0.34 dx (13.8 iterations per step);
    //       Jacobi with Ferrand's exact wall terms 0.37 % / 6.2 % / 3.2e-5 / 0.24 dx;
    //   3D: Jacobi 0.35 % / 8.2 % / 2.4e-4 / 0.11 dx, PCISPH 0.47 % / 7.8 % / 2.4e-4 /
    //       0.10 dx, BiCGSTAB 0.31 % / 8.1 % / 2.5e-4 / 0.11 dx (better than fixed ghosts'
    //       1.3-1.7 % and 3.5e-4 on the same tank).
    // Before the three changes (the 1/gamma_i, the lattice closure, and gamma beyond a
    // wall): 2D Jacobi 1.44 % / 5.9 % / 1.8e-3 / 0.19 dx, and the 3D tank blew up in all
    // three solvers at steps 19-26: the exact closure leaves the lattice 2 % compressed in
    // the corners, the first solve's kick expands the fluid, and a corner particle with
    // its pressure clamped at zero fell through the floor.
    // The 3D tank runs IISPH-Jacobi alone (the suite's budget).
    // Bounds: 2D those of fixed ghosts (smoothed 1 %, raw L2 6 %, E_k 1e-4, 0.25 dx), the
    // exact closure raw L2 8 % and 0.15 dx; 3D smoothed 1 %, raw L2 10 %, E_k 1e-3, 0.05 dx.
    let config = HydrostaticTankConfig {
        rows: 22,
        ..HydrostaticTankConfig::default()
    };
    let bounds = |wall_distance, raw_l2, kinetic_floor| TankBounds {
        wall_distance,
        smoothed_linf: 0.01,
        raw_l2,
        kinetic_floor,
    };
    check_projection_schemes(
        integral::<2>,
        &config,
        &bounds(0.25, 0.06, 1e-4),
        Solvers::All,
    );
    let report = run_hydrostatic_tank(jacobi(), QuinticSpline, exact_integral, &config).unwrap();
    check_tank(&report, config.rows, 1e-3, &bounds(0.15, 0.08, 1e-4));
    let config = HydrostaticTankConfig {
        rows: 10,
        ..HydrostaticTankConfig::default()
    };
    check_projection_schemes(
        integral::<3>,
        &config,
        &bounds(0.05, 0.10, 1e-3),
        Solvers::Jacobi,
    );
}
