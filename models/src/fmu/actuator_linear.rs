//! `ActuatorLinear`: the paper's `G(s)` with its ten parameters, integrated exactly over each
//! communication step with the voltage held (zero-order hold), so the result does not depend on
//! the step size. The output is the force deviation from the operating point the linearisation
//! is taken at.

use super::model::{Binary, FmuModel};
use super::shared::{check_norm_step, one_norm, plant_from_values, plant_parameters, valve_voltage};
use crate::fmi2::info::{DefaultExperiment, Dependency, ModelInfo, Variable, variables};
use crate::fmi2::instance::Model;
use crate::lti::ss::Stepper;
use crate::plant::{Param, UncertaintyBox};

variables! {
    fn scalars -> FIRST_PARAM {
        V = valve_voltage("the start value makes a plain run show the open-loop step response"),
        F = Variable::output("F", "N", "contact force"),
        X = Variable::output("x", "m", "piston displacement, F/ke"),
    }
}

/// The running model: `G(s)` realised in state space.
#[derive(Default)]
pub struct ActuatorLinear {
    stepper: Option<Stepper>,
    /// The 1-norm of the state matrix, for [`check_norm_step`] (computed once: every step
    /// checks it).
    norm: f64,
}

impl FmuModel for ActuatorLinear {
    type Source = UncertaintyBox;
    const IDENTIFIER: &'static str = "ActuatorLinear";
    const BINARY: Binary = Binary::Plant;
    const SUMMARY: &'static str =
        "FMI 2.0 co-simulation FMU of the linearised actuator G(s): input `V` [V], output `F` [N]";
    const EQUATIONS: &'static str = "G(s) = F(s)/V(s) = ksp/(tau s + 1) * Ks ke (Ai + Ao) / ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s)\n\
         x = F / ke\n\n\
         Realised in controllable canonical state space and integrated exactly over each communication\n\
         step with V held (zero-order hold): results do not depend on the step size.";

    /// The model description, parameters starting at the actuator's nominal values.
    fn info(uncertainty: &UncertaintyBox) -> ModelInfo {
        let state_only = |vr: usize| Dependency { vr: vr as u32, depends_on: Some(vec![]) };
        let mut variables = scalars();
        variables.extend(plant_parameters(&uncertainty.nominal()));
        ModelInfo {
            model_name: ActuatorLinear::IDENTIFIER,
            model_identifier: ActuatorLinear::IDENTIFIER,
            description: "Linearised hydraulic force actuator G(s) = ksp/(tau s + 1) Ks ke (Ai + Ao) / \
                          ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s), voltage V to force F"
                .into(),
            variables,
            // From the zero state both outputs are 0 at initialization, whatever the parameters.
            outputs: [F, X].map(state_only).to_vec(),
            initial_unknowns: [F, X].map(state_only).to_vec(),
            default_experiment: DefaultExperiment { start: 0.0, stop: 5.0, step: 1e-3 },
        }
    }

    fn new(_: &UncertaintyBox) -> Self {
        ActuatorLinear::default()
    }
}

impl Model for ActuatorLinear {
    fn initialize(&mut self, values: &[f64], _t: f64) -> Result<(), String> {
        let plant = plant_from_values(values, FIRST_PARAM)?;
        let system = plant.ss();
        self.norm = one_norm(&system.a);
        self.stepper = Some(Stepper::new(system));
        Ok(())
    }

    fn update_outputs(&mut self, values: &mut [f64]) {
        if let Some(s) = &self.stepper {
            values[F] = s.output(&[values[V]]);
            values[X] = values[F] / values[FIRST_PARAM + Param::Ke.index()];
        }
    }

    fn do_step(&mut self, values: &mut [f64], _t: f64, h: f64) -> Result<(), String> {
        let s = self.stepper.as_mut().ok_or("not initialized")?;
        s.advance(&[values[V]], h).map_err(|e| e.to_string())?;
        self.update_outputs(values);
        Ok(())
    }

    /// Each step integrates exactly over `h`: refuse one too long for that.
    fn check_step(&self, h: f64) -> Result<(), String> {
        check_norm_step(self.norm, h, "communicationStepSize")
    }

    fn state(&self) -> Vec<f64> {
        self.stepper.as_ref().map(|s| s.state().to_vec()).unwrap_or_default()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), String> {
        let s = self.stepper.as_mut().ok_or("not initialized")?;
        s.set_state(state).map_err(|e| e.to_string())
    }
}
