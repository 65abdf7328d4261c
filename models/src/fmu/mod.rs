//! The models behind the FMUs, each small and alone; the FMI plumbing they share is in
//! [`crate::fmi2`], and [`registry`] is the one table that lists them.
//!
//! | FMU | module | binary | resource it reads |
//! |---|---|---|---|
//! | `ActuatorLinear` | [`actuator_linear`] | `fmu-plant` | `resources/plant.toml` (the plant file; nominal values become parameter start values) |
//! | `ActuatorNonlinear` | [`actuator_nonlinear`] | `fmu-plant` | `resources/plant.toml` |
//! | `QftController` | [`qft_controller`] | `fmu-controller` | `resources/design.json` (the design file) |
//! | `ForceReference` | [`force_reference`] | `fmu-controller` | none |
//!
//! May import: [`crate::fmi2`], [`crate::plant`], [`crate::qft`] (the design), [`crate::compensator`],
//! [`crate::lti`].

pub mod actuator_linear;
pub mod actuator_nonlinear;
pub mod force_reference;
pub mod model;
pub mod qft_controller;
pub mod registry;
mod shared;

pub use model::{Binary, FmuModel, Source, Sources};
pub use registry::{Entry, FMUS, controller_factory, entry, plant_factory};
