//! # qft: robust QFT design and analysis
//!
//! The steps of a QFT design, each in its own file, in the order the engine runs them:
//! - [`specs`]: what the design must meet (tracking bounds `Bu`/`Bl`, design frequencies, `M`);
//! - [`templates`]: the plant set at one frequency on the Nichols chart, with its outlines;
//! - [`bounds`]: Horowitz bounds from a template and a point spec, and the U-contour;
//! - [`factors`] and [`structures`]: the controller factors (one file per kind) and the library
//!   of structures made of them;
//! - [`search`]: the global search over a structure's shapes, the gain exact from the bounds;
//! - [`shaping`]: the paper's fixed-structure loop shaping by phase pairs (`qft paper`);
//! - [`prefilter`]: the LP fit of the prefilter `F`;
//! - [`analysis`]: the robust analysis of a design over a plant set (also `qft analyze`);
//! - [`engine`]: the pipeline that runs them, checks densely, corrects and verifies;
//! - [`design`]: a design (controller, prefilter, specs) and its JSON file;
//! - [`error`]: [`DesignError`] (design files) and [`QftDesignError`] (the engine).
//!
//! May import: [`crate::lti`], [`crate::plant`], [`crate::paper`] and the file helpers. Nothing of
//! the FMUs or the compensator.

pub mod analysis;
pub mod bounds;
pub mod design;
pub mod engine;
pub mod error;
pub mod factors;
pub mod prefilter;
pub mod search;
pub mod shaping;
pub mod specs;
pub mod structures;
pub mod templates;

pub use error::{DesignError, QftDesignError};
