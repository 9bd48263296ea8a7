//! Registered per-particle fields through the driver (permutation, integration, restart,
//! threads, errors) and heat conduction (Cleary & Monaghan 1999) against the analytic
//! solution of two bodies in contact.

use sph_core::operators::Interactions;
use sph_core::{EquationOfState, Matrix, Particles, RegisteredFields, Vector};
use sph_io::{Checkpoint, OutputState};
use sph_schemes::{
    BlowUpCause, Error, FieldEquation, HeatConduction, Integrator, Rates, SimulationBuilder,
    Viscosity, Wcsph, WithFieldEquation,
};
use sph_tests::validation::{
    ContactConductionConfig, elliptical_drop_particles, run_contact_conduction,
};

/// The elliptical drop's particles (a fast, deforming flow that reorders itself).
fn drop_particles() -> (Particles<f64, 2>, EquationOfState<f64>) {
    let eos = EquationOfState::cole(1.0, 1400.0).unwrap();
    (elliptical_drop_particles(0.05, 1.3, &eos).unwrap(), eos)
}

/// Temperature, conductivity and heat capacity varying over the particles.
fn heat_fields(x: &[Vector<f64, 2>]) -> RegisteredFields<f64, 2> {
    let mut f = RegisteredFields::new(x.len());
    f.register_scalar(
        "temperature",
        x.iter().map(|p| 1.0 + p[0] + 0.5 * p[1] * p[1]).collect(),
    )
    .unwrap();
    f.register_scalar(
        "conductivity",
        x.iter().map(|p| 0.5 + 0.3 * (3.0 * p[1]).sin()).collect(),
    )
    .unwrap();
    f.register_scalar(
        "heat_capacity",
        x.iter().map(|p| 2.0 + p[0] * p[1]).collect(),
    )
    .unwrap();
    f
}

/// `sum m c T`.
fn heat_content(fields: &RegisteredFields<f64, 2>, m: &[f64]) -> f64 {
    let (t, c) = (
        fields.scalar("temperature").unwrap(),
        fields.scalar("heat_capacity").unwrap(),
    );
    (0..t.len()).map(|i| m[i] * c[i] * t[i]).sum()
}

fn conducting_drop() -> WithFieldEquation<Wcsph<f64>, HeatConduction<f64>> {
    WithFieldEquation::new(Wcsph::new(Viscosity::None), HeatConduction::new())
}

#[test]
fn registered_fields_follow_their_particles_through_every_reordering() {
    let (particles, eos) = drop_particles();
    let x0 = particles.x().to_vec();
    let n = x0.len();
    let mut fields = RegisteredFields::new(n);
    fields
        .register_scalar("tag", (0..n).map(|i| i as f64).collect())
        .unwrap();
    fields.register_vector("start", x0.clone()).unwrap();
    fields
        .register_tensor(
            "outer",
            x0.iter()
                .map(|p| p * p.transpose())
                .collect::<Vec<Matrix<f64, 2>>>(),
        )
        .unwrap();
    let mut sim = SimulationBuilder::new(particles, Wcsph::new(Viscosity::None), eos)
        .fields(fields)
        .reorder_interval(Some(1))
        .build()
        .unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let original = sim.original_indices();
    let moved = original
        .iter()
        .enumerate()
        .filter(|(i, o)| *i != **o as usize)
        .count();
    assert!(
        moved > n / 4,
        "only {moved} of {n} particles were reordered"
    );
    let f = sim.fields();
    for (i, &o) in original.iter().enumerate() {
        let o = o as usize;
        assert_eq!(f.scalar("tag").unwrap()[i], o as f64, "particle {i}");
        assert_eq!(f.vector_at("start", i).unwrap(), x0[o], "particle {i}");
        assert_eq!(
            f.tensor_at("outer", i).unwrap(),
            x0[o] * x0[o].transpose(),
            "particle {i}"
        );
    }
    // Not advanced: no rates, values unchanged.
    assert!(sim.field_rates().is_empty());
}

