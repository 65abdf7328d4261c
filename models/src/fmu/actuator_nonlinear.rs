//! `ActuatorNonlinear`: the nonlinear actuator of [`crate::plant::nonlinear`] (valve lag with
//! saturation and dead band, square-root orifices, chambers with bulk modulus, leakage,
//! mechanics, pressure limits), integrated with error control inside each communication step.
//!
//! It starts at its operating point (valve at null, both chambers at mid pressure, the
//! environment preloaded by `F0`). `F` is the force deviation from that point, so that the
//! FMU plugs into the same loop as `ActuatorLinear`; `F_contact` is the total contact force.

use super::model::{Binary, FmuModel};
use super::shared::{plant_from_values, plant_parameters, valve_voltage};
use crate::fmi2::info::{
    Causality, DefaultExperiment, Dependency, Initial, ModelInfo, Variability, Variable, variables,
};
use crate::fmi2::instance::Model;
use crate::plant::UncertaintyBox;
use crate::plant::nonlinear::{EXTRAS, NonlinearPlant, NonlinearSimulator, State};

variables! {
    fn scalars -> FIRST_PARAM {
        V = valve_voltage("the start value, beyond the dead band, makes a plain run show the open-loop response"),
        F = Variable::output("F", "N", "contact force minus the operating-point preload F0"),
        X = Variable::output("x", "m", "piston position from the environment contact point"),
        XSP = Variable::output("xsp", "m", "valve spool position"),
        PI = Variable::output("Pi", "Pa", "blind-side chamber pressure, absolute"),
        PO = Variable::output("Po", "Pa", "rod-side chamber pressure, absolute"),
        F_CONTACT = Variable::output("F_contact", "N", "total contact force ke x"),
        F0 = Variable {
            name: "F0".into(),
            description: "contact force at the operating point, (Ai - Ao)(Ps + Pr)/2".into(),
            causality: Causality::CalculatedParameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Calculated),
            unit: Some("N"),
            start: None,
            min: None,
            max: None,
        },
    }
}
/// The extras ([`EXTRAS`]) follow the ten Table-1 parameters.
const FIRST_EXTRA: usize = FIRST_PARAM + 10;

/// The running model.
#[derive(Default)]
pub struct ActuatorNonlinear {
    simulator: Option<NonlinearSimulator>,
}

fn params_from_values(values: &[f64]) -> Result<NonlinearPlant, String> {
    let plant = plant_from_values(values, FIRST_PARAM)?;
    let p = NonlinearPlant::with_extras(plant, std::array::from_fn(|i| values[FIRST_EXTRA + i]));
    p.validate().map_err(|e| e.to_string())?;
    Ok(p)
}

impl FmuModel for ActuatorNonlinear {
    type Source = UncertaintyBox;
    const IDENTIFIER: &'static str = "ActuatorNonlinear";
    const BINARY: Binary = Binary::Plant;
    const SUMMARY: &'static str = "the nonlinear actuator (valve, orifices, chambers, mechanics): `V` -> `F` (deviation from the operating point)";
    const EQUATIONS: &'static str = "tau xsp' = ksp sat(V) - xsp                      sat: clamp to [-V_max, V_max]\n\
         xe = dead-zone(xsp, xdb)\n\
         extension (xe >= 0):  qi = kv xe r(Ps - Pi),  qo = kv xe r(Po - Pr)\n\
         retraction (xe < 0):  qi = kv xe r(Pi - Pr),  qo = kv xe r(Ps - Po)     kv = Cd w sqrt(2/rho)\n\
         r(dp) = sign(dp) sqrt|dp| for |dp| >= dp_lam, below it sqrt(dp_lam) (5/4 q - 1/4 q^3), q = dp/dp_lam (laminar)\n\
         leakage: kl (Ps - Pi) - kl (Pi - Pr) into i,  kl (Po - Pr) - kl (Ps - Po) out of o\n\
         Vi = V0 + Ai (x - x0),  Vo = V0 - Ao (x - x0)\n\
         Pi' = beta/Vi (qi - Ai v),  Po' = beta/Vo (Ao v - qo),   pressures kept in [p_min, p_max]\n\
         ma v' = Ai Pi - Ao Po - d v - ke x,  x' = v\n\
         F = ke x - F0,  F_contact = ke x\n\n\
         w = Ks/(Cd sqrt((Ps - Pr)/rho)), kl = Kp/2, V0 = C beta: the linearisation at the operating point\n\
         (valve at null, Pi = Po = (Ps + Pr)/2) is exactly G(s). Integrated by Dormand-Prince 5(4) with\n\
         error control inside each communication step.";

