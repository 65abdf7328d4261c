//! # lti: linear time-invariant algebra
//!
//! Polynomials ([`poly`]), transfer functions ([`tf`]) and state space ([`ss`]) in
//! python-control's vocabulary and coefficient order (descending powers of `s`): frequency
//! response, series and feedback, exact ZOH discretisation, simulation.
//!
//! May import: nothing of the project (only nalgebra and num-complex). Everything else builds on it.

pub mod error;
pub mod poly;
pub mod ss;
pub mod tf;

pub use error::LtiError;
