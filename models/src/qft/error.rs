//! The errors of the QFT wing: reading a design file, and the design engine. Each variant names
//! the thing that went wrong and carries the values that did.

use serde::Serialize;
use thiserror::Error;

use super::bounds::BoundKind;
use super::search::Stop;
use crate::lti::LtiError;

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
    #[error("design file: `{field}` is {value:?}; it must be {allowed}")]
    BadSpec { field: String, value: f64, allowed: String },
    /// An array holds more values than the reader allows: `len` of at most `max`. Bounds the
    /// work a design file can ask for (a controller of order 100 takes minutes to analyse).
    #[error("design file: `{field}` has {len} {what}; at most {max} are allowed ({why})")]
    TooLong { field: String, len: usize, max: usize, what: String, why: String },
    /// A coefficient outside `[COEFFICIENT_MIN, COEFFICIENT_MAX]` in magnitude (0 aside): its
    /// products in the loop polynomials would overflow or underflow.
    #[error(
        "design file: `{field}` is {value:e}; a coefficient must be 0 or of magnitude between {min:e} and {max:e} \
         (scale num and den together: the transfer function is the same)"
    )]
    Coefficient { field: String, value: f64, min: f64, max: f64 },
    /// The frequency response of a transfer function is not finite at `frequency` (a pole on the
    /// imaginary axis there).
    #[error(
        "design file: `{field}` has no finite response at {frequency} rad/s (a pole on the imaginary axis); \
         move the pole off the axis"
    )]
    NoResponse { field: String, frequency: f64 },
}

/// ` at `field`` for a non-empty JSON path, for [`DesignError`]'s messages.
fn at(field: &str) -> String {
    if field.is_empty() { String::new() } else { format!(" at `{field}`") }
}

/// Why a richer structure is the advice, not a looser spec (see [`QftDesignError::SpecInfeasible`]).
const RICHER: &str = " (the specs are not the obstacle: `qft design` reports a spec as infeasible where no loop \
                      value meets all its bounds together at a design frequency)";

/// Three decimals, or three significant digits below 0.01 (a miss of 2e-4 dB is not "0.000").
fn three_digits(x: f64) -> String {
    if x != 0.0 && x.abs() < 0.01 { format!("{x:.2e}") } else { format!("{x:.3}") }
}

/// What to do after a search that found nothing, from what stopped it.
fn advice(stopped: Option<Stop>) -> &'static str {
    match stopped {
        Some(Stop::Budget) => "the whole budget was spent: give a larger --budget or a richer structure",
        Some(Stop::TimeLimit) => "stopped by the time limit: give a larger --time-limit or a richer structure",
        Some(Stop::Cancelled) => "cancelled before the budget was spent",
        None => "every search converged before the budget ran out: give a richer structure",
    }
}

/// Up to where the tracking spec asks for feedback, as a clause of the message.
fn feedback(up_to: Option<f64>) -> String {
    up_to.map_or(String::new(), |w| format!("; {}", super::specs::feedback_asked(w)))
}

/// The kinds of `bounds`, joined with "and".
fn kinds(bounds: &[BoundKind]) -> String {
    bounds.iter().map(BoundKind::to_string).collect::<Vec<_>>().join(" and ")
}

/// Errors of the QFT design engine ([`super::engine`]) and of the paper's phase-pair shaping
/// ([`super::shaping`]): a spec no controller of any structure can meet, no design found by the
/// search, a prefilter that cannot fit the band, or a bad option. Each names the frequency and
/// the bound involved. Serialised (`qft design --json`, the Python package's `DesignError`) as
/// an object whose `kind` names the variant in snake case, beside its fields.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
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
    EmptyBound { frequency: f64, bound: BoundKind },
    /// No phase pair of the controller structure meets every bound; `frequency` and `bound` name
    /// the bound that rules out the most pairs (`pairs` of them).
    #[error(
        "no {structure} controller meets every bound: the {bound} bound at {frequency} rad/s rules \
         out {pairs} phase pairs; a controller of a richer structure is needed{RICHER}"
    )]
    StructureInfeasible { structure: String, frequency: f64, bound: BoundKind, pairs: usize },
    /// Every controller meeting the bounds leaves the nominal closed loop unstable: to meet them
    /// the loop passes above the `bound` at `frequency` rad/s near -180 degrees, around `-1`.
    #[error(
        "every {structure} controller that meets the bounds makes the nominal closed loop unstable: it \
         passes above the {bound} bound at {frequency} rad/s, encircling -1; a controller of a richer \
         structure is needed{RICHER}"
    )]
    NominallyUnstable { structure: String, frequency: f64, bound: BoundKind },
    /// At a design frequency no loop value, at any phase, meets the `bounds` together, though
    /// each alone can be met: no controller of any structure meets these specs.
    #[error(
        "at {frequency} rad/s no loop value at any phase meets the {} bounds together: no controller of \
         any structure meets these specs; loosen one of them there",
        kinds(.bounds)
    )]
    SpecInfeasible { frequency: f64, bounds: Vec<BoundKind> },
    /// The search found no shape of any structure tried that meets every bound with a stable
    /// nominal loop: `best` (a structure name) came closest, missing the `bound` at `frequency`
    /// by `violation_db`, after `evaluations` shapes scored of the `budget`. `stopped` says what
    /// ended it: the work budget (`budget`; a larger `--budget` may find one), the time limit
    /// (`time_limit`), or neither (`null`: every search converged and no restart can start from
    /// its candidate; only a richer structure helps).
    #[error(
        "no design found: the closest candidate ({best}) misses the {bound} bound at {frequency:.4} rad/s \
         by {} dB; tried {} in {seconds:.1} s, {evaluations} of {budget} shapes scored{}; {}{RICHER}",
        three_digits(*.violation_db),
        .structures.join(", "),
        feedback(*.feedback_up_to),
        advice(*.stopped)
    )]
    NotFound {
        structures: Vec<String>,
        best: String,
        frequency: f64,
        bound: BoundKind,
        violation_db: f64,
        seconds: f64,
        evaluations: usize,
        budget: usize,
        stopped: Option<Stop>,
        /// Up to where the tracking spec asks for feedback, rad/s
        /// ([`super::specs::Specs::feedback_up_to`]): how hard the box is, whatever the search did.
        feedback_up_to: Option<f64>,
    },
    /// No stable minimum-phase prefilter of the order (or of any order up to the limit tried)
    /// keeps every plant's `|F T|` in `[|Bl|, |Bu|]`; `frequency` is where the band is narrowest.
    #[error(
        "no prefilter of order up to {order} keeps |F T| between |Bl| and |Bu|: at {frequency} rad/s \
         |F| must lie in [{lower_db} dB, {upper_db} dB]"
    )]
    PrefilterInfeasible { order: usize, frequency: f64, lower_db: f64, upper_db: f64 },
    /// The caller's cancel flag ([`super::engine::Options::cancel`]) was set while the engine
    /// computed templates or bounds (a cancel during a search ends it as a
    /// [`QftDesignError::NotFound`] stopped by [`Stop::Cancelled`]).
    #[error("the design was cancelled")]
    Cancelled,
    /// The final robust analysis of the design found a spec not met (the engine writes nothing).
    #[error("the design fails the final check: {bound} at {frequency} rad/s is {value}, limit {limit}")]
    Verification { frequency: f64, bound: BoundKind, value: f64, limit: f64 },
}
