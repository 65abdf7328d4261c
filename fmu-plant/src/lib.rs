//! FMI 2.0 co-simulation FMUs of the hydraulic actuator (`ActuatorLinear`, `ActuatorNonlinear`).
//! The C ABI arrives with issue 4; the models it wraps live in the `models` crate.
