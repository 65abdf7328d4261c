//! The FMI 2.0 co-simulation binary of the `QftController` FMU. The model and the plumbing are in
//! `models::fmu::qft_controller` and `models::fmi2`.

models::export_fmi2!(models::fmu::controller_factory);
