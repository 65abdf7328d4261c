//! What more than one FMU model uses: the exact-step limit of the state-space models, the ten
//! Table-1 parameters as FMU variables and the actuators' voltage input.

use crate::fmi2::info::Variable;
use crate::plant::{Param, Plant};

/// The largest `||A||_1 h` for which a model integrates exactly over a step of `h` seconds
/// (`exp(A h)` by scaling and squaring). Beyond it the matrix powers the algorithm takes overflow
/// to infinity and its number of squarings with them: the call would never return. At 1e15 the
/// powers stay below 1e150 and about 50 squarings suffice; the paper's plant (1-norm 7.2e5)
/// allows steps up to 1e9 s, far beyond any meaningful communication step.
const MAX_NORM_STEP: f64 = 1e15;

/// The 1-norm (largest absolute column sum) of `a`; NaN if an entry is.
pub(super) fn one_norm(a: &nalgebra::DMatrix<f64>) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, |m, s| if s.is_nan() || s > m { s } else { m })
}

/// Refuses a step (or sample time) `h` too long to integrate exactly for a state matrix of
/// 1-norm `norm` (see [`MAX_NORM_STEP`]); `what` names `h` for the message.
pub(super) fn check_norm_step(norm: f64, h: f64, what: &str) -> Result<(), String> {
    if norm * h <= MAX_NORM_STEP {
        return Ok(());
    }
    Err(format!(
        "{what} = {h} s is too long to integrate exactly (the state matrix has 1-norm {norm:e}; norm times step \
         must stay below {MAX_NORM_STEP:e}): take shorter steps"
    ))
}

/// The ten Table-1 parameters as fixed FMU parameters starting at `p`.
/// Each with `min = 0`, so that a tool refuses a negative mass, area or stiffness before the FMU
/// does (FMI's `min` is inclusive: the FMU itself also refuses a zero where physics does).
pub(super) fn plant_parameters(p: &Plant) -> Vec<Variable> {
    Param::ALL
        .iter()
        .map(|&q| Variable::parameter(q.name(), Some(q.unit()), p.get(q), q.description()).with_min(0.0))
        .collect()
}

/// The ten Table-1 parameters read back from `values[first..]`, each checked.
pub(super) fn plant_from_values(values: &[f64], first: usize) -> Result<Plant, String> {
    let mut p = Plant([0.0; 10]);
    for (i, &q) in Param::ALL.iter().enumerate() {
        let v = q.check(q.name(), values[first + i]).map_err(|e| e.to_string())?;
        p.set(q, v);
    }
    Ok(p)
}

/// The valve voltage input `V` of both actuator models, `why_start` saying what its start value
/// of 0.01 V shows in a plain run of that model.
pub(super) fn valve_voltage(why_start: &str) -> Variable {
    Variable::input("V", "V", 0.01, &format!("valve voltage ({why_start})"))
}