    /// The model description, parameters starting at the actuator's nominal values and the
    /// extras at [`NonlinearPlant::from_linear`]'s defaults.
    fn info(uncertainty: &UncertaintyBox) -> ModelInfo {
        let defaults = NonlinearPlant::from_linear(&uncertainty.nominal());
        let mut variables = scalars();
        variables.extend(plant_parameters(&uncertainty.nominal()));
        for ((name, unit, description), value) in EXTRAS.iter().zip(defaults.extras()) {
            variables.push(Variable::parameter(*name, *unit, value, *description));
        }
        let state_only = |vr: usize| Dependency { vr: vr as u32, depends_on: Some(vec![]) };
        // At initialization the operating point, and with it every output and F0, follows from the
        // parameters alone (`initialize` starts the simulator from them; the input V first acts in
        // a step): listing them, and not V, tells a master there is no algebraic loop through V at
        // initialization (the attribute left out would mean "depends on every known", V included).
        let parameters: Vec<u32> = variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Parameter)
            .map(|(vr, _)| vr as u32)
            .collect();
        let on_parameters = |vr: usize| Dependency { vr: vr as u32, depends_on: Some(parameters.clone()) };
        ModelInfo {
            model_name: ActuatorNonlinear::IDENTIFIER,
            model_identifier: ActuatorNonlinear::IDENTIFIER,
            description: "Nonlinear hydraulic force actuator: valve lag with saturation and dead band, square-root \
                          orifices, chamber compliance, leakage, piston and environment mechanics, pressure limits"
                .into(),
            variables,
            outputs: [F, X, XSP, PI, PO, F_CONTACT].map(state_only).to_vec(),
            initial_unknowns: [F, X, XSP, PI, PO, F_CONTACT, F0].map(on_parameters).to_vec(),
            default_experiment: DefaultExperiment { start: 0.0, stop: 5.0, step: 1e-3 },
        }
    }

    fn new(_: &UncertaintyBox) -> Self {
        ActuatorNonlinear::default()
    }
}

impl Model for ActuatorNonlinear {
    fn initialize(&mut self, values: &[f64], t: f64) -> Result<(), String> {
        let params = params_from_values(values)?;
        let mut simulator = NonlinearSimulator::new(params).map_err(|e| e.to_string())?;
        simulator.set_time(t);
        self.simulator = Some(simulator);
        Ok(())
    }

    fn update_outputs(&mut self, values: &mut [f64]) {
        if let Some(a) = &self.simulator {
            values[F] = a.force_deviation();
            values[X] = a.position();
            values[XSP] = a.spool();
            values[PI] = a.pressure_i();
            values[PO] = a.pressure_o();
            values[F_CONTACT] = a.force();
            values[F0] = a.operating_point().force;
        }
    }

    fn do_step(&mut self, values: &mut [f64], _t: f64, h: f64) -> Result<(), String> {
        let a = self.simulator.as_mut().ok_or("not initialized")?;
        a.step(values[V], h).map_err(|e| e.to_string())?;
        self.update_outputs(values);
        Ok(())
    }

    /// `[xsp, x, v, Pi, Po, time, next integrator step (0 = none)]`.
    fn state(&self) -> Vec<f64> {
        let Some(a) = &self.simulator else { return Vec::new() };
        let mut s = a.state().to_vec();
        s.extend([a.time(), a.next_step().unwrap_or(0.0)]);
        s
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), String> {
        let a = self.simulator.as_mut().ok_or("not initialized")?;
        let [xsp, x, v, pi, po, t, h] = state else {
            return Err(format!("the nonlinear actuator has 7 state values, got {}", state.len()));
        };
        let s: State = [*xsp, *x, *v, *pi, *po];
        a.set_state(s).map_err(|e| e.to_string())?;
        a.set_time(*t);
        a.set_next_step(Some(*h));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_unknowns_depend_on_the_parameters_and_not_on_v() {
        let info = ActuatorNonlinear::info(&UncertaintyBox::paper());
        let parameters: Vec<u32> = (FIRST_PARAM as u32..info.variables.len() as u32).collect();
        assert!(parameters.iter().all(|&vr| info.variables[vr as usize].causality == Causality::Parameter));
        assert_eq!(info.initial_unknowns.len(), 7);
        for d in &info.initial_unknowns {
            let deps = d.depends_on.as_ref().expect("dependencies declared");
            assert_eq!(deps, &parameters, "{}", info.variables[d.vr as usize].name);
            assert!(!deps.contains(&(V as u32)));
        }
        // During the steps the outputs depend on the state only (V acts through the valve lag).
        assert!(info.outputs.iter().all(|d| d.depends_on.as_deref() == Some(&[][..])));
    }
}
