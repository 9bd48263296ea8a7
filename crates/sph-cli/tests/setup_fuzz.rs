//! Every bundled case with random choices of kernel, finder, formulation, boundary model,
//! integrator, resolution and gravity: the command's setup and first steps return an error
//! or run, never panic.

use std::path::Path;

use proptest::prelude::*;
use sph_io::Case;

fn bundled() -> Vec<std::path::PathBuf> {
    let mut out: Vec<_> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
    out.sort();
    out
}

fn choice(key: &'static str, values: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop::sample::select(values).prop_map(move |v| format!("{key}={v}"))
}

fn overrides() -> impl Strategy<Value = Vec<String>> {
    let one = prop_oneof![
        choice(
            "kernel.kind",
            &[
                "cubic_spline",
                "quintic_spline",
                "wendland_c2",
                "wendland_c4"
            ]
        ),
        choice("neighbors.kind", &["cell_grid", "kd_tree", "brute_force"]),
        choice(
            "formulation.kind",
            &["wcsph", "delta_sph", "riemann_sph", "pcisph", "iisph"]
        ),
        choice(
            "boundary.kind",
            &[
                "none",
                "dummy_particles",
                "mirrored_ghosts",
                "boundary_integral"
            ]
        ),
        choice(
            "time.integrator",
            &["kick_drift_kick", "position_verlet", "predictor_corrector"]
        ),
        choice("density_filter.kind", &["shepard", "mls"]),
        choice("fluid.equation_of_state.kind", &["cole", "linear"]),
        (0.5f64..4.0).prop_map(|h| format!("kernel.h_over_dx={h}")),
        (1.0f64..3.0).prop_map(|f| format!("fluid.equation_of_state.max_velocity={f}")),
        (-20.0f64..20.0, -20.0f64..20.0)
            .prop_map(|(a, b)| format!("body_force.gravity=[{a}, {b}]")),
        (1e-6f64..1e-2).prop_map(|dt| format!("time.dt={dt}")),
    ];
    prop::collection::vec(one, 0..5)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn setup_and_first_steps_never_panic(which in any::<usize>(), set in overrides(), coarsen in 1.0f64..2.0) {
        let cases = bundled();
        let path = &cases[which % cases.len()];
        let base = Case::read(path).unwrap();
        let mut set = set;
        set.push(format!("fluid.dx={}", base.fluid.dx * coarsen));
        let Ok(case) = Case::read_with(path, &set) else {
            eprintln!("outcome: refused");
            return Ok(());
        };
        let Ok(estimate) = case.estimate() else { return Ok(()) };
        if estimate.fluid_particles + estimate.boundary_points > 30_000 {
            return Ok(());
        }
        match sph_cli::driver::build(&case) {
            Ok(mut driver) => {
                let mut steps = 0;
                while steps < 3 && driver.step_towards(case.simulation.end_time).is_ok() {
                    steps += 1;
                }
                eprintln!("outcome: built, {steps} steps");
            }
            Err(_) => eprintln!("outcome: setup error"),
        }
    }
}
