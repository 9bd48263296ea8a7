//! A pair term and a field of this crate's own, added to delta-SPH.

use sph_core::{EquationOfState, Particles, RegisteredFields, SmoothingLength, Vector};
use sph_downstream::{DyeDiffusion, LaminarViscosity};
use sph_kernels::WendlandC2;
use sph_schemes::{DeltaSph, Formulation, SimulationBuilder, WithFieldEquation, WithTerms};
use sph_tests::{SchemeCheckConfig, check_scheme_conservation};

#[test]
fn delta_sph_with_a_laminar_viscosity_passes_the_conservation_suite() {
    let make2 = || {
        WithTerms::new(
            DeltaSph::<f64, 2>::new(0.02).unwrap(),
            LaminarViscosity { nu: 1e-2 },
        )
    };
    // The term's force lies along v_ij, not r_ij: linear momentum is conserved, angular
    // momentum is not (as for the Morris term), and the suite is told so.
    let config2 = SchemeCheckConfig {
        central_forces: false,
        ..SchemeCheckConfig::default()
    };
    let report = check_scheme_conservation::<f64, _, _, 2>(make2, WendlandC2, &config2);
    println!("{}", report.unwrap());
    let make3 = || {
        WithTerms::new(
            DeltaSph::<f64, 3>::new(0.02).unwrap(),
            LaminarViscosity { nu: 1e-2 },
        )
    };
    let config = SchemeCheckConfig {
        cases: 4,
        ..config2
    };
    println!(
        "{}",
        check_scheme_conservation::<f64, _, _, 3>(make3, WendlandC2, &config).unwrap()
    );
}

#[test]
fn a_dye_of_our_own_diffuses_through_viscous_delta_sph_and_keeps_its_total() {
    // A 20 x 20 patch at rest, dye in its left half; the patch's free surface sets it moving.
    let (n_side, dx) = (20, 0.05);
    let x: Vec<Vector<f64, 2>> = (0..n_side * n_side)
        .map(|k| Vector::<f64, 2>::new((k % n_side) as f64 * dx, (k / n_side) as f64 * dx))
        .collect();
    let n = x.len();
    let dye: Vec<f64> = x
        .iter()
        .map(|p| if p[0] < 0.5 { 1.0 } else { 0.0 })
        .collect();
    let mut fields = RegisteredFields::new(n);
    fields.register_scalar("dye", dye).unwrap();
    let particles = Particles::new(
        x,
        vec![Vector::<f64, 2>::zeros(); n],
        vec![dx * dx; n],
        vec![1.0; n],
        SmoothingLength::Uniform(1.3 * dx),
    )
    .unwrap();
    let formulation = WithFieldEquation::new(
        WithTerms::new(
            DeltaSph::<f64, 2>::new(0.02).unwrap(),
            LaminarViscosity { nu: 1e-2 },
        ),
        DyeDiffusion {
            field: "dye".into(),
            diffusivity: 1e-3,
        },
    );
    assert_eq!(Formulation::<f64, 2>::name(&formulation), "delta-SPH");
    let eos = EquationOfState::cole(1.0, 10.0).unwrap();
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .fields(fields)
        .build()
        .unwrap();
    let total = |sim: &sph_schemes::Simulation<f64, 2, _>| -> (f64, f64) {
        let (c, m) = (sim.fields().scalar("dye").unwrap(), sim.particles().m());
        let sum: f64 = (0..n).map(|i| m[i] * c[i]).sum();
        let mean = sum / m.iter().sum::<f64>();
        let variance = (0..n).map(|i| m[i] * (c[i] - mean).powi(2)).sum();
        (sum, variance)
    };
    let (sum0, variance0) = total(&sim);
    for _ in 0..50 {
        sim.step().unwrap();
    }
    let (sum, variance) = total(&sim);
    let drift = (sum / sum0 - 1.0).abs();
    println!("dye: total drift {drift:.1e}, variance {variance0:.4e} -> {variance:.4e}");
    assert!(drift < 1e-13, "the dye's total drifted by {drift:e}");
    assert!(
        variance < 0.99 * variance0,
        "no diffusion: {variance0} -> {variance}"
    );
}
