//! One error enum per domain: LTI algebra, plant files, design files, the nonlinear model and
//! its integrator, the QFT design engine.
//! Each variant names the thing that went wrong and carries the values that did.

use thiserror::Error;

/// Errors of the LTI algebra (polynomials, transfer functions, state space).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LtiError {
    /// A coefficient is NaN or infinite.
    #[error("{what}: coefficient {index} is {value}; every coefficient must be a finite number")]
    NotFinite { what: String, index: usize, value: f64 },
    /// The denominator is the zero polynomial.
    #[error("{what}: the denominator is zero; give at least one non-zero coefficient")]
    ZeroDenominator { what: String },
    /// The numerator degree exceeds the denominator degree, so no state-space realisation exists.
    #[error(
        "{what} is improper: numerator degree {num_degree} > denominator degree {den_degree}; \
         add poles so that the numerator degree is at most the denominator degree"
    )]
    Improper { what: String, num_degree: usize, den_degree: usize },
    /// A state vector of the wrong length was given to a simulation.
    #[error("state has {found} components; this system has {expected}")]
    WrongStateLength { expected: usize, found: usize },
    /// A time step or sample time that must be positive is not.
    #[error("{what} must be a positive finite number of seconds, got {value}")]
    BadTimeStep { what: String, value: f64 },
}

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
    /// A grid needs at least one point per parameter.
    #[error("points per parameter must be at least 1, got {points}")]
    TooFewPoints { points: usize },
}

/// Errors reading a design (the JSON file holding controller, prefilter and specs).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// The file could not be read from disk.
    #[error("cannot read design file {path}: {message}")]
    Io { path: String, message: String },
    /// The text is not valid JSON (or a number in it overflows); `message` gives the line and
    /// column, `field` the JSON path the parser had reached (empty at the top level).
    #[error("design file is not valid JSON{}: {message}", at(.field))]
    Syntax { field: String, message: String },
    /// A key is unknown, missing or duplicated, or a value has the wrong type; `field` is the JSON
    /// path of the value or object at fault (empty for the top level), `message` says what and
    /// where (line and column).
    #[error("design file{}: {message}", at(.field))]
    Format { field: String, message: String },
    /// An array that must hold values is empty (`expected` says what each value is).
    #[error("design file: `{field}` is empty; give at least one {expected}")]
    Empty { field: String, expected: String },
    /// A polynomial of a transfer function is zero: its `len` coefficients are all 0.
    #[error("design file: `{field}` is the zero polynomial ({len} coefficient(s), all 0); give a non-zero coefficient")]
    ZeroPolynomial { field: String, len: usize },
    /// A transfer function of the design is unusable.
    #[error("design file: {0}")]
    Lti(#[from] LtiError),
    /// A spec value is out of its allowed range.
    #[error("design file: `{field}` is {value}; it must be {allowed}")]
    BadSpec { field: String, value: f64, allowed: String },
}

/// `text` from a file with its control characters escaped (`\n`), so that a message stays one line.
pub(crate) fn one_line(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect()
}

/// ` at `field`` for a non-empty JSON path, for [`DesignError`]'s messages.
fn at(field: &str) -> String {
    if field.is_empty() { String::new() } else { format!(" at `{field}`") }
}

/// Errors of the nonlinear actuator and of its integrator ([`crate::ode`]).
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

/// Errors of the QFT design engine ([`crate::qft`]): a spec no controller of the structure can
/// meet, a correction that does not converge, a prefilter that cannot fit the band, or a bad
/// option. Each names the frequency and the bound involved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum QftDesignError {
    /// An option of the engine is out of range.
    #[error("design option `{field}` is {value}; it must be {allowed}")]
    BadOption { field: String, value: f64, allowed: String },
    /// No gain of the nominal loop, at any phase, meets a bound: the spec asks for less than
    /// the plant set can give at that frequency.
    #[error(
        "at {frequency} rad/s no nominal loop meets the {bound} bound at any phase: the spec is \
         tighter than the plant uncertainty allows there; widen it"
    )]
    EmptyBound { frequency: f64, bound: crate::bounds::BoundKind },
    /// No phase pair of the controller structure meets every bound; `frequency` and `bound` name
    /// the bound that rules out the most pairs (`pairs` of them).
    #[error(
        "no {structure} controller meets every bound: the {bound} bound at {frequency} rad/s rules \
         out {pairs} phase pairs; loosen that spec or choose a richer structure"
    )]
    StructureInfeasible { structure: String, frequency: f64, bound: crate::bounds::BoundKind, pairs: usize },
    /// Every controller meeting the bounds leaves the nominal closed loop unstable: to meet them
    /// the loop passes above the `bound` at `frequency` rad/s near -180 degrees, around `-1`.
    #[error(
        "every {structure} controller that meets the bounds makes the nominal closed loop unstable: it \
         passes above the {bound} bound at {frequency} rad/s, encircling -1; loosen that spec"
    )]
    NominallyUnstable { structure: String, frequency: f64, bound: crate::bounds::BoundKind },
    /// The dense-frequency correction still finds a violation after its last iteration.
    #[error(
        "the {bound} bound is still violated at {frequency} rad/s by {excess_db} dB after {iterations} \
         corrections; the spec is too tight for the structure"
    )]
    NotConverged { iterations: usize, frequency: f64, bound: crate::bounds::BoundKind, excess_db: f64 },
    /// No stable minimum-phase prefilter of the order (or of any order up to the limit tried)
    /// keeps every plant's `|F T|` in `[|Bl|, |Bu|]`; `frequency` is where the band is narrowest.
    #[error(
        "no prefilter of order up to {order} keeps |F T| between |Bl| and |Bu|: at {frequency} rad/s \
         |F| must lie in [{lower_db} dB, {upper_db} dB]"
    )]
    PrefilterInfeasible { order: usize, frequency: f64, lower_db: f64, upper_db: f64 },
    /// The structure gives an improper controller (PID: its gain grows without bound), which no
    /// FMU, simulation or design file can carry.
    #[error(
        "a {structure} controller is improper (its gain grows without bound at high frequency): it cannot be \
         realised, simulated or written as a design; choose the PDD2 structure"
    )]
    ImproperStructure { structure: String },
    /// The final robust analysis of the design found a spec not met (the engine writes nothing).
    #[error("the design fails the final check: {bound} at {frequency} rad/s is {value}, limit {limit}")]
    Verification { frequency: f64, bound: crate::bounds::BoundKind, value: f64, limit: f64 },
}

impl QftDesignError {
    /// True for the failures of loop shaping (no structure meets the bounds, every candidate is
    /// nominally unstable, the correction does not converge, a tracking bound is empty): the ones
    /// a smaller prefilter reserve may cure.
    pub fn is_shaping_failure(&self) -> bool {
        match self {
            QftDesignError::StructureInfeasible { .. }
            | QftDesignError::NominallyUnstable { .. }
            | QftDesignError::NotConverged { .. } => true,
            QftDesignError::EmptyBound { bound, .. } => *bound == crate::bounds::BoundKind::Tracking,
            _ => false,
        }
    }
}
