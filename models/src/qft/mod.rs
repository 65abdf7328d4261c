//! # qft: robust QFT design and analysis
//!
//! The steps of a QFT design, each in its own file, in the order the engine runs them:
//! - [`specs`]: what the design must meet (tracking bounds `Bu`/`Bl`, design frequencies, `M`);
//! - [`templates`]: the plant set at one frequency on the Nichols chart, with its outlines;
//! - [`bounds`]: Horowitz bounds from a template and a point spec, and the U-contour;
//! - [`shaping`]: fixed-structure loop shaping against the bounds;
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
pub mod prefilter;
pub mod shaping;
pub mod specs;
pub mod templates;

pub use error::{DesignError, QftDesignError};
