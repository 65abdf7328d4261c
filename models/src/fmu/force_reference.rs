//! `ForceReference`: a reference force source for closed-loop tests, the sum of a step, a ramp,
//! a sine and up to four further steps (a multi-step), each off by default but the first step:
//!
//! ```text
//! r(t) = offset + step_height H(t - step_time)
//!      + ramp_slope clamp(t - ramp_start, 0, ramp_end - ramp_start)
//!      + sine_amplitude sin(2 pi sine_frequency (t - sine_start)) H(t - sine_start)
//!      + sum_i steps_height[i] H(t - steps_time[i])
//! ```
//! `H` is the unit step (1 from its time on). The output is a function of time alone.

use crate::fmi2::info::{DefaultExperiment, Dependency, ModelInfo, Variable};
use crate::fmi2::instance::Model;

const R: usize = 0;
const MULTI_STEPS: usize = 4;

/// Parameters in value-reference order after `r`: name, unit, start, description.
const PARAMETERS: [(&str, &str, f64, &str); 9] = [
    ("offset", "N", 0.0, "constant part"),
    ("step_height", "N", 1000.0, "height of the step"),
    ("step_time", "s", 0.0, "time of the step"),
    ("ramp_slope", "N/s", 0.0, "slope of the ramp"),
    ("ramp_start", "s", 0.0, "start of the ramp"),
    ("ramp_end", "s", 0.0, "end of the ramp; the value holds after it"),
    ("sine_amplitude", "N", 0.0, "amplitude of the sine"),
    ("sine_frequency", "Hz", 1.0, "frequency of the sine"),
    ("sine_start", "s", 0.0, "start of the sine"),
];

/// The model description.
pub fn info() -> ModelInfo {
    let mut variables = vec![Variable::output("r", "N", "reference force")];
    for (name, unit, start, description) in PARAMETERS {
        variables.push(Variable::parameter(name, Some(unit), start, description));
    }
    for i in 1..=MULTI_STEPS {
        variables.push(Variable::parameter(format!("steps_time[{i}]"), Some("s"), 0.0, format!("time of step {i}")));
    }
    for i in 1..=MULTI_STEPS {
        variables.push(Variable::parameter(
            format!("steps_height[{i}]"),
            Some("N"),
            0.0,
            format!("height of step {i}"),
        ));
    }
    ModelInfo {
        model_name: "ForceReference",
        model_identifier: "ForceReference",
        description: "Reference force: step + ramp + sine + multi-step".into(),
        variables,
        outputs: vec![Dependency { vr: R as u32, depends_on: Some(vec![]) }],
        initial_unknowns: vec![Dependency { vr: R as u32, depends_on: None }],
        default_experiment: DefaultExperiment { start: 0.0, stop: 3.0, step: 1e-3 },
    }
}

/// The running model: no state but the clock.
#[derive(Default)]
pub struct ForceReference {
    t: f64,
}

fn unit_step(t: f64, at: f64) -> f64 {
    if t >= at { 1.0 } else { 0.0 }
}

/// `r(t)` for the parameter values `p` (in [`info`]'s order after `r`).
fn reference(p: &[f64], t: f64) -> f64 {
    let [offset, step_height, step_time, slope, ramp_start, ramp_end, amplitude, frequency, sine_start] =
        p[..9].try_into().expect("nine parameters");
    let ramp = slope * (t - ramp_start).clamp(0.0, (ramp_end - ramp_start).max(0.0));
    let sine = amplitude * (2.0 * std::f64::consts::PI * frequency * (t - sine_start)).sin() * unit_step(t, sine_start);
    let (times, heights) = p[9..9 + 2 * MULTI_STEPS].split_at(MULTI_STEPS);
    let steps: f64 = times.iter().zip(heights).map(|(&at, &h)| h * unit_step(t, at)).sum();
    offset + step_height * unit_step(t, step_time) + ramp + sine + steps
}

impl Model for ForceReference {
    fn initialize(&mut self, values: &[f64], t: f64) -> Result<(), String> {
        let p = &values[R + 1..];
        if p[5] < p[4] {
            return Err(format!("ramp_end = {} s is before ramp_start = {} s", p[5], p[4]));
        }
        self.t = t;
        Ok(())
    }

    fn update_outputs(&mut self, values: &mut [f64]) {
        values[R] = reference(&values[R + 1..], self.t);
    }

    fn do_step(&mut self, values: &mut [f64], t: f64, h: f64) -> Result<(), String> {
        self.t = t + h;
        self.update_outputs(values);
        Ok(())
    }

    fn state(&self) -> Vec<f64> {
        vec![self.t]
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), String> {
        match state {
            [t] => {
                self.t = *t;
                Ok(())
            }
            _ => Err(format!("the reference has 1 state value, got {}", state.len())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Vec<f64> {
        info().variables[1..].iter().map(|v| v.start.unwrap()).collect()
    }

    #[test]
    fn the_default_is_a_1000_n_step_at_zero() {
        let p = params();
        assert_eq!(reference(&p, 0.0), 1000.0);
        assert_eq!(reference(&p, 2.0), 1000.0);
    }

    #[test]
    fn ramp_sine_and_multi_step_add_up() {
        let mut p = params();
        p[1] = 0.0; // no step
        p[3] = 100.0; // ramp 100 N/s from 1 s to 2 s
        p[4] = 1.0;
        p[5] = 2.0;
        p[6] = 10.0; // sine 10 N at 0.5 Hz from 0
        p[7] = 0.5;
        p[9] = 0.25; // multi-step: +50 N at 0.25 s
        p[13] = 50.0;
        assert!((reference(&p, 0.5) - (50.0 + 10.0 * (0.5 * std::f64::consts::PI).sin())).abs() < 1e-12);
        assert!((reference(&p, 1.5) - (50.0 + 50.0 + 10.0 * (1.5 * std::f64::consts::PI).sin())).abs() < 1e-9);
        assert!((reference(&p, 3.0) - (50.0 + 100.0 + 10.0 * (3.0 * std::f64::consts::PI).sin())).abs() < 1e-9);
    }
}
