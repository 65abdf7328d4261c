//! A first-order lead or lag `(s/z + 1)/(s/p + 1)`, searched as its centre `wc = sqrt(z p)` and
//! its ratio `p/z`: a lead for `p/z > 1` (a phase lift peaking at `wc`), a lag for `p/z < 1` (a
//! gain drop above `wc`). The ratio stays within 1/30..30 (at most 69 degrees of lead or lag per
//! factor), where a lead or lag is of use; two in series give more.

use super::factor::{Factor, Variable, first_order};
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct LeadLag;

impl Factor for LeadLag {
    fn name(&self) -> &'static str {
        "lead/lag"
    }

    fn variables(&self) -> &'static [Variable] {
        &[Variable::Frequency("wc"), Variable::Ratio { name: "p/z", lo: 1.0 / 30.0, hi: 30.0 }]
    }

    fn tf(&self, x: &[f64]) -> Tf {
        let (wc, ratio) = (x[0], x[1]);
        let (z, p) = (wc / ratio.sqrt(), wc * ratio.sqrt());
        Tf { num: first_order(z), den: first_order(p) }
    }

    /// The paper's lag `(0.0623 s + 1)/(0.1295 s + 1)`.
    fn start(&self, _: (f64, f64)) -> Vec<f64> {
        let (z, p): (f64, f64) = (1.0 / 0.0623, 1.0 / 0.1295);
        vec![(z * p).sqrt(), p / z]
    }
}
