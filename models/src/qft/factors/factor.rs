//! The [`Factor`] trait every kind of controller factor implements, and its search [`Variable`]s.

use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

/// One search variable of a factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Variable {
    /// A corner or natural frequency (rad/s), searched log-uniformly over the frequency range of
    /// the search (from the lowest design frequency to ten times the highest).
    Frequency(&'static str),
    /// A damping ratio, searched log-uniformly over `[lo, hi]`.
    Damping { name: &'static str, lo: f64, hi: f64 },
    /// A ratio of two frequencies, searched log-uniformly over `[lo, hi]`.
    Ratio { name: &'static str, lo: f64, hi: f64 },
}

impl Variable {
    pub fn name(&self) -> &'static str {
        match *self {
            Variable::Frequency(name) | Variable::Damping { name, .. } | Variable::Ratio { name, .. } => name,
        }
    }

    /// The search range `[lo, hi]` of the variable, given the frequency range of the search.
    pub fn range(&self, frequencies: (f64, f64)) -> (f64, f64) {
        match *self {
            Variable::Frequency(_) => frequencies,
            Variable::Damping { lo, hi, .. } | Variable::Ratio { lo, hi, .. } => (lo, hi),
        }
    }

    /// The value at `u` in `[0, 1]`, log-uniform over the range.
    pub fn value(&self, u: f64, frequencies: (f64, f64)) -> f64 {
        let (lo, hi) = self.range(frequencies);
        (lo.ln() + u * (hi / lo).ln()).exp()
    }

    /// The inverse of [`Variable::value`], clamped to `[0, 1]`.
    pub fn unit(&self, value: f64, frequencies: (f64, f64)) -> f64 {
        let (lo, hi) = self.range(frequencies);
        ((value / lo).ln() / (hi / lo).ln()).clamp(0.0, 1.0)
    }
}

/// A factor of a controller: a transfer function of its [`Factor::variables`].
pub trait Factor: Sync + Send + std::fmt::Debug {
    /// What the factor is, as a control engineer names it ("lead/lag", "notch").
    fn name(&self) -> &'static str;
    /// The search variables, in the order [`Factor::tf`] takes them.
    fn variables(&self) -> &'static [Variable];
    /// The factor for the variable values `x` (rad/s, damping ratios): unit gain at DC, except
    /// the integrator `1/s`.
    fn tf(&self, x: &[f64]) -> Tf;
    /// Where the search starts: the values of the paper's controller for the factors it has,
    /// values that leave the factor nearly neutral for the others.
    fn start(&self, frequencies: (f64, f64)) -> Vec<f64>;
}

/// `s^2/w^2 + 2 zeta s/w + 1`, descending.
pub fn second_order(w: f64, zeta: f64) -> Poly {
    Poly::new(vec![1.0 / (w * w), 2.0 * zeta / w, 1.0])
}

/// `s/w + 1`, descending.
pub fn first_order(w: f64) -> Poly {
    Poly::new(vec![1.0 / w, 1.0])
}
