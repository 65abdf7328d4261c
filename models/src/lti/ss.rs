//! State-space systems `x' = A x + B u, y = C x + D u`, their exact zero-order-hold
//! discretisation and time simulation.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::lti::LtiError;

/// A continuous-time state-space system.
#[derive(Debug, Clone, PartialEq)]
pub struct Ss {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
}

/// A discrete-time state-space system `x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]`
/// with sample time `dt` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteSs {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub dt: f64,
}

impl Ss {
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>, d: DMatrix<f64>) -> Ss {
        Ss { a, b, c, d }
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// SISO frequency response `C (jw I - A)^-1 B + D` at `w` rad/s.
    pub fn freqresp(&self, w: f64) -> Complex64 {
        let n = self.order();
        let d = Complex64::new(self.d[(0, 0)], 0.0);
        if n == 0 {
            return d;
        }
        let jw = Complex64::new(0.0, w);
        let m = DMatrix::from_fn(n, n, |i, j| {
            let diag = if i == j { jw } else { Complex64::new(0.0, 0.0) };
            diag - self.a[(i, j)]
        });
        let b = DVector::from_fn(n, |i, _| Complex64::new(self.b[(i, 0)], 0.0));
        match m.lu().solve(&b) {
            Some(x) => (0..n).map(|i| x[i] * self.c[(0, i)]).sum::<Complex64>() + d,
            None => Complex64::new(f64::INFINITY, 0.0),
        }
    }

    /// Exact zero-order-hold discretisation: with the input held over each step,
    /// `[Ad Bd; 0 I] = exp([A B; 0 0] dt)`.
    pub fn c2d(&self, dt: f64) -> Result<DiscreteSs, LtiError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(LtiError::BadTimeStep { what: "sample time".into(), value: dt });
        }
        let (n, m) = (self.order(), self.b.ncols());
        let mut big = DMatrix::zeros(n + m, n + m);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * dt));
        big.view_mut((0, n), (n, m)).copy_from(&(&self.b * dt));
        let e = big.exp();
        Ok(DiscreteSs {
            a: e.view((0, 0), (n, n)).into_owned(),
            b: e.view((0, n), (n, m)).into_owned(),
            c: self.c.clone(),
            d: self.d.clone(),
            dt,
        })
    }

    /// Response to an input sampled every `dt` seconds and held between samples (exact for such
    /// an input), from the zero state: `y[k]` is the output at `t = k dt`.
    pub fn lsim(&self, u: &[f64], dt: f64) -> Result<Vec<f64>, LtiError> {
        Ok(self.c2d(dt)?.lsim(u))
    }

    /// Unit step response at `t = 0, dt, 2 dt, ..., t_end`, from the zero state.
    pub fn step(&self, t_end: f64, dt: f64) -> Result<(Vec<f64>, Vec<f64>), LtiError> {
        if !(t_end.is_finite() && t_end >= 0.0) {
            return Err(LtiError::BadTimeStep { what: "end time".into(), value: t_end });
        }
        let n = (t_end / dt).round() as usize + 1;
        let t = (0..n).map(|k| k as f64 * dt).collect();
        Ok((t, self.lsim(&vec![1.0; n], dt)?))
    }
}

impl DiscreteSs {
    /// Simulates from the zero state; SISO.
    pub fn lsim(&self, u: &[f64]) -> Vec<f64> {
        let mut x = DVector::zeros(self.a.nrows());
        u.iter()
            .map(|&uk| {
                let y = (&self.c * &x)[0] + self.d[(0, 0)] * uk;
                x = &self.a * &x + &self.b * uk;
                y
            })
            .collect()
    }
}

/// Steps a state-space system through time with the input held over each step, integrated
/// exactly (ZOH). The discretisation is cached for the last step size, so a co-simulation that
/// steps at a constant rate pays for the matrix exponential once, and a step allocates nothing.
///
/// A step is proposed, inspected and amended if need be ([`Stepper::proposed`], [`Stepper::keep`]),
/// then accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct Stepper {
    ss: Ss,
    x: Vec<f64>,
    next: Vec<f64>,
    cache: Option<(f64, DiscreteSs)>,
}

impl Stepper {
    /// At the zero state.
    pub fn new(ss: Ss) -> Stepper {
        let n = ss.order();
        Stepper { ss, x: vec![0.0; n], next: vec![0.0; n], cache: None }
    }

