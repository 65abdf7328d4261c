//! Transfer functions `num(s)/den(s)` and the block algebra of python-control
//! (`series`, `parallel`, `feedback`, `freqresp`).

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::lti::LtiError;
use crate::lti::poly::Poly;
use crate::lti::ss::Ss;

/// A SISO transfer function with real coefficients in descending powers of `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tf {
    pub num: Poly,
    pub den: Poly,
}

/// The file form of a transfer function: `{"num": [...], "den": [...]}`, descending powers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TfData {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
}

impl Tf {
    /// `num/den` from descending coefficients; `what` names the system in error messages.
    ///
    /// Fails on a non-finite coefficient or a zero denominator.
    pub fn new(num: impl Into<Vec<f64>>, den: impl Into<Vec<f64>>, what: &str) -> Result<Tf, LtiError> {
        let tf = Tf { num: Poly::new(num), den: Poly::new(den) };
        tf.num.check_finite(&format!("{what} numerator"))?;
        tf.den.check_finite(&format!("{what} denominator"))?;
        if tf.den.is_zero() {
            return Err(LtiError::ZeroDenominator { what: what.to_string() });
        }
        Ok(tf)
    }

    /// The static gain `k`.
    pub fn gain(k: f64) -> Tf {
        Tf { num: Poly::constant(k), den: Poly::constant(1.0) }
    }

    /// From zeros, poles and gain: `k prod(s - z) / prod(s - p)`. Complex values must come in
    /// conjugate pairs.
    pub fn zpk(zeros: &[Complex64], poles: &[Complex64], k: f64) -> Tf {
        Tf { num: Poly::from_roots(zeros).scale(k), den: Poly::from_roots(poles) }
    }

    /// Fails unless `deg num <= deg den`.
    pub fn check_proper(&self, what: &str) -> Result<(), LtiError> {
        if self.num.degree() > self.den.degree() && !self.num.is_zero() {
            return Err(LtiError::Improper {
                what: what.to_string(),
                num_degree: self.num.degree(),
                den_degree: self.den.degree(),
            });
        }
        Ok(())
    }

    /// Value at a complex point `s`.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.num.eval(s) / self.den.eval(s)
    }

    /// Frequency response at `w` rad/s, `G(jw)`.
    pub fn freqresp(&self, w: f64) -> Complex64 {
        self.num.eval_jw(w) / self.den.eval_jw(w)
    }

    /// Gain in dB at `w` rad/s.
    pub fn mag_db(&self, w: f64) -> f64 {
        db(self.freqresp(w).norm())
    }

    /// `G(0)`; infinite for a system with a pole at the origin.
    pub fn dcgain(&self) -> f64 {
        self.num.eval_real(0.0) / self.den.eval_real(0.0)
    }

    /// `self * other` (the two blocks in series).
    pub fn series(&self, other: &Tf) -> Tf {
        Tf { num: self.num.mul(&other.num), den: self.den.mul(&other.den) }
    }

    /// True when the unity-feedback loop of `self` and `controller` (`self` the plant) has every
    /// closed-loop pole in the open left half plane: the roots of `den_g den_k + num_g num_k`.
    pub fn feedback_is_stable(&self, controller: &Tf) -> bool {
        let characteristic = self.den.mul(&controller.den).add(&self.num.mul(&controller.num));
        characteristic.is_hurwitz()
    }

    /// `self + other` (the two blocks in parallel).
    pub fn parallel(&self, other: &Tf) -> Tf {
        Tf { num: self.num.mul(&other.den).add(&other.num.mul(&self.den)), den: self.den.mul(&other.den) }
    }

    /// Negative feedback of `self` with `other` in the return path: `G / (1 + G H)`.
    pub fn feedback(&self, other: &Tf) -> Tf {
        Tf { num: self.num.mul(&other.den), den: self.den.mul(&other.den).add(&self.num.mul(&other.num)) }
    }

    pub fn poles(&self) -> Result<Vec<Complex64>, LtiError> {
        self.den.roots()
    }

    pub fn zeros(&self) -> Result<Vec<Complex64>, LtiError> {
        self.num.roots()
    }

    /// A state-space realisation in controllable canonical form (python-control's `tf2ss`
    /// gives an equivalent one). Fails for an improper system.
    pub fn to_ss(&self) -> Result<Ss, LtiError> {
        self.check_proper("transfer function")?;
        let n = self.den.degree();
        let a0 = self.den.leading();
        let den: Vec<f64> = self.den.coeffs().iter().map(|c| c / a0).collect();
        let mut num = vec![0.0; n + 1 - self.num.coeffs().len()];
        num.extend(self.num.coeffs().iter().map(|c| c / a0));
        let d = num[0];
        let mut a = nalgebra::DMatrix::zeros(n, n);
        let mut b = nalgebra::DMatrix::zeros(n, 1);
        let mut c = nalgebra::DMatrix::zeros(1, n);
        for j in 0..n {
            a[(0, j)] = -den[j + 1];
            c[(0, j)] = num[j + 1] - d * den[j + 1];
        }
        for i in 1..n {
            a[(i, i - 1)] = 1.0;
        }
        if n > 0 {
            b[(0, 0)] = 1.0;
        }
        Ok(Ss::new(a, b, c, nalgebra::DMatrix::from_element(1, 1, d)))
    }

    pub fn to_data(&self) -> TfData {
        TfData { num: self.num.coeffs().to_vec(), den: self.den.coeffs().to_vec() }
    }

    pub fn from_data(data: &TfData, what: &str) -> Result<Tf, LtiError> {
        Tf::new(data.num.clone(), data.den.clone(), what)
    }
}

