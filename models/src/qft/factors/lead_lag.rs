//! A first-order lead or lag `(s/z + 1)/(s/p + 1)`: a lead for `p > z` (phase lift around
//! `sqrt(z p)`), a lag for `p < z` (gain drop above `p`).

use super::factor::{Factor, Variable, first_order};
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct LeadLag;

impl Factor for LeadLag {
    fn name(&self) -> &'static str {
        "lead/lag"
    }

    fn variables(&self) -> &'static [Variable] {
        &[Variable::Frequency("z"), Variable::Frequency("p")]
    }

    fn tf(&self, x: &[f64]) -> Tf {
        Tf { num: first_order(x[0]), den: first_order(x[1]) }
    }

    /// The paper's lag `(0.0623 s + 1)/(0.1295 s + 1)`.
    fn start(&self, _: (f64, f64)) -> Vec<f64> {
        vec![1.0 / 0.0623, 1.0 / 0.1295]
    }
}
