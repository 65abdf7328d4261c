//! `qft step`: the continuous-time closed loop `F(s) T(s)`, `T = G K/(1 + G K)` with the nominal
//! plant, driven by a reference step. Exact at the samples (the step is held between them), so it
//! is the reference a co-simulation of the FMUs is checked against.
//!
//! `--nonlinear` closes the loop around the nonlinear actuator instead: the compensator
//! ([`models::compensator::Compensator`], limits +-10 V and anti-windup as in the controller FMU)
//! and [`models::plant::nonlinear::NonlinearSimulator`] (at its operating point) advance together at
//! the `--dt` communication step, `u` computed from the force of the same instant (no delay)
//! and held over the step. `F` is the force deviation from the operating point, as the
//! `ActuatorNonlinear` FMU reports it: the reference of the nonlinear co-simulations and of the
//! exported Modelica model.

use std::process::ExitCode;

use models::compensator::Compensator;
use models::lti::tf::Tf;
use models::plant::NonlinearError;
use models::plant::nonlinear::{NonlinearPlant, NonlinearSimulator};
use models::qft::DesignError;

use super::inputs::{InputError, StepArgs, design};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// `paper` (the paper's K and F) or a design JSON file.
    #[arg(long, value_name = "paper|FILE.json", default_value = "paper")]
    design: String,
    /// Plant file (TOML); its nominal plant closes the loop. Default: the paper's actuator.
    #[arg(long, value_name = "FILE.toml")]
    plant: Option<std::path::PathBuf>,
    #[command(flatten)]
    step: StepArgs,
    /// Print {"t": [...], "F": [...]} instead of a table.
    #[arg(long)]
    json: bool,
    /// Close the loop around the nonlinear actuator (controller limits +-10 V) instead of G(s).
    #[arg(long)]
    nonlinear: bool,
}

/// A failure of `qft step`.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error(transparent)]
    Input(#[from] InputError),
    /// The nonlinear actuator failed during the run (e.g. the piston left its stroke).
    #[error("the nonlinear closed loop failed at t = {t} s: {source}")]
    Nonlinear { t: f64, source: NonlinearError },
}

/// The nonlinear loop's samples `(t, F - F0)` at `0, dt, ..., n dt`.
fn nonlinear_loop(
    d: &models::qft::design::Design,
    plant: &models::plant::Plant,
    args: &Args,
) -> Result<(Vec<f64>, Vec<f64>), StepError> {
    let (n, dt) = (args.step.steps(), args.step.dt);
    let fail = |t: f64| move |source: NonlinearError| StepError::Nonlinear { t, source };
    let mut simulator = NonlinearSimulator::new(NonlinearPlant::from_linear(plant)).map_err(fail(0.0))?;
    let mut compensator = Compensator::new(
        &d.controller,
        &d.prefilter,
        -models::fmu::qft_controller::U_LIMIT,
        models::fmu::qft_controller::U_LIMIT,
        0.0,
        0.0,
    )
    .map_err(|e| InputError::Design(DesignError::Lti(e)))?;
    let r = args.step.amplitude;
    let (mut times, mut force) = (vec![0.0], vec![simulator.force_deviation()]);
    for k in 0..n {
        let t = k as f64 * dt;
        let y = simulator.force_deviation();
        let u = compensator.output(r, y, t);
        simulator.step(u, dt).map_err(fail(t))?;
        compensator.step(r, y, t, dt).map_err(|e| InputError::Design(DesignError::Lti(e)))?;
        times.push((k + 1) as f64 * dt);
        force.push(simulator.force_deviation());
    }
    Ok((times, force))
}

pub fn run(args: &Args) -> Result<ExitCode, StepError> {
    let StepArgs { amplitude, t_end, dt } = args.step;
    args.step.check()?;
    let d = design(&args.design)?;
    let plant = super::inputs::uncertainty(args.plant.as_deref())?.nominal();
    let (times, force) = if args.nonlinear {
        nonlinear_loop(&d, &plant, args)?
    } else {
        let t = plant.tf().series(&d.controller).feedback(&Tf::gain(1.0));
        let ft = d.prefilter.series(&t).to_ss().map_err(|e| InputError::Design(e.into()))?;
        let (times, y) = ft.step(t_end, dt).map_err(|e| InputError::Design(e.into()))?;
        (times, y.iter().map(|v| v * amplitude).collect())
    };
    if args.json {
        println!("{}", serde_json::json!({ "t": times, "F": force }));
    } else {
        let plant = if args.nonlinear { "nonlinear actuator, force deviation from F0" } else { "nominal plant" };
        println!("closed-loop force for a {amplitude} N reference step ({plant})");
        println!("   t s        F N");
        let every = ((0.1 / dt).round() as usize).max(1);
        for (t, f) in times.iter().zip(&force).step_by(every) {
            println!("{t:>6.3}  {f:>9.3}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(nonlinear: bool, amplitude: f64) -> Args {
        let step = StepArgs { amplitude, t_end: 3.0, dt: 1e-3 };
        Args { design: "paper".into(), plant: None, step, json: true, nonlinear }
    }

    #[test]
    fn the_nonlinear_loop_starts_at_the_operating_point_and_settles() {
        let d = models::qft::design::Design::paper();
        let plant = models::plant::UncertaintyBox::paper().nominal();
        let (t, f) = nonlinear_loop(&d, &plant, &args(true, 1000.0)).unwrap();
        assert_eq!((t.len(), f.len()), (3001, 3001));
        assert!((t[3000] - 3.0).abs() < 1e-12 && f[0].abs() < 1e-9);
        assert!((f[3000] - 1000.0).abs() < 10.0, "F(3 s) = {}", f[3000]);
    }

    #[test]
    fn a_small_nonlinear_step_stays_near_the_linear_loop() {
        // 100 N: the valve opens 0.2 mm, far beyond the 2 um dead band, and nothing saturates.
        let d = models::qft::design::Design::paper();
        let plant = models::plant::UncertaintyBox::paper().nominal();
        let (_, nonlinear) = nonlinear_loop(&d, &plant, &args(true, 100.0)).unwrap();
        let t = plant.tf().series(&d.controller).feedback(&Tf::gain(1.0));
        let (_, linear) = d.prefilter.series(&t).to_ss().unwrap().step(3.0, 1e-3).unwrap();
        let worst = nonlinear.iter().zip(&linear).map(|(a, b)| (a - 100.0 * b).abs()).fold(0.0, f64::max);
        assert!(worst < 2.0, "{worst} N of 100 N");
    }
}
