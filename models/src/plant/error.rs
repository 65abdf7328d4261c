//! The errors of the plant wing: reading a plant file, and the nonlinear actuator with its
//! integrator. Each variant names the thing that went wrong and carries the values that did.

use thiserror::Error;

use crate::files::one_line;

/// Errors reading a plant description (the TOML parameter table).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlantError {
    /// The file could not be read from disk.
    #[error("cannot read plant file {path}: {message}")]
    Io { path: String, message: String },
    /// The text is not valid TOML (including a duplicate key or table); `line` and `column` (in
    /// characters, both from 1) are where the parser stopped.
    #[error("plant file is not valid TOML: line {line}, column {column}: {message}")]
    Syntax { line: usize, column: usize, message: String },
    /// A top-level table names no known parameter.
    #[error("unknown parameter `{}`; the parameters are {allowed}", one_line(.name))]
    UnknownParameter { name: String, allowed: String },
    /// A parameter table holds a key other than nominal, min, max, unit.
    #[error("parameter `{param}`: unknown key `{}`; the keys are nominal, min, max, unit", one_line(.key))]
    UnknownKey { param: String, key: String },
    /// A parameter is absent.
    #[error("parameter `{param}` is missing; add a [{param}] table with nominal, min, max, unit")]
    MissingParameter { param: String },
    /// A parameter's entry is not a table (`found` is the TOML type it is).
    #[error("parameter `{param}` must be a table with nominal, min, max, unit, not {found}")]
    NotATable { param: String, found: String },
    /// A field of a parameter table is absent.
    #[error("parameter `{param}`: field `{field}` is missing")]
    MissingField { param: String, field: String },
    /// A field has the wrong TOML type (`found` is the type it has).
    #[error("parameter `{param}`: field `{field}` must be {expected}, not {found}")]
    WrongType { param: String, field: String, expected: String, found: String },
    /// A number the model cannot hold: an integer beyond 64 bits (`text` as written).
    #[error("parameter `{param}`: field `{field}` is {text}: {reason}")]
    BadNumber { param: String, field: String, text: String, reason: String },
    /// A number is NaN or infinite.
    #[error("parameter `{param}`: field `{field}` is {value}; it must be a finite number")]
    NotFinite { param: String, field: String, value: f64 },
    /// The unit is not the SI unit the model works in.
    #[error("parameter `{param}`: unit `{}` is not accepted; write the value in {expected}", one_line(.found))]
    WrongUnit { param: String, found: String, expected: String },
    /// `min` is greater than `max`.
    #[error("parameter `{param}`: min {min} is greater than max {max}")]
    MinAboveMax { param: String, min: f64, max: f64 },
    /// The nominal value lies outside `[min, max]`.
    #[error("parameter `{param}`: nominal {nominal} is outside [min, max] = [{min}, {max}]")]
    NominalOutOfRange { param: String, nominal: f64, min: f64, max: f64 },
    /// A value is outside what the physics allows (a negative mass, a negative time constant).
    #[error("parameter `{param}`: field `{field}` is {value}; it must be {allowed}")]
    Unphysical { param: String, field: String, value: f64, allowed: String },
    /// A name in a list of parameters to vary is not a parameter.
    #[error("`{name}` is not a parameter; choose from {allowed}")]
    UnknownVaried { name: String, allowed: String },
    /// A box can only be scaled about its nominal by a finite factor of at least 0.
    #[error("scale {scale} of the box is not allowed; give a finite number of at least 0 (1 is the box itself)")]
    BadScale { scale: f64 },
    /// A grid needs at least one point per parameter.
    #[error("points per parameter must be at least 1, got {points}")]
    TooFewPoints { points: usize },
}

/// Errors of the nonlinear actuator and of its integrator ([`super::ode`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NonlinearError {
    /// A parameter, setting, input or state component is NaN or infinite.
    #[error("`{field}` is {value}; give a finite number")]
    NotFinite { field: String, value: f64 },
    /// A parameter, setting, input or state component is outside what the physics or the
    /// numerics allow.
    #[error("`{field}` is {value}; it must be {allowed}")]
    OutOfRange { field: String, value: f64, allowed: String },
    /// A vector has the wrong number of components.
    #[error("{field} has {found} components; it must have {expected}")]
    WrongLength { field: String, expected: usize, found: usize },
    /// An integration interval that is not finite or runs backwards.
    #[error("cannot integrate from t0 = {t0} s to t1 = {t1} s; give finite times with t1 >= t0")]
    BadInterval { t0: f64, t1: f64 },
    /// The right-hand side returned NaN or infinity, at the start or at every step size tried.
    #[error(
        "the right-hand side is not finite in component {index} at t = {t} s, even for the smallest \
         step; check the model's parameters and state there"
    )]
    NonFiniteRhs { t: f64, index: usize },
    /// The error control needed a step below `h_min`.
    #[error(
        "the step size fell to {h} s at t = {t} s, below h_min = {h_min} s: the system is too stiff or \
         discontinuous there for an explicit method; loosen rtol/atol or lower h_min"
    )]
    StepTooSmall { t: f64, h: f64, h_min: f64 },
    /// One call needed more step attempts than allowed.
    #[error(
        "gave up at t = {t} s after {steps} step attempts on the way to t = {t_end} s; raise max_steps \
         or integrate over a shorter interval"
    )]
    TooManySteps { t: f64, t_end: f64, steps: usize },
    /// The piston left the stroke over which both chambers keep at least 1% of `V0`.
    #[error(
        "the piston reached x = {x} m, outside the modelled stroke [{x_min}, {x_max}] m where both \
         chambers keep 1% of their volume V0 = C beta; lower the voltage, or raise ke or beta"
    )]
    OutOfStroke { x: f64, x_min: f64, x_max: f64 },
}
