//! The library half of the `qft` program: what other crates (the end-to-end tests) use too.
//!
//! - [`host`]: a minimal FMI 2.0 co-simulation host over the C ABI, the way any FMI tool loads
//!   the exported FMUs; `qft campaign` runs its closed loops through it.

pub mod host;
