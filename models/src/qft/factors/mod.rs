//! # factors: the building blocks of a controller structure
//!
//! Each kind of factor is one file; [`factor`] holds the trait they implement. A factor is a
//! transfer function of a few search variables (corner frequencies in rad/s, damping ratios),
//! of unit gain at DC where it has one, so that the loop gain is one number searched apart from
//! the shape: see [`crate::qft::structures`] for how factors make a structure and
//! [`crate::qft::search`] for the search over them.
//!
//! Adding a kind of factor is adding one file here and one `pub use` below.

pub mod factor;
pub mod integrator;
pub mod lead_lag;
pub mod low_pass;
pub mod notch;
pub mod real_pole;
pub mod zero_pair;

pub use factor::{Factor, Variable};
pub use integrator::Integrator;
pub use lead_lag::LeadLag;
pub use low_pass::LowPass;
pub use notch::Notch;
pub use real_pole::RealPole;
pub use zero_pair::ZeroPair;
