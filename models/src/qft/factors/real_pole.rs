//! A real pole `1/(s/p + 1)`: the filter pole that makes a PDD2 controller proper (the paper's
//! is at 130 rad/s).

use super::factor::{Factor, Variable, first_order};
use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct RealPole;

impl Factor for RealPole {
    fn name(&self) -> &'static str {
        "real pole"
    }

    fn variables(&self) -> &'static [Variable] {
        &[Variable::Frequency("p")]
    }

    fn tf(&self, x: &[f64]) -> Tf {
        Tf { num: Poly::constant(1.0), den: first_order(x[0]) }
    }

    fn start(&self, _: (f64, f64)) -> Vec<f64> {
        vec![130.0]
    }
}
