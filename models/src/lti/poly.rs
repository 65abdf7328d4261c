//! Real polynomials in `s`, coefficients in descending powers (python-control and MATLAB order).
//!
//! `Poly::new(vec![1.0, 3.0, 2.0])` is `s^2 + 3 s + 2`.

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::lti::LtiError;

/// Eigenvalue sweeps allowed per root in [`Poly::roots`] (the QR iteration needs a few per
/// root on any polynomial a design holds).
pub const ROOT_ITERATIONS: usize = 200;

/// A real polynomial; `coeffs[0]` multiplies the highest power of `s`.
///
/// Leading zeros are removed on construction, so the degree is `coeffs.len() - 1`; the zero
/// polynomial is stored as `[0.0]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Poly {
    coeffs: Vec<f64>,
}

impl Poly {
    /// Builds a polynomial from descending coefficients; an empty slice is the zero polynomial.
    pub fn new(coeffs: impl Into<Vec<f64>>) -> Self {
        let mut coeffs: Vec<f64> = coeffs.into();
        let first = coeffs.iter().position(|&c| c != 0.0).unwrap_or(coeffs.len());
        coeffs.drain(..first);
        if coeffs.is_empty() {
            coeffs.push(0.0);
        }
        Poly { coeffs }
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Self {
        Poly::new(vec![c])
    }

    /// The monic polynomial with the given roots; complex roots must come in conjugate pairs
    /// (the imaginary part of the product is dropped).
    pub fn from_roots(roots: &[Complex64]) -> Self {
        let mut c = vec![Complex64::new(1.0, 0.0)];
        for &r in roots {
            let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                next[i] += ci;
                next[i + 1] -= ci * r;
            }
            c = next;
        }
        Poly::new(c.iter().map(|z| z.re).collect::<Vec<_>>())
    }

    /// Descending coefficients.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Degree; the zero polynomial has degree 0.
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    pub fn is_zero(&self) -> bool {
        self.coeffs == [0.0]
    }

    /// Coefficient of the highest power.
    pub fn leading(&self) -> f64 {
        self.coeffs[0]
    }

