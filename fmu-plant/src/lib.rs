//! The FMI 2.0 co-simulation binary of both plant FMUs, `ActuatorLinear` and
//! `ActuatorNonlinear`: one shared library, packaged under each model identifier;
//! `fmi2Instantiate` picks the model by the GUID it is given. Models and plumbing are in
//! `models::fmu` and `models::fmi2`.

models::export_fmi2!(models::fmu::plant_factory);
