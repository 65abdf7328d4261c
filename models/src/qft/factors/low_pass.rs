//! A complex-pole low-pass `1/(s^2/w^2 + 2 zeta s/w + 1)`: a second-order roll-off, so the
//! controller's gain falls above `w` instead of staying at its high-frequency level.

use super::factor::{Factor, Variable, second_order};
use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct LowPass;

impl Factor for LowPass {
    fn name(&self) -> &'static str {
        "low-pass"
    }

    fn variables(&self) -> &'static [Variable] {
        &[Variable::Frequency("w"), Variable::Damping { name: "zeta", lo: 0.2, hi: 2.0 }]
    }

    fn tf(&self, x: &[f64]) -> Tf {
        Tf { num: Poly::constant(1.0), den: second_order(x[0], x[1]) }
    }

    /// At the top of the range, well damped: nearly no effect inside it.
    fn start(&self, frequencies: (f64, f64)) -> Vec<f64> {
        vec![frequencies.1, 0.7]
    }
}
