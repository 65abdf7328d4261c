//! The closed-loop step response of a design on the nominal plant, for `qft step` and the
//! Python package.
//!
//! [`linear`]: the continuous-time closed loop `F(s) T(s)`, `T = G K/(1 + G K)`, driven by a
//! reference step. Exact at the samples (the step is held between them), so it is the reference
//! a co-simulation of the FMUs is checked against.
//!
//! [`nonlinear`]: the loop around the nonlinear actuator instead: the compensator
//! ([`models::compensator::Compensator`], limits +-10 V and anti-windup as in the controller FMU)
//! and [`models::plant::nonlinear::NonlinearSimulator`] (at its operating point) advance together
//! at the communication step `dt`, `u` computed from the force of the same instant (no delay)
//! and held over the step. `F` is the force deviation from the operating point, as the
//! `ActuatorNonlinear` FMU reports it: the reference of the nonlinear co-simulations and of the
//! exported Modelica model.

use models::compensator::Compensator;
use models::lti::LtiError;
use models::lti::tf::Tf;
use models::plant::nonlinear::{NonlinearPlant, NonlinearSimulator};
use models::plant::{NonlinearError, Plant};
use models::qft::design::Design;

/// Why a step response could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum StepFailure {
    /// The design's transfer functions have no realisation (an improper or degenerate one).
    #[error("the design: {0}")]
    Design(#[from] LtiError),
    /// The nonlinear actuator failed during the run (e.g. the piston left its stroke).
    #[error("the nonlinear closed loop failed at t = {t} s: {source}")]
    Nonlinear { t: f64, source: NonlinearError },
}

/// `(t, F)` of the linear loop at `0, dt, ..., t_end` for a reference step of `amplitude` N.
pub fn linear(
    d: &Design,
    plant: &Plant,
    amplitude: f64,
    t_end: f64,
    dt: f64,
) -> Result<(Vec<f64>, Vec<f64>), StepFailure> {
    let t = plant.tf().series(&d.controller).feedback(&Tf::gain(1.0));
    let (times, y) = d.prefilter.series(&t).to_ss()?.step(t_end, dt)?;
    Ok((times, y.iter().map(|v| v * amplitude).collect()))
}

/// `(t, F - F0)` of the nonlinear loop at `0, dt, ..., n dt` for a reference step of `amplitude` N.
pub fn nonlinear(
    d: &Design,
    plant: &Plant,
    amplitude: f64,
    n: usize,
    dt: f64,
) -> Result<(Vec<f64>, Vec<f64>), StepFailure> {
    let fail = |t: f64| move |source: NonlinearError| StepFailure::Nonlinear { t, source };
    let mut simulator = NonlinearSimulator::new(NonlinearPlant::from_linear(plant)).map_err(fail(0.0))?;
    let limit = models::fmu::qft_controller::U_LIMIT;
    let mut compensator = Compensator::new(&d.controller, &d.prefilter, -limit, limit, 0.0, 0.0)?;
    let (mut times, mut force) = (vec![0.0], vec![simulator.force_deviation()]);
    for k in 0..n {
        let t = k as f64 * dt;
        let y = simulator.force_deviation();
        let u = compensator.output(amplitude, y, t);
        simulator.step(u, dt).map_err(fail(t))?;
        compensator.step(amplitude, y, t, dt)?;
        times.push((k + 1) as f64 * dt);
        force.push(simulator.force_deviation());
    }
    Ok((times, force))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> (Design, Plant) {
        (Design::paper(), models::plant::UncertaintyBox::paper().nominal())
    }

    #[test]
    fn the_nonlinear_loop_starts_at_the_operating_point_and_settles() {
        let (d, plant) = paper();
        let (t, f) = nonlinear(&d, &plant, 1000.0, 3000, 1e-3).unwrap();
        assert_eq!((t.len(), f.len()), (3001, 3001));
        assert!((t[3000] - 3.0).abs() < 1e-12 && f[0].abs() < 1e-9);
        assert!((f[3000] - 1000.0).abs() < 10.0, "F(3 s) = {}", f[3000]);
    }

    #[test]
    fn a_small_nonlinear_step_stays_near_the_linear_loop() {
        // 100 N: the valve opens 0.2 mm, far beyond the 2 um dead band, and nothing saturates.
        let (d, plant) = paper();
        let (_, nonlinear) = nonlinear(&d, &plant, 100.0, 3000, 1e-3).unwrap();
        let (_, linear) = linear(&d, &plant, 100.0, 3.0, 1e-3).unwrap();
        let worst = nonlinear.iter().zip(&linear).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 2.0, "{worst} N of 100 N");
    }
}