/// `20 log10 |x|`.
pub fn db(magnitude: f64) -> f64 {
    20.0 * magnitude.log10()
}

/// `n` frequencies spaced evenly in log from `lo` to `hi` (numpy's `logspace` on decades).
pub fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![lo];
    }
    let (a, b) = (lo.log10(), hi.log10());
    (0..n).map(|i| 10f64.powf(a + (b - a) * i as f64 / (n - 1) as f64)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64) -> Tf {
        Tf::new(vec![1.0], vec![tau, 1.0], "lag").unwrap()
    }

    #[test]
    fn first_order_lag_at_its_corner_frequency() {
        // 1/(tau s + 1) at w = 1/tau: -10 log10(2) dB and -45 degrees.
        let g = first_order(0.035);
        let r = g.freqresp(1.0 / 0.035);
        assert!((db(r.norm()) + 10.0 * 2f64.log10()).abs() < 1e-12);
        assert!((r.arg().to_degrees() + 45.0).abs() < 1e-12);
        assert!((g.dcgain() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn second_order_resonance_peak() {
        // wn^2/(s^2 + 2 zeta wn s + wn^2) at w = wn is 1/(2 zeta) at -90 degrees.
        let (wn, zeta) = (10.0, 0.1);
        let g = Tf::new(vec![wn * wn], vec![1.0, 2.0 * zeta * wn, wn * wn], "resonator").unwrap();
        let r = g.freqresp(wn);
        assert!((r.norm() - 1.0 / (2.0 * zeta)).abs() < 1e-12);
        assert!((r.arg().to_degrees() + 90.0).abs() < 1e-12);
    }

    #[test]
    fn feedback_of_an_integrator_is_a_first_order_lag() {
        // k/s with unity feedback is k/(s + k).
        let g = Tf::new(vec![4.0], vec![1.0, 0.0], "integrator").unwrap();
        let t = g.feedback(&Tf::gain(1.0));
        assert_eq!(t.num.coeffs(), &[4.0]);
        assert_eq!(t.den.coeffs(), &[1.0, 4.0]);
    }

    #[test]
    fn series_and_parallel_of_first_order_lags() {
        // 1/(s+1) * 1/(s+2) = 1/(s^2 + 3 s + 2); 1/(s+1) + 1/(s+2) = (2 s + 3)/(s^2 + 3 s + 2).
        let a = Tf::new(vec![1.0], vec![1.0, 1.0], "a").unwrap();
        let b = Tf::new(vec![1.0], vec![1.0, 2.0], "b").unwrap();
        assert_eq!(a.series(&b).den.coeffs(), &[1.0, 3.0, 2.0]);
        let p = a.parallel(&b);
        assert_eq!(p.num.coeffs(), &[2.0, 3.0]);
        assert_eq!(p.den.coeffs(), &[1.0, 3.0, 2.0]);
    }

    #[test]
    fn zpk_builds_the_expected_polynomials() {
        // 2 (s + 1) / ((s + 2)(s + 3)).
        let g = Tf::zpk(&[Complex64::new(-1.0, 0.0)], &[Complex64::new(-2.0, 0.0), Complex64::new(-3.0, 0.0)], 2.0);
        assert_eq!(g.num.coeffs(), &[2.0, 2.0]);
        assert_eq!(g.den.coeffs(), &[1.0, 5.0, 6.0]);
        assert!((g.dcgain() - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn bad_systems_are_rejected_with_a_reason() {
        assert!(matches!(Tf::new(vec![1.0], vec![0.0], "k"), Err(LtiError::ZeroDenominator { .. })));
        assert!(matches!(Tf::new(vec![f64::INFINITY], vec![1.0], "k"), Err(LtiError::NotFinite { .. })));
        let improper = Tf::new(vec![1.0, 0.0], vec![1.0], "k").unwrap();
        assert!(matches!(improper.check_proper("k"), Err(LtiError::Improper { num_degree: 1, den_degree: 0, .. })));
    }

    #[test]
    fn state_space_realisation_has_the_same_frequency_response() {
        // A biproper system: (s^2 + 2 s + 3)/(2 s^2 + s + 5); compare against the closed form.
        let g = Tf::new(vec![1.0, 2.0, 3.0], vec![2.0, 1.0, 5.0], "g").unwrap();
        let ss = g.to_ss().unwrap();
        for w in [0.0, 0.3, 1.0, 1.58, 10.0, 1e3] {
            let s = Complex64::new(0.0, w);
            let want = (s * s + 2.0 * s + 3.0) / (2.0 * s * s + s + 5.0);
            assert!((ss.freqresp(w) - want).norm() < 1e-12 * want.norm().max(1.0), "w = {w}");
        }
    }

    #[test]
    fn logspace_spans_the_decades() {
        let w = logspace(0.01, 1000.0, 6);
        for (got, want) in w.iter().zip([0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]) {
            assert!((got / want - 1.0).abs() < 1e-12);
        }
    }
}
