//! The models behind the three FMUs, each small and alone; the FMI plumbing they share is in
//! [`crate::fmi2`].
//!
//! | FMU | module | resource it reads |
//! |---|---|---|
//! | `ActuatorLinear` | [`actuator_linear`] | `resources/plant.toml` (the plant file; nominal values become parameter start values) |
//! | `ActuatorNonlinear` | [`actuator_nonlinear`] | `resources/plant.toml` |
//! | `QftController` | [`qft_controller`] | `resources/design.json` (the design file) |
//! | `ForceReference` | [`force_reference`] | none |
//!
//! The two plant FMUs share one binary, the controller and the reference another:
//! `fmi2Instantiate` picks the model whose GUID it is given.

pub mod actuator_linear;
pub mod actuator_nonlinear;
pub mod force_reference;
pub mod qft_controller;

use std::path::Path;

use crate::fmi2::info::{ModelInfo, Variable};
use crate::fmi2::instance::Model;
use crate::plant::{Param, Plant, UncertaintyBox};
use crate::qft::design::Design;

/// The largest `||A||_1 h` for which a model integrates exactly over a step of `h` seconds
/// (`exp(A h)` by scaling and squaring). Beyond it the matrix powers the algorithm takes overflow
/// to infinity and its number of squarings with them: the call would never return. At 1e15 the
/// powers stay below 1e150 and about 50 squarings suffice; the paper's plant (1-norm 7.2e5)
/// allows steps up to 1e9 s, far beyond any meaningful communication step.
const MAX_NORM_STEP: f64 = 1e15;

/// The 1-norm (largest absolute column sum) of `a`; NaN if an entry is.
fn one_norm(a: &nalgebra::DMatrix<f64>) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, |m, s| if s.is_nan() || s > m { s } else { m })
}

/// Refuses a step (or sample time) `h` too long to integrate exactly for a state matrix of
/// 1-norm `norm` (see [`MAX_NORM_STEP`]); `what` names `h` for the message.
fn check_norm_step(norm: f64, h: f64, what: &str) -> Result<(), String> {
    if norm * h <= MAX_NORM_STEP {
        return Ok(());
    }
    Err(format!(
        "{what} = {h} s is too long to integrate exactly (the state matrix has 1-norm {norm:e}; norm times step \
         must stay below {MAX_NORM_STEP:e}): take shorter steps"
    ))
}

/// Reads `resources/<file>` of an unpacked FMU.
fn read_resource(folder: Option<&Path>, file: &str) -> Result<String, String> {
    let folder = folder.ok_or(format!("no resource location given; this FMU needs resources/{file}"))?;
    let path = folder.join(file);
    std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// The ten Table-1 parameters as fixed FMU parameters starting at `p`.
fn plant_parameters(p: &Plant) -> Vec<Variable> {
    Param::ALL.iter().map(|&q| Variable::parameter(q.name(), Some(q.unit()), p.get(q), q.description())).collect()
}

/// The ten Table-1 parameters read back from `values[first..]`, each checked.
fn plant_from_values(values: &[f64], first: usize) -> Result<Plant, String> {
    let mut p = Plant([0.0; 10]);
    for (i, &q) in Param::ALL.iter().enumerate() {
        let v = q.check(q.name(), values[first + i]).map_err(|e| e.to_string())?;
        p.set(q, v);
    }
    Ok(p)
}

/// The factory of the plant binary: `ActuatorLinear` or `ActuatorNonlinear`, by GUID.
pub fn plant_factory(guid: &str, resources: Option<&Path>) -> Result<(ModelInfo, Box<dyn Model>), String> {
    let actuator =
        UncertaintyBox::from_toml_str(&read_resource(resources, "plant.toml")?).map_err(|e| e.to_string())?;
    let (linear, nonlinear) = (actuator_linear::info(&actuator), actuator_nonlinear::info(&actuator));
    if guid == linear.guid() {
        Ok((linear, Box::new(actuator_linear::ActuatorLinear::default())))
    } else if guid == nonlinear.guid() {
        Ok((nonlinear, Box::new(actuator_nonlinear::ActuatorNonlinear::default())))
    } else {
        Err(format!(
            "GUID {guid} is neither ActuatorLinear's {} nor ActuatorNonlinear's {} for this resources/plant.toml: \
             modelDescription.xml and the binary come from different exports",
            linear.guid(),
            nonlinear.guid()
        ))
    }
}

/// The factory of the controller binary: `QftController`, or `ForceReference` by its GUID.
pub fn controller_factory(guid: &str, resources: Option<&Path>) -> Result<(ModelInfo, Box<dyn Model>), String> {
    let reference = force_reference::info();
    if guid == reference.guid() {
        return Ok((reference, Box::new(force_reference::ForceReference::default())));
    }
    let design = Design::from_json(&read_resource(resources, "design.json")?).map_err(|e| e.to_string())?;
    let info = qft_controller::info(&design);
    if guid != info.guid() {
        return Err(format!(
            "GUID {guid} is not QftController's {} for this resources/design.json: modelDescription.xml and the \
             binary come from different exports",
            info.guid()
        ));
    }
    Ok((info, Box::new(qft_controller::QftController::for_design(&design))))
}
