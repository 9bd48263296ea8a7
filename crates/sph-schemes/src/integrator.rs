//! Time integrators (a trait and its three implementations) and time-step control for the
//! explicit weakly compressible family.

use serde::{Deserialize, Serialize};
use sph_core::{Real, Vector};

use crate::Error;

/// How a step advances positions `x`, velocities `v` and (continuity) densities `rho` from
/// the rates `a = dv/dt`, `drho/dt`. `E(.)` is one rate evaluation (neighbours, boundary,
/// pressures, pair sums) at the state given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Kick-drift-kick leapfrog (velocity Verlet), one evaluation per step:
    ///
    /// ```text
    /// v' = v^n + dt/2 a^n,   x^{n+1} = x^n + dt v'
    /// a^{n+1}, drho^{n+1} = E(x^{n+1}, v^n + dt a^n, rho^n + dt drho^n)
    /// v^{n+1} = v' + dt/2 a^{n+1},   rho^{n+1} = rho^n + dt/2 (drho^n + drho^{n+1})
    /// ```
    ///
    /// The rates at the end of a step open the next one. The velocity- and density-
    /// dependent terms (continuity, viscosity) are evaluated at the state predicted to
    /// `n+1`, the modified velocity Verlet of Groot & Warren (1997) with `lambda = 1`:
    /// evaluated at the half-kicked `v'` and `rho^n + dt/2 drho^n` instead, the continuity
    /// equation lags half a step behind the positions, and that delayed coupling feeds the
    /// acoustic modes, whose energy then grows.
    /// Second order; symplectic for the inviscid summation-density system.
    #[default]
    KickDriftKick,
    /// Position Verlet (drift-kick-drift), one evaluation per step:
    ///
    /// ```text
    /// x' = x^n + dt/2 v^n
    /// a, drho = E(x', v^n + dt/2 a^{n-1/2}, rho^n + dt/2 drho^{n-1/2})
    /// v^{n+1} = v^n + dt a,   rho^{n+1} = rho^n + dt drho,   x^{n+1} = x' + dt/2 v^{n+1}
    /// ```
    ///
    /// The midpoint velocity and density are predicted with the previous step's midpoint
    /// rates (an `O(dt^2)` prediction, which keeps the scheme second order, for the reason
    /// given under [`Integrator::KickDriftKick`]); the first step evaluates at `t = 0` for
    /// them. Symplectic for the inviscid summation-density system.
    PositionVerlet,
    /// The predictor-corrector in explicit-midpoint form (Monaghan 1989), two evaluations
    /// per step:
    ///
    /// ```text
    /// a^n, drho^n = E(x^n, v^n, rho^n)
    /// v* = v^n + dt/2 a^n,   rho* = rho^n + dt/2 drho^n,   x* = x^n + dt/2 v^n
    /// a*, drho* = E(x*, v*, rho*)
    /// v^{n+1} = v^n + dt a*,  rho^{n+1} = rho^n + dt drho*,  x^{n+1} = x^n + dt v*
    /// ```
    PredictorCorrector,
}

