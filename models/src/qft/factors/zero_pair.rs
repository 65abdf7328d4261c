//! A second-order numerator `s^2/wn^2 + 2 zeta s/wn + 1`: the PID/PDD2 numerator
//! `k1 + k2 s + k3 s^2` up to its gain, complex zeros for `zeta < 1`, two real ones above.

use super::factor::{Factor, Variable, second_order};
use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct ZeroPair;

/// The paper's PDD2 numerator `0.004 + 0.002 s + 4.9778e-5 s^2`: `wn = sqrt(k1/k3)`,
/// `zeta = k2 / (2 sqrt(k1 k3))`.
const PAPER: [f64; 3] = [0.004, 0.002, 4.9778e-5];

impl Factor for ZeroPair {
    fn name(&self) -> &'static str {
        "zero pair"
    }

    fn variables(&self) -> &'static [Variable] {
        &[Variable::Frequency("wn"), Variable::Damping { name: "zeta", lo: 0.1, hi: 10.0 }]
    }

    fn tf(&self, x: &[f64]) -> Tf {
        Tf { num: second_order(x[0], x[1]), den: Poly::constant(1.0) }
    }

    fn start(&self, _: (f64, f64)) -> Vec<f64> {
        let [k1, k2, k3] = PAPER;
        vec![(k1 / k3).sqrt(), k2 / (2.0 * (k1 * k3).sqrt())]
    }
}
