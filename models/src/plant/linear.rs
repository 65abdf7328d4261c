//! One plant: the linearised actuator of the paper (section III-IV) at one point of the box,
//!
//! ```text
//! G(s) = ksp/(tau s + 1) * Ks ke (Ai + Ao) / ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s)
//! ```
//! Voltage `V` (V) in, contact force `F` (N) out.

use num_complex::Complex64;

use super::params::Param;
use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

/// One plant: the ten parameter values in SI units, indexed by [`Param::index`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant(pub [f64; 10]);

impl Plant {
    pub fn get(&self, p: Param) -> f64 {
        self.0[p.index()]
    }

    pub fn set(&mut self, p: Param, value: f64) {
        self.0[p.index()] = value;
    }

    /// Numerator constant `ksp Ks ke (Ai + Ao)`.
    fn gain(&self) -> f64 {
        let [ke, ks, _, _, _, _, ai, ao, ksp, _] = self.0;
        ksp * ks * ke * (ai + ao)
    }

    /// The actuator polynomial `(Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s`, descending.
    fn actuator_den(&self) -> Poly {
        let [ke, _, kp, c, d, ma, ai, ao, _, _] = self.0;
        Poly::new(vec![c * ma, kp * ma + c * d, kp * d + c * ke + ai * ai + ao * ao, kp * ke])
    }

    /// `G(s)` as a transfer function (voltage in volts to force in newtons).
    pub fn tf(&self) -> Tf {
        let valve = Poly::new(vec![self.get(Param::Tau), 1.0]);
        Tf { num: Poly::constant(self.gain()), den: valve.mul(&self.actuator_den()) }
    }

    /// `G(s)` as a state-space system (controllable canonical form of [`Plant::tf`]).
    pub fn ss(&self) -> crate::lti::ss::Ss {
        self.tf().to_ss().expect("G(s) is strictly proper by construction")
    }

    /// `G(jw)` evaluated directly from the parameters: the fast path of the robust analysis.
    #[inline]
    pub fn freqresp(&self, w: f64) -> Complex64 {
        let [ke, _, kp, c, d, ma, ai, ao, _, tau] = self.0;
        let valve = Complex64::new(1.0, tau * w);
        let fluid = Complex64::new(kp, c * w);
        let mech = Complex64::new(ke - ma * w * w, d * w);
        let den = valve * (fluid * mech + Complex64::new(0.0, (ai * ai + ao * ao) * w));
        self.gain() / den
    }

    /// The point of `G(jw)` on the Nichols chart, `(phase deg, gain dB)` as every template point:
    /// the phase unwrapped to lie in (-360, 0] as on the paper's Nichols charts (`G` has four
    /// poles and no zeros, so its phase falls from 0 to -360).
    pub fn nichols(&self, w: f64) -> (f64, f64) {
        let g = self.freqresp(w);
        let mut phase = g.arg().to_degrees();
        if phase > 0.0 {
            phase -= 360.0;
        }
        (phase, crate::lti::tf::db(g.norm()))
    }
}

#[cfg(test)]
mod tests {
    use crate::plant::UncertaintyBox;

    #[test]
    fn closed_form_response_matches_the_transfer_function() {
        let p = UncertaintyBox::paper().nominal();
        let (g, ss) = (p.tf(), p.ss());
        for w in [0.01, 1.0, 5.0, 100.0, 1000.0] {
            let (a, b, c) = (p.freqresp(w), g.freqresp(w), ss.freqresp(w));
            assert!((a - b).norm() < 1e-12 * b.norm(), "w = {w}");
            assert!((c - b).norm() < 1e-9 * b.norm(), "w = {w}");
        }
        assert_eq!(ss.order(), 4);
        // DC gain of G is ksp Ks ke (Ai + Ao) / (Kp ke) = ksp Ks (Ai + Ao) / Kp.
        let dc = 0.0012 * 0.375 * (0.00203 + 0.00152) / 2.5e-12;
        assert!((g.dcgain() / dc - 1.0).abs() < 1e-12);
    }
}