/// What a [`TimeIntegrator`] may do to a simulation within one step.
///
/// The *configuration* is what the built-in integrators advance like the positions from
/// its rate: the density (for continuity formulations; a summation density is recomputed
/// at each evaluation and left alone here) and every advanced registered field. Each
/// operation is the same element-wise update on every particle, in parallel, so an
/// integrator built from them is bit-identical on any thread count.
pub trait StepOperations<R: Real, const D: usize> {
    /// The simulated time.
    fn time(&self) -> R;
    /// Sets the simulated time (the time the next evaluation sees, and the step's end).
    fn set_time(&mut self, t: R);
    /// Evaluates the rates at the current state: `a` (body force included), `drho/dt`
    /// and the advanced fields' rates.
    fn evaluate(&mut self) -> Result<(), Error>;
    /// Evaluates the rates unless the last evaluation was at the current state.
    fn ensure_rates(&mut self) -> Result<(), Error>;
    /// Marks the rates as not those of the current state (after an update that the last
    /// evaluation did not see), so the next step evaluates first.
    fn invalidate_rates(&mut self);
    /// `v += dt a`.
    fn kick(&mut self, dt: R);
    /// `x += dt v`, wrapped on periodic axes, then confined by the boundary model.
    fn drift(&mut self, dt: R);
    /// Saves `v` for [`StepOperations::velocity_from_saved`].
    fn save_velocity(&mut self);
    /// `v = v_saved + dt a`.
    fn velocity_from_saved(&mut self, dt: R);
    /// Saves `x` for [`StepOperations::position_from_saved`].
    fn save_position(&mut self);
    /// `x = x_saved + dt v`, wrapped on periodic axes (not confined: see
    /// [`StepOperations::confine`]).
    fn position_from_saved(&mut self, dt: R);
    /// The boundary model's confinement of every particle, for updates that do not drift.
    fn confine(&mut self);
    /// Saves the configuration and its rates.
    fn save_configuration(&mut self);
    /// `q += dt dq/dt` for the configuration `q`.
    fn advance_configuration(&mut self, dt: R);
    /// `q = q_saved + dt dq/dt`.
    fn configuration_from_saved(&mut self, dt: R);
    /// `q = q_saved + half (dq/dt_saved + dq/dt)`: the trapezoidal corrector.
    fn configuration_trapezoid(&mut self, half: R);
}

/// A time integrator of the explicit family: one step of size `dt` made of
/// [`StepOperations`]. [`Integrator`]'s three are implementations; a researcher's own
/// goes to [`crate::SimulationBuilder::integrator`] the same way.
pub trait TimeIntegrator<R: Real, const D: usize>: Send + Sync {
    /// Advances the state by `dt`, leaving the time at its end.
    fn advance(&self, state: &mut dyn StepOperations<R, D>, dt: R) -> Result<(), Error>;
}

/// The kick-drift-kick leapfrog of [`Integrator::KickDriftKick`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KickDriftKick;

impl<R: Real, const D: usize> TimeIntegrator<R, D> for KickDriftKick {
    fn advance(&self, s: &mut dyn StepOperations<R, D>, dt: R) -> Result<(), Error> {
        let (t0, half) = (s.time(), dt * R::of(0.5));
        s.ensure_rates()?;
        s.kick(half);
        // The density is a configuration variable like x: the forces at x^{n+1} need rho
        // at n+1, predicted with the old rate, then corrected with the trapezoidal rule.
        // Evaluating at the half-kicked density instead lags the pressure by half a step
        // and is unstable.
        s.save_configuration();
        s.advance_configuration(dt);
        s.drift(dt);
        s.set_time(t0 + dt);
        // The rates at n+1 see the velocity predicted to n+1, v' + dt/2 a^n: evaluated
        // with v' the continuity equation lags half a step behind the positions, a delayed
        // coupling that feeds the acoustic modes.
        s.save_velocity();
        s.kick(half);
        s.evaluate()?;
        s.velocity_from_saved(half);
        s.configuration_trapezoid(half);
        Ok(())
    }
}

/// The position Verlet of [`Integrator::PositionVerlet`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PositionVerlet;

impl<R: Real, const D: usize> TimeIntegrator<R, D> for PositionVerlet {
    fn advance(&self, s: &mut dyn StepOperations<R, D>, dt: R) -> Result<(), Error> {
        let (t0, half) = (s.time(), dt * R::of(0.5));
        s.ensure_rates()?;
        s.save_configuration();
        s.advance_configuration(half);
        s.drift(half);
        s.set_time(t0 + half);
        // As for the leapfrog: the midpoint rates see the midpoint velocity, predicted
        // with the last acceleration.
        s.save_velocity();
        s.kick(half);
        s.evaluate()?;
        s.velocity_from_saved(dt);
        s.configuration_from_saved(dt);
        s.drift(half);
        s.set_time(t0 + dt);
        Ok(())
    }
}

/// The explicit-midpoint predictor-corrector of [`Integrator::PredictorCorrector`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PredictorCorrector;

