//! # models: the shared core of hydraulic-qft
//!
//! Everything the `qft` program and the FMUs compute lives here, once.
//!
//! ## A tour
//!
//! Polynomials and transfer functions use python-control's vocabulary and its coefficient
//! order (descending powers of `s`):
//!
//! ```
//! use models::tf::Tf;
//! // 1/(0.035 s + 1): the valve lag of the paper, -3 dB at its corner frequency.
//! let lag = Tf::new(vec![1.0], vec![0.035, 1.0], "valve").unwrap();
//! assert!((lag.mag_db(1.0 / 0.035) + 3.0103).abs() < 1e-4);
//! let closed = lag.series(&Tf::gain(10.0)).feedback(&Tf::gain(1.0));
//! assert!((closed.dcgain() - 10.0 / 11.0).abs() < 1e-12);
//! ```
//!
//! The actuator of the paper is [`actuator::Actuator::paper`]: ten uncertain parameters with
//! SI units. A plant set is a Cartesian grid over any of them:
//!
//! ```
//! use models::actuator::{grid, Actuator, Param};
//! let plants = grid(&Actuator::paper(), &Param::ALL, 3).unwrap();
//! assert_eq!(plants.len(), 59049);
//! let (gain_db, phase_deg) = plants[0].nichols(5.0);
//! assert!(gain_db > 61.0 && phase_deg < -97.0);
//! ```
//!
//! The robust analysis of a controller `K` and prefilter `F` over such a set is
//! [`analysis::analyze`]; the paper's own `K`, `F` and specs are [`design::Design::paper`].
//!
//! ## Modules
//! - [`poly`], [`tf`], [`ss`]: LTI algebra, frequency response, ZOH discretisation, simulation.
//! - [`actuator`]: the linear plant `G(s; p)`, the uncertainty box, plant files, plant grids.
//! - [`nonlinear`] and [`ode`]: the nonlinear actuator and its error-controlled integrator.
//! - [`specs`]: the paper's tracking bounds and design frequencies.
//! - [`design`]: a design (controller, prefilter, specs) and its JSON file.
//! - [`analysis`]: robust analysis over a plant set.
//! - [`templates`], [`bounds`], [`shaping`], [`prefilter`]: the QFT design steps (templates and
//!   their outlines, Horowitz bounds and the U-contour, fixed-structure loop shaping, LP prefilter).
//! - [`qft`]: the design engine that runs them, checks densely, corrects and verifies.
//! - [`compensator`]: `u = sat(K (F r - y))` as it runs, continuous or sampled, with anti-windup.
//! - [`fmi2`] and [`fmu`]: the FMI 2.0 co-simulation plumbing, written once, and the three models
//!   behind the FMUs.
//! - [`step_info`]: overshoot, rise and settling time, steady-state error of a step response.
//! - [`paper`]: the paper's published figures, the reference of the reproduction.
//! - [`error`]: one error enum per domain.

pub mod actuator;
pub mod analysis;
pub mod bounds;
pub mod compensator;
pub mod design;
pub mod error;
pub mod fmi2;
pub mod fmu;
pub mod nonlinear;
pub mod ode;
pub mod paper;
pub mod poly;
pub mod prefilter;
pub mod qft;
pub mod shaping;
pub mod specs;
pub mod ss;
pub mod step_info;
pub mod templates;
pub mod tf;
