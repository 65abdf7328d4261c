//! FMI 2.0 co-simulation FMU of the QFT compensator (`QftController`).
//! The C ABI arrives with issue 4; the compensator it wraps lives in the `models` crate.