impl<R: Real, const D: usize> TimeIntegrator<R, D> for PredictorCorrector {
    fn advance(&self, s: &mut dyn StepOperations<R, D>, dt: R) -> Result<(), Error> {
        let (t0, half) = (s.time(), dt * R::of(0.5));
        s.evaluate()?;
        s.save_position();
        s.save_velocity();
        s.save_configuration();
        s.drift(half);
        s.kick(half);
        s.advance_configuration(half);
        s.set_time(t0 + half);
        s.evaluate()?;
        // x^{n+1} = x^n + dt v*, with v* still in the particles.
        s.position_from_saved(dt);
        s.velocity_from_saved(dt);
        s.confine();
        s.configuration_from_saved(dt);
        s.set_time(t0 + dt);
        s.invalidate_rates();
        Ok(())
    }
}

impl<R: Real, const D: usize> TimeIntegrator<R, D> for Integrator {
    fn advance(&self, state: &mut dyn StepOperations<R, D>, dt: R) -> Result<(), Error> {
        match self {
            Integrator::KickDriftKick => KickDriftKick.advance(state, dt),
            Integrator::PositionVerlet => PositionVerlet.advance(state, dt),
            Integrator::PredictorCorrector => PredictorCorrector.advance(state, dt),
        }
    }
}

/// The time-step criteria, with `h` the smallest smoothing length, `c` the largest sound
/// speed, `|v|`, `|a|` the largest speed and acceleration, `nu` the kinematic viscosity:
///
/// ```text
/// dt = min( C_cfl h / (c + |v|),  C_force sqrt(h / |a|),  C_visc h^2 / nu )
/// ```
///
/// Defaults `C_cfl = 0.25`, `C_force = 0.25` (Monaghan 1992; Adami, Hu & Adams 2012) and
/// `C_visc = 0.125` (Morris, Fox & Zhu 1997).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveTimeStep<R> {
    /// The Courant number `C_cfl`.
    pub cfl: R,
    /// The force coefficient `C_force`.
    pub force: R,
    /// The viscous coefficient `C_visc`.
    pub viscous: R,
    /// An upper bound on `dt`, if any.
    pub max_dt: Option<R>,
    /// Projection formulations only: whether the Courant condition also counts the
    /// gravity-wave speed `sqrt(|g| H)` (default true, see [`crate::Simulation::next_dt`]).
    /// Without it the step is Ihmsen et al.'s (2014) `0.4 h / v_max` on the distance
    /// travelled, as SPlisHSPlasH takes it; set `max_dt` then, or a fluid at rest takes
    /// steps of `sqrt(2 C_cfl h / |g|)`.
    #[serde(default = "gravity_wave_default")]
    pub gravity_wave: bool,
}

fn gravity_wave_default() -> bool {
    true
}

impl<R: Real> Default for AdaptiveTimeStep<R> {
    fn default() -> Self {
        AdaptiveTimeStep {
            cfl: R::of(0.25),
            force: R::of(0.25),
            viscous: R::of(0.125),
            max_dt: None,
            gravity_wave: true,
        }
    }
}

impl<R: Real> AdaptiveTimeStep<R> {
    /// The defaults of the incompressible family: Courant number 0.4 on the distance
    /// travelled (`v dt + |a_np| dt^2 / 2 <= 0.4 h`, no sound speed), the viscous criterion
    /// kept because the viscous term is explicit.
    pub fn projection() -> Self {
        AdaptiveTimeStep {
            cfl: R::of(0.4),
            ..AdaptiveTimeStep::default()
        }
    }
}

/// How the step size is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep<R> {
    /// A fixed `dt`.
    Fixed(R),
    /// The adaptive criteria, evaluated at the start of every step.
    Adaptive(AdaptiveTimeStep<R>),
}

impl<R: Real> Default for TimeStep<R> {
    fn default() -> Self {
        TimeStep::Adaptive(AdaptiveTimeStep::default())
    }
}

/// The quantities the adaptive criteria read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimits<R> {
    /// The smallest smoothing length.
    pub h_min: R,
    /// The largest sound speed.
    pub c_max: R,
    /// The largest speed.
    pub v_max: R,
    /// The largest acceleration.
    pub a_max: R,
    /// The kinematic viscosity, if the formulation has one.
    pub nu: Option<R>,
}