#[test]
fn heat_conduction_conserves_heat_to_round_off_in_a_deforming_flow() {
    for integrator in [
        Integrator::KickDriftKick,
        Integrator::PositionVerlet,
        Integrator::PredictorCorrector,
    ] {
        let (particles, eos) = drop_particles();
        let fields = heat_fields(particles.x());
        let mut sim = SimulationBuilder::new(particles, conducting_drop(), eos)
            .fields(fields)
            .integrator(integrator)
            .build()
            .unwrap();
        let (heat0, t0) = (
            heat_content(sim.fields(), sim.particles().m()),
            sim.fields().scalar("temperature").unwrap().to_vec(),
        );
        for _ in 0..40 {
            sim.step().unwrap();
        }
        let drift = (heat_content(sim.fields(), sim.particles().m()) / heat0 - 1.0).abs();
        let t = sim.fields().scalar("temperature").unwrap();
        let original = sim.original_indices();
        let change = (0..t.len())
            .map(|i| (t[i] - t0[original[i] as usize]).abs())
            .fold(0.0, f64::max);
        println!(
            "{integrator:?}: heat drift {drift:.1e} over 40 steps, largest temperature change {change:.3e}"
        );
        assert!(
            change > 1e-6,
            "{integrator:?}: the temperature did not change ({change:e})"
        );
        assert!(
            drift < 1e-13,
            "{integrator:?}: heat drift {drift:e} over 40 steps"
        );
    }
}

fn conducting_run(threads: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (particles, eos) = drop_particles();
        let fields = heat_fields(particles.x());
        let mut sim = SimulationBuilder::new(particles, conducting_drop(), eos)
            .fields(fields)
            .build()
            .unwrap();
        assert!(sim.particles().len() >= 2 * sph_core::parallel::PARTICLES_PER_TASK);
        for _ in 0..30 {
            sim.step().unwrap();
        }
        sim.fields()
            .iter()
            .flat_map(|f| f.values().iter().map(|v| v.to_bits()).collect::<Vec<u64>>())
            .chain(
                sim.particles()
                    .x()
                    .iter()
                    .flat_map(|v| v.iter().map(|c| c.to_bits())),
            )
            .collect()
    })
}

#[test]
fn registered_fields_are_bit_identical_for_1_2_and_4_threads() {
    let one = conducting_run(1);
    for threads in [2, 4] {
        let other = conducting_run(threads);
        let first = one.iter().zip(&other).position(|(a, b)| a != b);
        assert_eq!(
            first, None,
            "{threads} threads differ from 1 at entry {first:?}"
        );
    }
}

