//! A notch `(s^2/w^2 + 2 zeta_z s/w + 1)/(s^2/w^2 + 2 zeta_p s/w + 1)`: a dip of
//! `zeta_z/zeta_p` at `w` (a peak for `zeta_z > zeta_p`), unit gain far from it. The dampings stay
//! at 0.1 or more: a deeper, narrower notch would pass between the frequencies the bounds are
//! computed at.

use super::factor::{Factor, Variable, second_order};
use crate::lti::tf::Tf;

#[derive(Debug)]
pub struct Notch;

impl Factor for Notch {
    fn name(&self) -> &'static str {
        "notch"
    }

    fn variables(&self) -> &'static [Variable] {
        &[
            Variable::Frequency("w"),
            Variable::Damping { name: "zeta_z", lo: 0.1, hi: 2.0 },
            Variable::Damping { name: "zeta_p", lo: 0.1, hi: 2.0 },
        ]
    }

    fn tf(&self, x: &[f64]) -> Tf {
        Tf { num: second_order(x[0], x[1]), den: second_order(x[0], x[2]) }
    }

    /// Neutral: equal dampings (0.5), at the log-middle of the frequency range.
    fn start(&self, frequencies: (f64, f64)) -> Vec<f64> {
        vec![(frequencies.0 * frequencies.1).sqrt(), 0.5, 0.5]
    }
}
