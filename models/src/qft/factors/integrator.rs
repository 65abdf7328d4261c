//! The integrator `1/s`: integral action, so the force follows a constant reference with no
//! steady-state error.

use super::factor::{Factor, Variable};
use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct Integrator;

impl Factor for Integrator {
    fn name(&self) -> &'static str {
        "integrator"
    }

    fn variables(&self) -> &'static [Variable] {
        &[]
    }

    fn tf(&self, _: &[f64]) -> Tf {
        Tf { num: Poly::constant(1.0), den: Poly::new(vec![1.0, 0.0]) }
    }

    fn start(&self, _: (f64, f64)) -> Vec<f64> {
        Vec::new()
    }
}