impl<R: Real> TimeStep<R> {
    /// Checks the coefficients (all positive and finite).
    pub fn validate(&self) -> Result<(), Error> {
        let check = |name: &'static str, value: R| {
            if value.finite() && value > R::zero() {
                Ok(())
            } else {
                Err(Error::Parameter {
                    name,
                    value: value.to_f64(),
                    expected: "positive and finite",
                })
            }
        };
        match self {
            TimeStep::Fixed(dt) => check("dt", *dt),
            TimeStep::Adaptive(a) => {
                check("CFL coefficient", a.cfl)?;
                check("force coefficient", a.force)?;
                check("viscous coefficient", a.viscous)?;
                a.max_dt.map_or(Ok(()), |m| check("max dt", m))
            }
        }
    }

    /// The step size for the given limits.
    pub fn dt(&self, limits: &StepLimits<R>) -> R {
        match self {
            TimeStep::Fixed(dt) => *dt,
            TimeStep::Adaptive(a) => {
                let h = limits.h_min;
                let mut dt = a.cfl * h / (limits.c_max + limits.v_max);
                if limits.a_max > R::zero() {
                    dt = dt.min(a.force * (h / limits.a_max).sqrt());
                }
                if let Some(nu) = limits.nu.filter(|nu| *nu > R::zero()) {
                    dt = dt.min(a.viscous * h * h / nu);
                }
                a.max_dt.map_or(dt, |m| dt.min(m))
            }
        }
    }
}

/// A body force per unit mass (gravity), constant or ramped in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyForce<R: Real, const D: usize> {
    /// `g` at all times.
    Constant(Vector<R, D>),
    /// `g (sin((t / t_damp - 1/2) pi) + 1) / 2` for `t < t_damp`, then `g`: the damped
    /// start of Adami, Hu & Adams (2012, sec. 6) that lets a tank settle without a
    /// pressure wave.
    Ramped {
        /// The final value.
        g: Vector<R, D>,
        /// The ramp time.
        t_damp: R,
    },
}

impl<R: Real, const D: usize> Default for BodyForce<R, D> {
    fn default() -> Self {
        BodyForce::Constant(Vector::<R, D>::zeros())
    }
}

impl<R: Real, const D: usize> BodyForce<R, D> {
    /// The force per unit mass at time `t`.
    pub fn at(&self, t: R) -> Vector<R, D> {
        match *self {
            BodyForce::Constant(g) => g,
            BodyForce::Ramped { g, t_damp } => {
                if t >= t_damp {
                    g
                } else {
                    let phase = (t / t_damp - R::of(0.5)) * R::pi();
                    g * ((phase.sin() + R::one()) * R::of(0.5))
                }
            }
        }
    }

    /// The largest magnitude it reaches.
    pub fn max_norm(&self) -> R {
        match self {
            BodyForce::Constant(g) | BodyForce::Ramped { g, .. } => g.norm(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_step_takes_the_smallest_criterion() {
        let control = TimeStep::Adaptive(AdaptiveTimeStep::<f64>::default());
        let mut limits = StepLimits {
            h_min: 0.01,
            c_max: 9.0,
            v_max: 1.0,
            a_max: 0.0,
            nu: None,
        };
        // CFL: 0.25 * 0.01 / 10.
        assert_eq!(control.dt(&limits), 0.25 * 0.01 / 10.0);
        // Force: 0.25 sqrt(0.01 / 1e4) = 2.5e-4 is smaller.
        limits.a_max = 1e4;
        assert!((control.dt(&limits) - 2.5e-4).abs() < 1e-18);
        // Viscous: 0.125 * 1e-4 / 1 = 1.25e-5 is smaller still.
        limits.nu = Some(1.0);
        assert!((control.dt(&limits) - 1.25e-5).abs() < 1e-18);
        assert_eq!(TimeStep::Fixed(0.1).dt(&limits), 0.1);
        assert!(TimeStep::Fixed(0.0).validate().is_err());
    }

    #[test]
    fn the_ramp_starts_at_zero_and_ends_at_g() {
        let g = Vector::<f64, 2>::new(0.0, -9.81);
        let ramp = BodyForce::Ramped { g, t_damp: 1.0 };
        assert!(ramp.at(0.0).norm() < 1e-15);
        assert!((ramp.at(0.5) - g * 0.5).norm() < 1e-12);
        assert_eq!(ramp.at(1.0), g);
        assert_eq!(ramp.at(3.0), g);
    }
}
