//! The library half of the `qft` program: what other crates (the end-to-end tests, the Python
//! package) use too.
//!
//! - [`host`]: a minimal FMI 2.0 co-simulation host over the C ABI, the way any FMI tool loads
//!   the exported FMUs; `qft campaign` runs its closed loops through it.
//! - [`write`]: the files `qft` writes (FMUs with their embedded binaries, SSP, Modelica, report).
//! - [`reproduction`]: the paper's figures beside ours, for `qft paper` and the report.
//! - [`step`]: the closed-loop step response, linear or around the nonlinear actuator.

pub mod host;
pub mod reproduction;
pub mod step;
pub mod write;
