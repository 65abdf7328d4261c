//! `qft step`: the continuous-time closed loop `F(s) T(s)`, `T = G K/(1 + G K)` with the nominal
//! plant, driven by a reference step. Exact at the samples (the step is held between them), so it
//! is the reference a co-simulation of the FMUs is checked against.

use std::process::ExitCode;

use models::tf::Tf;

use crate::inputs::{InputError, PlantArgs, design};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// `paper` (the paper's K and F) or a design JSON file.
    #[arg(long, value_name = "paper|FILE.json", default_value = "paper")]
    design: String,
    /// Plant file (TOML); its nominal plant closes the loop. Default: the paper's actuator.
    #[arg(long, value_name = "FILE.toml")]
    plant: Option<std::path::PathBuf>,
    /// Reference step, N.
    #[arg(long, value_name = "N", default_value_t = 1000.0)]
    amplitude: f64,
    /// End time, s.
    #[arg(long, value_name = "S", default_value_t = 3.0)]
    t_end: f64,
    /// Sample interval, s.
    #[arg(long, value_name = "S", default_value_t = 1e-3)]
    dt: f64,
    /// Print {"t": [...], "F": [...]} instead of a table.
    #[arg(long)]
    json: bool,
}

fn flag(flag: &'static str, value: f64, allowed: &'static str) -> InputError {
    InputError::Flag { flag, value: value.to_string(), allowed }
}

pub fn run(args: &Args) -> Result<ExitCode, InputError> {
    if !args.amplitude.is_finite() {
        return Err(flag("amplitude", args.amplitude, "give a finite force in N"));
    }
    if !(args.dt.is_finite() && args.dt > 0.0) {
        return Err(flag("dt", args.dt, "give a sample interval > 0 s"));
    }
    if !(args.t_end.is_finite() && args.t_end >= 0.0 && args.t_end / args.dt <= 1e7) {
        return Err(flag("t-end", args.t_end, "give an end time >= 0 s and at most 1e7 samples"));
    }
    let d = design(&args.design)?;
    let plant = PlantArgs { plant: args.plant.clone(), vary: String::new(), points: 1 }.actuator()?.nominal();
    let t = plant.tf().series(&d.controller).feedback(&Tf::gain(1.0));
    let ft = d.prefilter.series(&t).to_ss().map_err(|e| InputError::Design(e.into()))?;
    let (times, y) = ft.step(args.t_end, args.dt).map_err(|e| InputError::Design(e.into()))?;
    let force: Vec<f64> = y.iter().map(|v| v * args.amplitude).collect();
    if args.json {
        println!("{}", serde_json::json!({ "t": times, "F": force }));
    } else {
        println!("closed-loop force for a {} N reference step (nominal plant)", args.amplitude);
        println!("   t s        F N");
        let every = ((0.1 / args.dt).round() as usize).max(1);
        for (t, f) in times.iter().zip(&force).step_by(every) {
            println!("{t:>6.3}  {f:>9.3}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
