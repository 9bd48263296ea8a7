//! scratch
use sph_core::EquationOfState;
use sph_kernels::{QuinticSpline, WendlandC2};
use sph_schemes::{
    DeltaSph, Formulation, Integrator, RiemannSph, SimulationBuilder, Viscosity, Wcsph,
};
use sph_tests::validation::elliptical_drop_particles;
fn go<F: Formulation<f64, 2>, K: sph_core::Kernel<f64, 2>>(
    label: &str,
    f: F,
    k: K,
    integ: Integrator,
) {
    let eos = EquationOfState::cole(1.0, 1400.0).unwrap();
    let p = elliptical_drop_particles(0.025, 1.3, &eos).unwrap();
    let mut sim = SimulationBuilder::new(p, f, eos)
        .kernel(k)
        .integrator(integ)
        .build()
        .unwrap();
    let mut e = vec![];
    let r = sim.run_until(0.0076, |s| {
        if s.step % 300 == 0 {
            e.push(format!("{:.0}", s.kinetic_energy + s.internal_energy))
        }
    });
    let x = sim.particles().x();
    let major = x.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
    println!(
        "{label}: {:?} E {:?} major {major:.5} err {:.3}%",
        r.map_err(|e| e.to_string()),
        e,
        100.0 * (major / 1.94451719 - 1.0)
    );
}
fn main() {
    for integ in [
        Integrator::KickDriftKick,
        Integrator::PositionVerlet,
        Integrator::PredictorCorrector,
    ] {
        println!("{integ:?}");
        go("wcsph C2", Wcsph::new(Viscosity::None), WendlandC2, integ);
        go(
            "wcsph M6",
            Wcsph::new(Viscosity::None),
            QuinticSpline,
            integ,
        );
        go("delta C2", DeltaSph::new(0.0).unwrap(), WendlandC2, integ);
        go(
            "delta M6",
            DeltaSph::new(0.0).unwrap(),
            QuinticSpline,
            integ,
        );
        go("riemann C2", RiemannSph::new(), WendlandC2, integ);
        go("riemann M6", RiemannSph::new(), QuinticSpline, integ);
    }
}