#[test]
fn a_restart_with_registered_fields_continues_bit_for_bit() {
    let build = || {
        let (particles, eos) = drop_particles();
        let fields = heat_fields(particles.x());
        SimulationBuilder::new(particles, conducting_drop(), eos)
            .fields(fields)
            .reorder_interval(Some(3))
            .build()
            .unwrap()
    };
    let mut straight = build();
    for _ in 0..24 {
        straight.step().unwrap();
    }
    let mut first = build();
    for _ in 0..12 {
        first.step().unwrap();
    }
    let dir = std::env::temp_dir().join(format!("sph-fields-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fields.sphc");
    Checkpoint {
        case_text: String::new(),
        case_dir: String::new(),
        output: OutputState::default(),
        state: first.state(),
    }
    .write(&path)
    .unwrap();
    // Written from the running simulation's arrays (what `sph run` writes): the same bytes.
    let borrowed = dir.join("borrowed.sphc");
    sph_io::write_checkpoint(
        &borrowed,
        "",
        "",
        &OutputState::default(),
        first.state_view(),
    )
    .unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&borrowed).unwrap()
    );
    let state = Checkpoint::<f64, 2>::read(&path).unwrap().state;
    assert!(
        state.rates.is_some(),
        "the leapfrog carries its rates, fields' included"
    );
    let mut resumed = build();
    resumed.restore(state).unwrap();
    for _ in 0..12 {
        resumed.step().unwrap();
    }
    assert_eq!(resumed.particles(), straight.particles());
    assert_eq!(resumed.fields(), straight.fields());
    let bits = |f: &RegisteredFields<f64, 2>| -> Vec<u64> {
        f.iter()
            .flat_map(|f| f.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(resumed.fields()), bits(straight.fields()));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn field_errors_name_the_field_and_the_particle() {
    let (particles, eos) = drop_particles();
    let n = particles.len();
    // An equation on fields that were never registered.
    let missing = SimulationBuilder::new(particles.clone(), conducting_drop(), eos).build();
    let message = missing.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(message.contains("\"temperature\""), "{message}");
    // A conductivity that is not positive.
    let mut fields = heat_fields(particles.x());
    fields.scalar_mut("conductivity").unwrap()[7] = 0.0;
    let zero = SimulationBuilder::new(particles.clone(), conducting_drop(), eos)
        .fields(fields)
        .build();
    assert!(
        matches!(
            &zero,
            Err(Error::Input(sph_core::Error::FieldValue { index: 7, .. }))
        ),
        "{:?}",
        zero.err()
    );
    // Fields for another particle count.
    let short = SimulationBuilder::new(particles.clone(), Wcsph::new(Viscosity::None), eos)
        .fields(RegisteredFields::new(n - 1))
        .build();
    assert!(short.is_err());
    // A restart whose fields are not the simulation's.
    let mut sim = SimulationBuilder::new(particles.clone(), conducting_drop(), eos)
        .fields(heat_fields(particles.x()))
        .build()
        .unwrap();
    let mut state = sim.state();
    state.fields = RegisteredFields::new(n);
    let before = sim.fields().clone();
    assert!(sim.restore(state).is_err());
    assert_eq!(sim.fields(), &before, "a refused restart changes nothing");
    // A temperature gone non-finite stops the run, naming the field.
    sim.fields_mut().scalar_mut("temperature").unwrap()[3] = f64::NAN;
    match sim.step() {
        Err(Error::BlowUp {
            cause: BlowUpCause::NonFiniteField { name, .. },
            step,
            ..
        }) => {
            assert_eq!((name.as_str(), step), ("temperature", 1));
        }
        other => panic!("expected a blow-up naming the temperature, got {other:?}"),
    }
}

#[test]
fn heat_conduction_matches_two_bodies_in_contact() {
    // 128 particles across (h = 2 dx), 41 steps to t = 1e-3: measured rms 2.24e-3 and max
    // 9.4e-3 of |T1 - T2| (the validation tier shows them converging); the bounds leave
    // 30 % for a change of summation order or kernel evaluation.
    let report = run_contact_conduction(&ContactConductionConfig::default()).unwrap();
    println!("{report}");
    assert!(report.heat_drift < 1e-13, "{report}");
    assert!(report.rms_error < 2.9e-3, "{report}");
    assert!(report.max_error < 1.2e-2, "{report}");
}

#[test]
#[ignore = "validation tier: cargo test --workspace -- --ignored"]
fn heat_conduction_converges_to_the_contact_solution() {
    // Measured (h = 2 dx): rms 2.24e-3, 5.6e-4, 1.7e-4 at 128, 256, 512 across (orders
    // 2.0, 1.7: the SPH Laplacian's second order in smooth regions); max 9.4e-3, 3.8e-3,
    // 1.8e-3 (orders 1.3, 1.1: first order at the jump in conductivity).
    let mut reports = Vec::new();
    for along in [128, 256, 512] {
        let config = ContactConductionConfig {
            along,
            ..ContactConductionConfig::default()
        };
        let report = run_contact_conduction(&config).unwrap();
        println!("{report}");
        assert!(report.heat_drift < 1e-13, "{report}");
        reports.push(report);
    }
    for w in reports.windows(2) {
        let rms = (w[0].rms_error / w[1].rms_error).log2();
        let max = (w[0].max_error / w[1].max_error).log2();
        println!(
            "observed order from dx = 1/{:.0} to 1/{:.0}: rms {rms:.2}, max {max:.2}",
            1.0 / w[0].dx,
            1.0 / w[1].dx
        );
        assert!(rms > 1.5, "rms order {rms:.2}: {} then {}", w[0], w[1]);
        assert!(max > 0.9, "max order {max:.2}: {} then {}", w[0], w[1]);
    }
    assert!(reports[2].rms_error < 2.5e-4, "{}", reports[2]);
}

/// The Boussinesq buoyancy, a researcher's field equation that advances nothing and adds
/// to the particles' rates: `dv_i/dt += -beta (T_i - T_ref) g`.
struct Buoyancy {
    beta: f64,
    reference: f64,
    gravity: Vector<f64, 2>,
}

impl FieldEquation<f64, 2> for Buoyancy {
    fn advanced_fields(&self) -> Vec<String> {
        Vec::new()
    }

    fn add_rates<K: sph_core::Kernel<f64, 2>>(
        &self,
        _: &Interactions<'_, f64, 2, K>,
        _: &RegisteredFields<f64, 2>,
        _: &mut RegisteredFields<f64, 2>,
    ) -> Result<(), Error> {
        Ok(())
    }

    fn add_particle_rates<K: sph_core::Kernel<f64, 2>>(
        &self,
        _: &Interactions<'_, f64, 2, K>,
        fields: &RegisteredFields<f64, 2>,
        rates: &mut [Rates<f64, 2>],
    ) -> Result<(), Error> {
        let t = fields.scalar("temperature")?;
        for (r, &t) in rates.iter_mut().zip(t) {
            r.acceleration -= self.gravity * (self.beta * (t - self.reference));
        }
        Ok(())
    }
}

#[test]
fn a_field_equation_adds_to_the_particles_rates() {
    // A periodic lattice at rest at rest density: zero pressure, so the accelerations are
    // the buoyancy's alone, hot particles rising against g.
    let (n_side, dx) = (16, 1.0 / 16.0);
    let x: Vec<Vector<f64, 2>> = (0..n_side * n_side)
        .map(|k| {
            Vector::<f64, 2>::new(
                ((k % n_side) as f64 + 0.5) * dx,
                ((k / n_side) as f64 + 0.5) * dx,
            )
        })
        .collect();
    let n = x.len();
    let temperature: Vec<f64> = x.iter().map(|p| 300.0 + 20.0 * p[0]).collect();
    let mut fields = RegisteredFields::new(n);
    fields
        .register_scalar("temperature", temperature.clone())
        .unwrap();
    fields
        .register_scalar("conductivity", vec![1e-3; n])
        .unwrap();
    fields
        .register_scalar("heat_capacity", vec![1.0; n])
        .unwrap();
    let particles = Particles::new(
        x,
        vec![Vector::<f64, 2>::zeros(); n],
        vec![dx * dx; n],
        vec![1.0; n],
        sph_core::SmoothingLength::Uniform(1.3 * dx),
    )
    .unwrap();
    let periodic = sph_core::Axis::Periodic {
        lower: 0.0,
        upper: 1.0,
    };
    let domain = sph_core::Domain::new([periodic, periodic]).unwrap();
    let buoyancy = Buoyancy {
        beta: 2e-4,
        reference: 310.0,
        gravity: Vector::<f64, 2>::new(0.0, -9.81),
    };
    let formulation = WithFieldEquation::new(
        Wcsph::new(Viscosity::None),
        (HeatConduction::new(), buoyancy),
    );
    let eos = EquationOfState::cole(1.0, 10.0).unwrap();
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .finder(sph_neighbors::CellGrid::new(domain))
        .fields(fields)
        .reorder_interval(None)
        .build()
        .unwrap();
    let (a, _) = sim.rates().unwrap();
    for (i, a) in a.iter().enumerate() {
        let expected = 9.81 * 2e-4 * (temperature[i] - 310.0);
        assert!(
            (a[1] - expected).abs() < 1e-12 && a[0].abs() < 1e-12,
            "particle {i}: a = {a:?}, buoyancy {expected}"
        );
    }
    // The tuple's first equation still advances the temperature.
    assert_eq!(sim.field_rates().names(), vec!["temperature"]);
}