    /// Evaluates at a complex point by Horner's rule.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.coeffs.iter().fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
    }

    /// Evaluates at `s = jw` on the imaginary axis: Horner's rule with `(a + jb) jw = -bw + jaw`
    /// written out, a third of the flops of [`Poly::eval`] with the same result (the products
    /// with the zero real part of `s` only ever add a signed zero). The frequency responses of the
    /// search and the analysis go through it.
    pub fn eval_jw(&self, w: f64) -> Complex64 {
        let (re, im) = self.coeffs.iter().fold((0.0, 0.0), |(a, b): (f64, f64), &c| (c - b * w, a * w));
        Complex64::new(re, im)
    }

    /// Evaluates at a real point.
    pub fn eval_real(&self, x: f64) -> f64 {
        self.coeffs.iter().fold(0.0, |acc, &c| acc * x + c)
    }

    pub fn mul(&self, other: &Poly) -> Poly {
        let mut out = vec![0.0; self.coeffs.len() + other.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in other.coeffs.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Poly::new(out)
    }

    pub fn add(&self, other: &Poly) -> Poly {
        let n = self.coeffs.len().max(other.coeffs.len());
        let pad = |p: &Poly| {
            let mut v = vec![0.0; n - p.coeffs.len()];
            v.extend_from_slice(&p.coeffs);
            v
        };
        let (a, b) = (pad(self), pad(other));
        Poly::new(a.iter().zip(&b).map(|(x, y)| x + y).collect::<Vec<_>>())
    }

    pub fn scale(&self, k: f64) -> Poly {
        Poly::new(self.coeffs.iter().map(|c| c * k).collect::<Vec<_>>())
    }

    /// All roots, as the eigenvalues of the companion matrix (what numpy's `roots` does). A
    /// companion matrix that overflows, or an eigenvalue iteration that does not converge in
    /// [`ROOT_ITERATIONS`] sweeps per root, is [`LtiError::NoRoots`], never an endless loop.
    pub fn roots(&self) -> Result<Vec<Complex64>, LtiError> {
        self.check_finite("polynomial")?;
        let n = self.degree();
        if n == 0 {
            return Ok(Vec::new());
        }
        let lead = self.leading();
        let mut companion = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            companion[(0, j)] = -self.coeffs[j + 1] / lead;
        }
        for i in 1..n {
            companion[(i, i - 1)] = 1.0;
        }
        if companion.iter().any(|c| !c.is_finite()) {
            return Err(LtiError::NoRoots { degree: n });
        }
        let schur = nalgebra::linalg::Schur::try_new(companion, f64::EPSILON, ROOT_ITERATIONS * n)
            .ok_or(LtiError::NoRoots { degree: n })?;
        Ok(schur.complex_eigenvalues().iter().copied().collect())
    }

    /// True when every root lies in the open left half-plane (a Hurwitz polynomial), by the
    /// Routh array: every entry of its first column has the leading coefficient's sign. A zero
    /// there means a root on the imaginary axis or to its right, so false; so is a polynomial
    /// with a non-finite coefficient, and the zero polynomial. It answers what
    /// `roots().all(re < 0)` does for a fraction of the work (no eigenvalue iteration), which
    /// is what a stability check over a whole plant grid needs; for roots within rounding of the
    /// imaginary axis either answer is a matter of rounding.
    pub fn is_hurwitz(&self) -> bool {
        let sign = self.leading().signum();
        let a: Vec<f64> = self.coeffs.iter().map(|c| c * sign).collect();
        // Every coefficient positive is necessary; it also refuses NaN, infinities and zero.
        if !a.iter().all(|c| *c > 0.0 && c.is_finite()) {
            return false;
        }
        let mut upper: Vec<f64> = a.iter().step_by(2).copied().collect();
        let mut pivot: Vec<f64> = a.iter().skip(1).step_by(2).copied().collect();
        for _ in 1..self.degree() {
            let next: Vec<f64> = (1..upper.len())
                .map(|j| pivot.get(j).map_or(upper[j], |p| upper[j] - upper[0] * (p / pivot[0])))
                .collect();
            if !(next[0] > 0.0 && next[0].is_finite()) {
                return false;
            }
            upper = std::mem::replace(&mut pivot, next);
        }
        true
    }

    /// Fails with [`LtiError::NotFinite`] if a coefficient is NaN or infinite; `what` names the
    /// polynomial in the message.
    pub fn check_finite(&self, what: &str) -> Result<(), LtiError> {
        match self.coeffs.iter().position(|c| !c.is_finite()) {
            Some(index) => Err(LtiError::NotFinite { what: what.to_string(), index, value: self.coeffs[index] }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leading_zeros_are_dropped() {
        let p = Poly::new(vec![0.0, 0.0, 2.0, 1.0]);
        assert_eq!(p.coeffs(), &[2.0, 1.0]);
        assert_eq!(p.degree(), 1);
        assert!(Poly::new(Vec::<f64>::new()).is_zero());
    }

    #[test]
    fn product_and_sum_match_hand_expansion() {
        // (s + 1)(s + 2) = s^2 + 3 s + 2; plus (s - 2) gives s^2 + 4 s.
        let p = Poly::new(vec![1.0, 1.0]).mul(&Poly::new(vec![1.0, 2.0]));
        assert_eq!(p.coeffs(), &[1.0, 3.0, 2.0]);
        assert_eq!(p.add(&Poly::new(vec![1.0, -2.0])).coeffs(), &[1.0, 4.0, 0.0]);
    }

    #[test]
    fn horner_evaluation_at_a_complex_point() {
        // s^2 + 1 at s = j is 0; at s = 1 + j it is (1 + j)^2 + 1 = 1 + 2j.
        let p = Poly::new(vec![1.0, 0.0, 1.0]);
        assert!(p.eval(Complex64::new(0.0, 1.0)).norm() < 1e-15);
        assert_eq!(p.eval(Complex64::new(1.0, 1.0)), Complex64::new(1.0, 2.0));
    }

    #[test]
    fn evaluation_on_the_imaginary_axis_is_horner_at_jw_bit_for_bit() {
        // (s + 1)^3 = s^3 + 3 s^2 + 3 s + 1 at s = 2j: (1 - 3 w^2) + j (3 w - w^3) = -11 - 2j.
        let p = Poly::new(vec![1.0, 3.0, 3.0, 1.0]);
        assert_eq!(p.eval_jw(2.0), Complex64::new(-11.0, -2.0));
        // The same bits as the general Horner rule, on a polynomial with inexact coefficients.
        let q = Poly::new(vec![
            1.2253690018942263e-7,
            4.3645891232293856e-5,
            0.002997456187554316,
            0.13155139809346494,
            1.0,
            0.0,
        ]);
        for w in [1e-3, 0.37, 17.1, 105.8, 3.3e4] {
            assert_eq!(q.eval_jw(w), q.eval(Complex64::new(0.0, w)), "w = {w}");
        }
    }

    #[test]
    fn roots_of_known_polynomials() {
        // s^3 + 6 s^2 + 11 s + 6 = (s + 1)(s + 2)(s + 3).
        let mut r: Vec<f64> = Poly::new(vec![1.0, 6.0, 11.0, 6.0]).roots().unwrap().iter().map(|z| z.re).collect();
        r.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (got, want) in r.iter().zip([-3.0, -2.0, -1.0]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        // s^2 + 2 s + 5 has roots -1 +- 2j.
        let z = Poly::new(vec![1.0, 2.0, 5.0]).roots().unwrap();
        for root in z {
            assert!((root.re + 1.0).abs() < 1e-12 && (root.im.abs() - 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn the_routh_array_tells_hurwitz_polynomials_from_the_rest() {
        let c = Complex64::new;
        let of = |roots: &[Complex64]| Poly::from_roots(roots).is_hurwitz();
        // (s + 1)(s + 2)(s^2 + 2 s + 5), and a pole pair damped by 1e-4 of its size.
        assert!(of(&[c(-1.0, 0.0), c(-2.0, 0.0), c(-1.0, 2.0), c(-1.0, -2.0)]));
        assert!(of(&[c(-1e-3, 10.0), c(-1e-3, -10.0), c(-3.0, 0.0), c(-500.0, 0.0)]));
        // The same pair just right of the axis, on it, and a real root at the origin.
        assert!(!of(&[c(1e-3, 10.0), c(1e-3, -10.0), c(-3.0, 0.0), c(-500.0, 0.0)]));
        assert!(!of(&[c(0.0, 10.0), c(0.0, -10.0), c(-3.0, 0.0)]));
        assert!(!of(&[c(0.0, 0.0), c(-3.0, 0.0)]));
        // s^3 + s^2 + 2 s + 24: every coefficient positive, yet a1 a2 < a0 a3 (roots 1 +- 2.65j).
        assert!(!Poly::new(vec![1.0, 1.0, 2.0, 24.0]).is_hurwitz());
        // The sign of the leading coefficient does not matter; degree 0 has no roots.
        assert!(Poly::new(vec![-1.0, -3.0, -2.0]).is_hurwitz());
        assert!(Poly::constant(2.0).is_hurwitz());
        assert!(!Poly::new(vec![1.0, f64::NAN, 1.0]).is_hurwitz());
        assert!(!Poly::constant(0.0).is_hurwitz());
    }

    #[test]
    fn from_roots_inverts_roots() {
        let roots = [Complex64::new(-1.0, 2.0), Complex64::new(-1.0, -2.0), Complex64::new(-3.0, 0.0)];
        // (s^2 + 2 s + 5)(s + 3) = s^3 + 5 s^2 + 11 s + 15.
        let p = Poly::from_roots(&roots);
        for (got, want) in p.coeffs().iter().zip([1.0, 5.0, 11.0, 15.0]) {
            assert!((got - want).abs() < 1e-12);
        }
    }

    #[test]
    fn non_finite_coefficients_are_reported_with_their_index() {
        let err = Poly::new(vec![1.0, f64::NAN]).roots().unwrap_err();
        assert!(matches!(err, LtiError::NotFinite { index: 1, .. }), "{err}");
    }
}
