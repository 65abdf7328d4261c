//! The QFT compensator as it runs: prefilter `F` on the reference, controller `K` on the error,
//! `u = sat(K (F r - y))`, with anti-windup, continuous or sampled.
//!
//! `F` and `K` are realised together as one state-space system with inputs `(r, y)`:
//! ```text
//! x = [xf; xk],  A = [Af 0; Bk Cf Ak],  B = [Bf 0; Bk Df -Bk],  C = [Dk Cf  Ck],  D = [Dk Df  -Dk]
//! ```
//! - Continuous (`ts = 0`): each step is integrated exactly with `r` and `y` held (ZOH), so the
//!   result does not depend on the step size.
//! - Sampled (`ts > 0`): `u` is computed at `t0 + k ts` from the inputs then and held until the
//!   next sample; the states advance by the ZOH discretisation at `ts`.
//! - Anti-windup by conditional integration: while `u` is saturated, a step that would drive the
//!   unsaturated output further past the limit leaves `K`'s states where they are (the prefilter
//!   still runs), so the integrator does not wind up.
//! - `u` depends directly on `r` and `y` when `K` is biproper (the paper's `K` has 3.1e-3 V/N of
//!   feedthrough): [`Compensator::output`] reflects inputs as soon as they are set.

use nalgebra::DMatrix;

use crate::lti::LtiError;
use crate::lti::ss::{Ss, Stepper};
use crate::lti::tf::Tf;

/// The most samples one communication step may hold in sampled mode.
pub const MAX_SAMPLES_PER_STEP: f64 = 1e6;

/// Prefilter and controller running together.
#[derive(Debug, Clone, PartialEq)]
pub struct Compensator {
    stepper: Stepper,
    /// Number of prefilter states (the first ones of the state vector).
    nf: usize,
    u_min: f64,
    u_max: f64,
    ts: f64,
    /// Sampled mode: the output held since the last sample, and when the next sample is due.
    held: f64,
    next_sample: f64,
}

impl Compensator {
    /// `u = sat(K (F r - y))` between `u_min` and `u_max`; `ts = 0` continuous, else the sample
    /// time in seconds. Starts at rest at time `t0`.
    pub fn new(
        controller: &Tf,
        prefilter: &Tf,
        u_min: f64,
        u_max: f64,
        ts: f64,
        t0: f64,
    ) -> Result<Compensator, LtiError> {
        controller.check_proper("controller")?;
        prefilter.check_proper("prefilter")?;
        if !(ts.is_finite() && ts >= 0.0) {
            return Err(LtiError::BadTimeStep { what: "sample time Ts (0 for continuous)".into(), value: ts });
        }
        let (f, k) = (prefilter.to_ss()?, controller.to_ss()?);
        let (nf, nk) = (f.order(), k.order());
        let mut a = DMatrix::zeros(nf + nk, nf + nk);
        let mut b = DMatrix::zeros(nf + nk, 2);
        a.view_mut((0, 0), (nf, nf)).copy_from(&f.a);
        a.view_mut((nf, nf), (nk, nk)).copy_from(&k.a);
        a.view_mut((nf, 0), (nk, nf)).copy_from(&(&k.b * &f.c));
        b.view_mut((0, 0), (nf, 1)).copy_from(&f.b);
        b.view_mut((nf, 0), (nk, 1)).copy_from(&(&k.b * f.d[(0, 0)]));
        b.view_mut((nf, 1), (nk, 1)).copy_from(&(-&k.b));
        let mut c = DMatrix::zeros(1, nf + nk);
        c.view_mut((0, 0), (1, nf)).copy_from(&(&f.c * k.d[(0, 0)]));
        c.view_mut((0, nf), (1, nk)).copy_from(&k.c);
        let d = DMatrix::from_row_slice(1, 2, &[k.d[(0, 0)] * f.d[(0, 0)], -k.d[(0, 0)]]);
        let stepper = Stepper::new(Ss::new(a, b, c, d));
        Ok(Compensator { stepper, nf, u_min, u_max, ts, held: 0.0f64.clamp(u_min, u_max), next_sample: t0 })
    }

    fn saturate(&self, u: f64) -> f64 {
        u.clamp(self.u_min, self.u_max)
    }

    /// Whether a sample is due at time `t` (sampled mode only).
    fn sample_due(&self, t: f64) -> bool {
        self.ts > 0.0 && self.next_sample <= t + 1e-9 * self.ts
    }

    /// The control signal at time `t` for the inputs `r`, `y` as they are now.
    pub fn output(&self, r: f64, y: f64, t: f64) -> f64 {
        if self.ts > 0.0 && !self.sample_due(t) {
            return self.held;
        }
        self.saturate(self.stepper.output(&[r, y]))
    }

    /// Advances from `t` to `t + h` with `r` and `y` held. In sampled mode a step may hold at
    /// most [`MAX_SAMPLES_PER_STEP`] samples: a sample time far below the step is refused, not
    /// ground through (or looped on forever where `next_sample + ts` rounds to `next_sample`).
    pub fn step(&mut self, r: f64, y: f64, t: f64, h: f64) -> Result<(), LtiError> {
        if self.ts == 0.0 {
            return self.advance(r, y, h);
        }
        let due = (t + h - self.next_sample) / self.ts;
        if due.is_nan() || due > MAX_SAMPLES_PER_STEP || self.next_sample + self.ts == self.next_sample {
            return Err(LtiError::BadTimeStep {
                what: format!(
                    "sample time Ts for a communication step of {h} s (at most {MAX_SAMPLES_PER_STEP} samples a step)"
                ),
                value: self.ts,
            });
        }
        while self.sample_due(t + h) && self.next_sample < t + h - 1e-9 * self.ts {
            self.held = self.output(r, y, self.next_sample);
            self.advance(r, y, self.ts)?;
            self.next_sample += self.ts;
        }
        Ok(())
    }