    pub fn system(&self) -> &Ss {
        &self.ss
    }

    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Replaces the state; fails on a wrong length.
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), LtiError> {
        if x.len() != self.x.len() {
            return Err(LtiError::WrongStateLength { expected: self.x.len(), found: x.len() });
        }
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// First output `C x + D u` at state `x` for the input `u` (one value per input).
    pub fn output_at(&self, x: &[f64], u: &[f64]) -> f64 {
        let (c, d) = (&self.ss.c, &self.ss.d);
        x.iter().enumerate().map(|(j, xj)| c[(0, j)] * xj).sum::<f64>()
            + u.iter().enumerate().map(|(k, uk)| d[(0, k)] * uk).sum::<f64>()
    }

    /// First output at the current state.
    pub fn output(&self, u: &[f64]) -> f64 {
        self.output_at(&self.x, u)
    }

    /// Computes the state reached after `dt` with `u` held, without moving there.
    pub fn propose(&mut self, u: &[f64], dt: f64) -> Result<(), LtiError> {
        if self.cache.as_ref().is_none_or(|(h, _)| *h != dt) {
            self.cache = Some((dt, self.ss.c2d(dt)?));
        }
        let (_, d) = self.cache.as_ref().expect("filled above");
        for (i, next) in self.next.iter_mut().enumerate() {
            *next = self.x.iter().enumerate().map(|(j, xj)| d.a[(i, j)] * xj).sum::<f64>()
                + u.iter().enumerate().map(|(k, uk)| d.b[(i, k)] * uk).sum::<f64>();
        }
        Ok(())
    }

    /// The proposed state, to inspect before [`Stepper::accept`].
    pub fn proposed(&self) -> &[f64] {
        &self.next
    }

    /// Leaves the states in `range` where they are in the proposed step.
    pub fn keep(&mut self, range: std::ops::Range<usize>) {
        self.next[range.clone()].copy_from_slice(&self.x[range]);
    }

    /// Moves to the proposed state.
    pub fn accept(&mut self) {
        std::mem::swap(&mut self.x, &mut self.next);
    }

    /// Advances by `dt` seconds with `u` held.
    pub fn advance(&mut self, u: &[f64], dt: f64) -> Result<(), LtiError> {
        self.propose(u, dt)?;
        self.accept();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::tf::Tf;

    #[test]
    fn zoh_of_a_first_order_lag_is_the_known_difference_equation() {
        // 1/(tau s + 1): Ad = exp(-dt/tau), Bd C = 1 - exp(-dt/tau).
        let (tau, dt) = (0.035, 0.001);
        let d = Tf::new(vec![1.0], vec![tau, 1.0], "lag").unwrap().to_ss().unwrap().c2d(dt).unwrap();
        let ad = (-dt / tau).exp();
        assert!((d.a[(0, 0)] - ad).abs() < 1e-15);
        assert!((d.b[(0, 0)] * d.c[(0, 0)] - (1.0 - ad)).abs() < 1e-15);
    }

    #[test]
    fn step_of_a_first_order_lag_matches_the_exponential() {
        let tau = 0.2;
        let ss = Tf::new(vec![3.0], vec![tau, 1.0], "lag").unwrap().to_ss().unwrap();
        let (t, y) = ss.step(2.0, 0.01).unwrap();
        for (tk, yk) in t.iter().zip(&y) {
            let want = 3.0 * (1.0 - (-tk / tau).exp());
            assert!((yk - want).abs() < 1e-12, "t = {tk}: {yk} vs {want}");
        }
    }

    #[test]
    fn step_of_an_underdamped_second_order_system_matches_the_closed_form() {
        let (wn, zeta) = (5.0, 0.3);
        let ss = Tf::new(vec![wn * wn], vec![1.0, 2.0 * zeta * wn, wn * wn], "g").unwrap().to_ss().unwrap();
        let (t, y) = ss.step(4.0, 0.005).unwrap();
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        for (tk, yk) in t.iter().zip(&y) {
            let envelope = (-zeta * wn * tk).exp();
            let want = 1.0 - envelope * ((wd * tk).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * tk).sin());
            assert!((yk - want).abs() < 1e-10, "t = {tk}: {yk} vs {want}");
        }
        // Peak overshoot exp(-pi zeta / sqrt(1 - zeta^2)).
        let peak = y.iter().cloned().fold(f64::MIN, f64::max);
        let want = 1.0 + (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((peak - want).abs() < 1e-3, "{peak} vs {want}");
    }

    #[test]
    fn ramp_through_an_integrator_is_a_parabola() {
        // 1/s driven by u = t (sampled, held): y(k dt) = dt^2 k (k - 1) / 2 exactly.
        let ss = Tf::new(vec![1.0], vec![1.0, 0.0], "integrator").unwrap().to_ss().unwrap();
        let dt = 0.1;
        let u: Vec<f64> = (0..50).map(|k| k as f64 * dt).collect();
        for (k, yk) in ss.lsim(&u, dt).unwrap().iter().enumerate() {
            let k = k as f64;
            assert!((yk - dt * dt * k * (k - 1.0) / 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn stepper_is_exact_whatever_the_step_size() {
        // 1/(tau s + 1) with u = 1: y(t) = 1 - exp(-t/tau) at every step end, for mixed steps.
        let tau = 0.05;
        let mut s = Stepper::new(Tf::new(vec![1.0], vec![tau, 1.0], "lag").unwrap().to_ss().unwrap());
        let mut t = 0.0;
        for dt in [1e-3, 1e-3, 0.02, 3e-4, 0.1, 1e-3] {
            s.advance(&[1.0], dt).unwrap();
            t += dt;
            assert!((s.output(&[1.0]) - (1.0 - (-t / tau).exp())).abs() < 1e-12, "t = {t}");
        }
        assert!(s.set_state(&[0.0, 0.0]).is_err());
    }

    #[test]
    fn bad_sample_times_are_rejected() {
        let ss = Tf::gain(1.0).to_ss().unwrap();
        for dt in [0.0, -1.0, f64::NAN] {
            assert!(matches!(ss.c2d(dt), Err(LtiError::BadTimeStep { .. })));
        }
    }
}