    /// One exact step of the states, with conditional integration while saturated.
    fn advance(&mut self, r: f64, y: f64, h: f64) -> Result<(), LtiError> {
        self.stepper.propose(&[r, y], h)?;
        let now = self.stepper.output(&[r, y]);
        let then = self.stepper.output_at(self.stepper.proposed(), &[r, y]);
        if (now > self.u_max && then > now) || (now < self.u_min && then < now) {
            self.stepper.keep(self.nf..self.stepper.state().len());
        }
        self.stepper.accept();
        Ok(())
    }

    /// Internal state for save/restore: the states, the held output, the next sample time.
    pub fn state(&self) -> Vec<f64> {
        let mut s = self.stepper.state().to_vec();
        s.extend([self.held, self.next_sample]);
        s
    }

    pub fn set_state(&mut self, s: &[f64]) -> Result<(), LtiError> {
        let n = self.stepper.state().len();
        if s.len() != n + 2 {
            return Err(LtiError::WrongStateLength { expected: n + 2, found: s.len() });
        }
        self.stepper.set_state(&s[..n])?;
        (self.held, self.next_sample) = (s[n], s[n + 1]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qft::design::Design;

    /// 1/s controller, unit prefilter: u = integral of (r - y).
    fn integrator(u_max: f64, ts: f64) -> Compensator {
        let k = Tf::new(vec![1.0], vec![1.0, 0.0], "K").unwrap();
        Compensator::new(&k, &Tf::gain(1.0), -u_max, u_max, ts, 0.0).unwrap()
    }

    #[test]
    fn an_integrator_integrates_the_error() {
        let mut c = integrator(100.0, 0.0);
        for k in 0..10 {
            c.step(3.0, 1.0, k as f64 * 0.1, 0.1).unwrap();
        }
        assert!((c.output(3.0, 1.0, 1.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_papers_feedthrough_reaches_u_without_a_step() {
        // u(0) = K(inf) (F(inf) r - y); F(inf) = 1/16.25 |z|^2 ... computed from the tf data.
        let d = Design::paper();
        let c = Compensator::new(&d.controller, &d.prefilter, -10.0, 10.0, 0.0, 0.0).unwrap();
        let kinf = d.controller.num.leading() / d.controller.den.leading();
        let finf = d.prefilter.num.leading() / d.prefilter.den.leading();
        assert!((c.output(1000.0, 200.0, 0.0) - kinf * (finf * 1000.0 - 200.0)).abs() < 1e-12);
        assert!((kinf - 3.113e-3).abs() < 1e-6);
    }

    #[test]
    fn saturation_and_anti_windup() {
        // Error 1 for 5 s into an integrator limited to 1: the output stops at 1 and the state
        // does not wind up, so it leaves saturation as soon as the error reverses.
        let mut c = integrator(1.0, 0.0);
        for k in 0..50 {
            c.step(1.0, 0.0, k as f64 * 0.1, 0.1).unwrap();
        }
        assert_eq!(c.output(1.0, 0.0, 5.0), 1.0);
        assert!(c.state()[0] <= 1.0 + 0.1 + 1e-12, "wound up to {}", c.state()[0]);
        c.step(0.0, 1.0, 5.0, 0.2).unwrap();
        assert!(c.output(0.0, 1.0, 5.2) < 1.0);
    }

    #[test]
    fn sampled_mode_holds_the_output_between_samples() {
        // Ts = 0.1 with 0.025 s communication steps: u changes only every fourth step.
        let mut c = integrator(100.0, 0.1);
        let mut outputs = Vec::new();
        for k in 0..8 {
            let t = k as f64 * 0.025;
            outputs.push(c.output(1.0, 0.0, t));
            c.step(1.0, 0.0, t, 0.025).unwrap();
        }
        // Samples at 0 (u = 0, state -> 0.1) and 0.1 (u = 0.1, state -> 0.2).
        assert_eq!(outputs, vec![0.0, 0.0, 0.0, 0.0, 0.1, 0.1, 0.1, 0.1]);
    }

    #[test]
    fn a_sample_time_far_below_the_step_is_refused_not_looped_on() {
        for ts in [1e-12, 1e-17] {
            let mut c = integrator(100.0, ts);
            assert!(matches!(c.step(1.0, 0.0, 1.0, 1e-3), Err(LtiError::BadTimeStep { .. })), "Ts = {ts}");
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        let k = Tf::new(vec![1.0, 0.0, 0.0], vec![1.0, 1.0], "K").unwrap();
        assert!(matches!(Compensator::new(&k, &Tf::gain(1.0), -1.0, 1.0, 0.0, 0.0), Err(LtiError::Improper { .. })));
        let k = Tf::gain(1.0);
        assert!(Compensator::new(&k, &Tf::gain(1.0), -1.0, 1.0, -0.1, 0.0).is_err());
    }
}
