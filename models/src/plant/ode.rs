//! An explicit Runge-Kutta integrator with error control: Dormand-Prince 5(4).
//!
//! This is the method behind scipy's `RK45` and MATLAB's `ode45`: seven stages, the last one
//! evaluated at the new point and reused as the first stage of the next step (FSAL, "first same
//! as last"), a 5th-order solution that is propagated and an embedded 4th-order one whose
//! difference estimates the local error. The step-size controller is the standard one,
//!
//! ```text
//! err    = rms_i( e_i / (atol_i + rtol * max(|x_i|, |x_new_i|)) )
//! factor = 0.9 * (1/err)^(1/5), clamped to [0.2, 5] (and to at most 1 right after a rejection)
//! ```
//! A step is accepted when `err <= 1`.
//!
//! It is written for a co-simulation FMU that calls it every millisecond: [`Rk45::integrate`]
//! lands exactly on the end time (the last step is clipped), remembers the step size across
//! calls so a short call costs one step, and allocates nothing (all stage buffers live in the
//! [`Rk45`]). It cannot hang: a step below `h_min` or more than `max_steps` attempts per call is
//! an error, and a right-hand side that returns NaN shrinks the step until it is one.
//!
//! ```
//! use models::plant::ode::{OdeSystem, Rk45, Rk45Options};
//! struct Decay;
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) { dx[0] = -x[0]; }
//! }
//! let mut rk = Rk45::new(Rk45Options::new(1e-9, vec![1e-12])).unwrap();
//! let mut x = [1.0];
//! rk.integrate(&Decay, 0.0, 2.0, &mut x).unwrap();
//! assert!((x[0] - (-2.0f64).exp()).abs() < 1e-9);
//! ```

use crate::plant::NonlinearError;

/// A system of ordinary differential equations `x' = f(t, x)`.
pub trait OdeSystem {
    /// Number of states.
    fn dim(&self) -> usize;

    /// Writes `f(t, x)` into `dx` (both of length [`OdeSystem::dim`]).
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]);

    /// Called after every accepted step to bring the state back into its physical domain (a
    /// pressure clamped at its limits, say). Returns whether `x` changed, so the integrator knows
    /// to re-evaluate the derivative. The default does nothing.
    fn project(&self, x: &mut [f64]) -> bool {
        let _ = x;
        false
    }
}

/// The settings of an [`Rk45`].
#[derive(Debug, Clone, PartialEq)]
pub struct Rk45Options {
    /// Relative tolerance, the same for every component.
    pub rtol: f64,
    /// Absolute tolerance per component, in the component's unit; its length is the dimension.
    pub atol: Vec<f64>,
    /// Largest step (s); `f64::INFINITY` for no limit.
    pub h_max: f64,
    /// Smallest step (s): needing a smaller one is an error, not an endless loop.
    pub h_min: f64,
    /// Most step attempts (accepted plus rejected) in one call of [`Rk45::integrate`].
    pub max_steps: usize,
}

impl Rk45Options {
    /// The given tolerances, no step limit, `h_min = 1e-12` s and at most 200 000 step attempts
    /// per call (a fraction of a second of CPU time for a small system).
    pub fn new(rtol: f64, atol: Vec<f64>) -> Rk45Options {
        Rk45Options { rtol, atol, h_max: f64::INFINITY, h_min: 1e-12, max_steps: 200_000 }
    }

    fn validate(&self) -> Result<(), NonlinearError> {
        // rtol below ~100 ulp cannot be met in double precision.
        positive("rtol", self.rtol, 1e-14, "at least 1e-14 (double precision cannot meet less)")?;
        if self.atol.is_empty() {
            return Err(NonlinearError::WrongLength { field: "atol".into(), expected: 1, found: 0 });
        }
        for (i, &a) in self.atol.iter().enumerate() {
            let field = format!("atol[{i}]");
            if !a.is_finite() {
                return Err(NonlinearError::NotFinite { field, value: a });
            }
            if a < 0.0 {
                return Err(NonlinearError::OutOfRange { field, value: a, allowed: "at least 0".into() });
            }
        }
        positive("h_min", self.h_min, f64::MIN_POSITIVE, "greater than 0")?;
        if self.h_max.is_nan() || self.h_max < self.h_min {
            return Err(NonlinearError::OutOfRange {
                field: "h_max".into(),
                value: self.h_max,
                allowed: format!("at least h_min = {} s", self.h_min),
            });
        }
        if self.max_steps == 0 {
            return Err(NonlinearError::OutOfRange {
                field: "max_steps".into(),
                value: 0.0,
                allowed: "at least 1".into(),
            });
        }
        Ok(())
    }
}

/// Checks that `value` is finite and at least `min`.
fn positive(field: &str, value: f64, min: f64, allowed: &str) -> Result<(), NonlinearError> {
    if !value.is_finite() {
        return Err(NonlinearError::NotFinite { field: field.into(), value });
    }
    if value < min {
        return Err(NonlinearError::OutOfRange { field: field.into(), value, allowed: allowed.into() });
    }
    Ok(())
}

/// What one call of [`Rk45::integrate`] cost.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub rhs_evals: usize,
}

/// Dormand-Prince nodes `c`, matrix `a` (row `i` holds the weights of stages `0..i`) and error
/// weights `e` = 5th-order minus 4th-order weights. The 5th-order weights are row 6 of `a`.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// The step-size controller's safety factor and growth limits.
const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 5.0;

/// The Dormand-Prince 5(4) integrator with its preallocated work space.
#[derive(Debug, Clone)]
pub struct Rk45 {
    opts: Rk45Options,
    /// The step the next call starts with; 0 until the first call picks one.
    h: f64,
    /// Stage derivatives; `k[0]` holds `f` at the current point.
    k: [Vec<f64>; 7],
    stage: Vec<f64>,
    x_new: Vec<f64>,
}

impl Rk45 {
    /// An integrator for systems of dimension `opts.atol.len()`; fails on tolerances or limits
    /// that are not finite, not positive, or inconsistent (`h_max < h_min`).
    pub fn new(opts: Rk45Options) -> Result<Rk45, NonlinearError> {
        opts.validate()?;
        let n = opts.atol.len();
        Ok(Rk45 { h: 0.0, k: std::array::from_fn(|_| vec![0.0; n]), stage: vec![0.0; n], x_new: vec![0.0; n], opts })
    }

    pub fn options(&self) -> &Rk45Options {
        &self.opts
    }

    /// The dimension of the systems this integrator accepts.
    pub fn dim(&self) -> usize {
        self.opts.atol.len()
    }

    /// The step size the next call starts with, once a call has chosen one.
    pub fn next_step(&self) -> Option<f64> {
        (self.h > 0.0).then_some(self.h)
    }

    /// Sets the step size the next call starts with (`None` to pick a fresh one), as
    /// [`Rk45::next_step`] reported it: restoring both makes a saved state replay exactly.
    pub fn set_next_step(&mut self, h: Option<f64>) {
        self.h = h.filter(|h| h.is_finite() && *h > 0.0).unwrap_or(0.0);
    }

    /// Forgets the remembered step size, so the next call picks a fresh one (after a jump in the
    /// state, for instance).
    pub fn forget_step(&mut self) {
        self.h = 0.0;
    }

    /// Advances `x` from `t0` to exactly `t1` (`t1 >= t0`).
    ///
    /// On an error `x` holds the last accepted state, which may lie before `t1`.
    pub fn integrate<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &S,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<Stats, NonlinearError> {
        self.check_call(sys, t0, t1, x)?;
        let mut stats = Stats::default();
        if t1 == t0 {
            return Ok(stats);
        }
        sys.rhs(t0, x, &mut self.k[0]);
        stats.rhs_evals += 1;
        if let Some(index) = self.k[0].iter().position(|d| !d.is_finite()) {
            return Err(NonlinearError::NonFiniteRhs { t: t0, index });
        }
        if self.h <= 0.0 {
            self.h = self.initial_step(sys, t0, t1 - t0, x);
            stats.rhs_evals += 1;
        }
        let mut t = t0;
        while t < t1 {
            self.advance(sys, &mut t, t1, x, &mut stats)?;
        }
        Ok(stats)
    }

    fn check_call<S: OdeSystem + ?Sized>(&self, sys: &S, t0: f64, t1: f64, x: &[f64]) -> Result<(), NonlinearError> {
        for (field, found) in [("system dimension", sys.dim()), ("state length", x.len())] {
            if found != self.dim() {
                return Err(NonlinearError::WrongLength { field: field.into(), expected: self.dim(), found });
            }
        }
        if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
            return Err(NonlinearError::BadInterval { t0, t1 });
        }
        match x.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(NonlinearError::NotFinite { field: format!("x[{i}]"), value: x[i] }),
            None => Ok(()),
        }
    }

    /// Takes one accepted step from `t` towards `t1`, retrying with smaller steps as needed.
    fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &S,
        t: &mut f64,
        t1: f64,
        x: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), NonlinearError> {
        let mut rejected_here = false;
        loop {
            if stats.accepted + stats.rejected >= self.opts.max_steps {
                return Err(NonlinearError::TooManySteps { t: *t, t_end: t1, steps: self.opts.max_steps });
            }
            let remaining = t1 - *t;
            let last = self.h >= remaining;
            let h = if last { remaining } else { self.h };
            let err = self.try_step(sys, *t, h, x);
            stats.rhs_evals += 6;
            if err <= 1.0 {
                stats.accepted += 1;
                *t = if last { t1 } else { (*t + h).min(t1) };
                x.copy_from_slice(&self.x_new);
                self.k.swap(0, 6);
                if sys.project(x) {
                    sys.rhs(*t, x, &mut self.k[0]);
                    stats.rhs_evals += 1;
                }
                let mut factor = if err == 0.0 { MAX_FACTOR } else { SAFETY * err.powf(-0.2) };
                factor = factor.clamp(MIN_FACTOR, if rejected_here { 1.0 } else { MAX_FACTOR });
                let proposal = (h * factor).min(self.opts.h_max);
                // A step clipped to land on t1 says nothing against the longer step planned
                // before it: keep that one for the next call.
                self.h = if last && h < self.h { self.h.max(proposal) } else { proposal };
                return Ok(());
            }
            stats.rejected += 1;
            rejected_here = true;
            // NaN compares false above; shrink hard, the step may have overflowed.
            let factor = if err.is_finite() { (SAFETY * err.powf(-0.2)).max(MIN_FACTOR) } else { MIN_FACTOR };
            self.h = h * factor;
            if self.h < self.opts.h_min || *t + self.h == *t {
                let h = std::mem::take(&mut self.h); // the next call picks a fresh step
                return Err(if err.is_finite() {
                    NonlinearError::StepTooSmall { t: *t, h, h_min: self.opts.h_min }
                } else {
                    NonlinearError::NonFiniteRhs { t: *t, index: self.first_non_finite() }
                });
            }
        }
    }

    /// One Dormand-Prince step of size `h` from `(t, x)` with `k[0] = f(t, x)`: fills `k[1..7]`
    /// and `x_new` and returns the scaled error norm (NaN or infinite if anything overflowed).
    fn try_step<S: OdeSystem + ?Sized>(&mut self, sys: &S, t: f64, h: f64, x: &[f64]) -> f64 {
        for s in 1..7 {
            let (done, rest) = self.k.split_at_mut(s);
            // Row 6 of A is the 5th-order solution: its stage is the new point (FSAL).
            let out = if s == 6 { &mut self.x_new } else { &mut self.stage };
            for i in 0..x.len() {
                let sum: f64 = done.iter().zip(&A[s]).map(|(k, a)| a * k[i]).sum();
                out[i] = x[i] + h * sum;
            }
            sys.rhs(t + C[s] * h, out, &mut rest[0]);
        }
        let (k, rtol) = (&self.k, self.opts.rtol);
        let components = x.iter().zip(&self.x_new).zip(&self.opts.atol).enumerate();
        let sum: f64 = components
            .map(|(i, ((x, x_new), atol))| {
                let e = h * k.iter().zip(&E).map(|(k, e)| e * k[i]).sum::<f64>();
                (e / (atol + rtol * x.abs().max(x_new.abs()))).powi(2)
            })
            .sum();
        (sum / x.len() as f64).sqrt()
    }

    /// The first component that is not finite in the last attempted step, for error messages.
    fn first_non_finite(&self) -> usize {
        let bad = |v: &Vec<f64>| v.iter().position(|d| !d.is_finite());
        self.k.iter().chain([&self.x_new]).find_map(bad).unwrap_or(0)
    }

    /// Hairer, Norsett and Wanner's starting step (Solving ODEs I, sec. II.4), as scipy's
    /// `select_initial_step`: a step over which an Euler step would change `f` by about 1% of
    /// the tolerance scale. Uses `k[0] = f(t0, x)` and one more evaluation.
    fn initial_step<S: OdeSystem + ?Sized>(&mut self, sys: &S, t0: f64, span: f64, x: &[f64]) -> f64 {
        let rms = |v: &[f64], x: &[f64], atol: &[f64], rtol: f64| -> f64 {
            let s: f64 = v.iter().zip(x).zip(atol).map(|((v, x), a)| (v / (a + rtol * x.abs())).powi(2)).sum();
            (s / v.len() as f64).sqrt()
        };
        let (atol, rtol) = (&self.opts.atol, self.opts.rtol);
        let d0 = rms(x, x, atol, rtol);
        let d1 = rms(&self.k[0], x, atol, rtol);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(span).min(self.opts.h_max);
        for ((stage, x), f0) in self.stage.iter_mut().zip(x).zip(&self.k[0]) {
            *stage = x + h0 * f0;
        }
        sys.rhs(t0 + h0, &self.stage, &mut self.k[1]);
        // x_new is free here: it holds the change of f over the probe.
        for ((df, f1), f0) in self.x_new.iter_mut().zip(&self.k[1]).zip(&self.k[0]) {
            *df = f1 - f0;
        }
        let d2 = rms(&self.x_new, x, &self.opts.atol, rtol) / h0;
        let d = d1.max(d2);
        let h1 = if d <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d).powf(0.2) };
        // A NaN from the probe leaves h1 NaN; min() then ignores it and the step control takes over.
        (100.0 * h0).min(h1).min(self.opts.h_max).max(self.opts.h_min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x' = lambda x`.
    struct Linear(f64);
    impl OdeSystem for Linear {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = self.0 * x[0];
        }
    }

    /// `x'' = -w^2 x` as `[x, x']`.
    struct Oscillator(f64);
    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = x[1];
            dx[1] = -self.0 * self.0 * x[0];
        }
    }

    /// The logistic equation `x' = r x (1 - x/K)`.
    struct Logistic {
        r: f64,
        k: f64,
    }
    impl OdeSystem for Logistic {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = self.r * x[0] * (1.0 - x[0] / self.k);
        }
    }

    fn rk(rtol: f64, atol: f64, dim: usize) -> Rk45 {
        Rk45::new(Rk45Options::new(rtol, vec![atol; dim])).unwrap()
    }

    #[test]
    fn exponential_decay_matches_exp() {
        let mut x = [1.0];
        let stats = rk(1e-10, 1e-14, 1).integrate(&Linear(-1.0), 0.0, 5.0, &mut x).unwrap();
        let want = (-5.0f64).exp();
        assert!((x[0] / want - 1.0).abs() < 1e-9, "{} vs {want}", x[0]);
        assert!(stats.accepted > 10 && stats.rejected < stats.accepted, "{stats:?}");
    }

    #[test]
    fn harmonic_oscillator_keeps_phase_and_energy_over_ten_periods() {
        let w = 2.0;
        let t_end = 10.0 * 2.0 * std::f64::consts::PI / w;
        let mut x = [1.0, 0.0];
        rk(1e-10, 1e-12, 2).integrate(&Oscillator(w), 0.0, t_end, &mut x).unwrap();
        // x = cos(w t), x' = -w sin(w t); after whole periods back at [1, 0].
        assert!((x[0] - 1.0).abs() < 1e-8 && x[1].abs() < 1e-8, "{x:?}");
        let energy = x[1] * x[1] + w * w * x[0] * x[0];
        assert!((energy / (w * w) - 1.0).abs() < 1e-8, "energy {energy}");
    }

    #[test]
    fn logistic_growth_matches_the_closed_form() {
        let (r, k, x0) = (3.0, 10.0, 0.1);
        let sys = Logistic { r, k };
        let mut integrator = rk(1e-10, 1e-12, 1);
        let mut x = [x0];
        // In pieces, so the remembered step and the clipping are exercised too.
        for i in 0..40 {
            let (t0, t1) = (0.1 * i as f64, 0.1 * (i + 1) as f64);
            integrator.integrate(&sys, t0, t1, &mut x).unwrap();
            let want = k / (1.0 + (k / x0 - 1.0) * (-r * t1).exp());
            assert!((x[0] / want - 1.0).abs() < 1e-8, "t = {t1}: {} vs {want}", x[0]);
        }
    }

    /// Global error at t = 2 of the oscillator with tolerance `tol`.
    fn oscillator_error(tol: f64) -> f64 {
        let mut x = [1.0, 0.0];
        rk(tol, tol, 2).integrate(&Oscillator(3.0), 0.0, 2.0, &mut x).unwrap();
        ((x[0] - 6f64.cos()).powi(2) + (x[1] + 3.0 * 6f64.sin()).powi(2)).sqrt()
    }

    #[test]
    fn global_error_falls_with_the_tolerance() {
        let tols = [1e-4, 1e-6, 1e-8, 1e-10];
        let errors: Vec<f64> = tols.iter().map(|&t| oscillator_error(t)).collect();
        for (pair, tol) in errors.windows(2).zip(&tols[1..]) {
            // 100 times tighter should give at least 20 times less error.
            assert!(pair[1] < pair[0] / 20.0, "errors {errors:?}");
            assert!(pair[1] < 1e3 * tol, "errors {errors:?}");
        }
    }

    #[test]
    fn fixed_steps_converge_at_fifth_order() {
        // Loose tolerances accept every step, so h_max fixes the step; halving it must cut the
        // global error by about 2^5 = 32.
        let error = |h: f64| {
            let mut opts = Rk45Options::new(1.0, vec![1e3; 2]);
            opts.h_max = h;
            let mut integrator = Rk45::new(opts).unwrap();
            let mut x = [1.0, 0.0];
            integrator.integrate(&Oscillator(1.0), 0.0, 4.0, &mut x).unwrap();
            ((x[0] - 4f64.cos()).powi(2) + (x[1] + 4f64.sin()).powi(2)).sqrt()
        };
        let (e1, e2) = (error(0.1), error(0.05));
        let ratio = e1 / e2;
        assert!((26.0..40.0).contains(&ratio), "{e1} / {e2} = {ratio}");
    }

    #[test]
    fn the_step_size_is_remembered_across_calls() {
        let sys = Oscillator(1.0);
        let mut integrator = rk(1e-6, 1e-9, 2);
        let mut x = [1.0, 0.0];
        integrator.integrate(&sys, 0.0, 1.0, &mut x).unwrap();
        let h = integrator.next_step().unwrap();
        assert!(h > 1e-3, "h = {h}");
        // 1 ms calls, shorter than the step: one derivative at the start plus one step each.
        for i in 0..1000 {
            let t0 = 1.0 + i as f64 * 1e-3;
            let stats = integrator.integrate(&sys, t0, t0 + 1e-3, &mut x).unwrap();
            assert_eq!((stats.accepted, stats.rejected, stats.rhs_evals), (1, 0, 7), "call {i}");
        }
        assert!(integrator.next_step().unwrap() >= h);
        assert!((x[0] - 2f64.cos()).abs() < 1e-6, "{x:?}");
    }

    #[test]
    fn the_end_time_is_hit_exactly_and_an_empty_interval_is_free() {
        let mut integrator = rk(1e-8, 1e-10, 1);
        let mut x = [1.0];
        let stats = integrator.integrate(&Linear(-2.0), 0.0, 0.0, &mut x).unwrap();
        assert_eq!((x[0], stats), (1.0, Stats::default()));
        integrator.integrate(&Linear(-2.0), 0.3, 1.7, &mut x).unwrap();
        assert!((x[0] - (-2.8f64).exp()).abs() < 1e-8);
    }

    /// A right-hand side that turns NaN after `t = 0.5`.
    struct Breaks;
    impl OdeSystem for Breaks {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = if t > 0.5 { f64::NAN } else { -x[0] };
        }
    }

    #[test]
    fn a_nan_from_the_rhs_is_an_error_not_a_hang() {
        let mut x = [1.0];
        let err = rk(1e-8, 1e-10, 1).integrate(&Breaks, 0.0, 1.0, &mut x).unwrap_err();
        match err {
            NonlinearError::NonFiniteRhs { t, index: 0 } => assert!((t - 0.5).abs() < 1e-6, "t = {t}"),
            other => panic!("{other}"),
        }
        // x is the last accepted state, just before the break.
        assert!((x[0] - (-0.5f64).exp()).abs() < 1e-6);
        let mut x = [1.0];
        let err = rk(1e-8, 1e-10, 1).integrate(&Breaks, 0.6, 1.0, &mut x).unwrap_err();
        assert_eq!(err, NonlinearError::NonFiniteRhs { t: 0.6, index: 0 });
    }

    /// `x' = -sign(x)`: reaches 0 at t = 1, then chatters about it.
    struct Chatter;
    impl OdeSystem for Chatter {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = if x[0] > 0.0 { -1.0 } else { 1.0 };
        }
    }

    #[test]
    fn an_unresolvable_discontinuity_stops_at_h_min() {
        let mut opts = Rk45Options::new(1e-9, vec![1e-12]);
        opts.h_min = 1e-9;
        let mut integrator = Rk45::new(opts).unwrap();
        let mut x = [1.0];
        let err = integrator.integrate(&Chatter, 0.0, 2.0, &mut x).unwrap_err();
        match err {
            NonlinearError::StepTooSmall { t, h, h_min } => {
                assert!((t - 1.0).abs() < 1e-6 && h < h_min, "t = {t}, h = {h}");
            }
            other => panic!("{other}"),
        }
        assert_eq!(integrator.next_step(), None);
    }

    #[test]
    fn too_many_steps_is_an_error() {
        let mut opts = Rk45Options::new(1e-10, vec![1e-12; 2]);
        opts.max_steps = 10;
        let mut x = [1.0, 0.0];
        let err = Rk45::new(opts).unwrap().integrate(&Oscillator(100.0), 0.0, 10.0, &mut x).unwrap_err();
        assert!(matches!(err, NonlinearError::TooManySteps { steps: 10, .. }), "{err}");
    }

    /// `x' = 1` with `x` clamped at 0.5.
    struct Capped;
    impl OdeSystem for Capped {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, _x: &[f64], dx: &mut [f64]) {
            dx[0] = 1.0;
        }
        fn project(&self, x: &mut [f64]) -> bool {
            let before = x[0];
            x[0] = x[0].min(0.5);
            x[0] != before
        }
    }

    #[test]
    fn projection_is_applied_after_each_step() {
        let mut x = [0.0];
        rk(1e-8, 1e-10, 1).integrate(&Capped, 0.0, 2.0, &mut x).unwrap();
        assert_eq!(x[0], 0.5);
    }

    #[test]
    fn bad_settings_and_calls_are_rejected_naming_the_field() {
        let bad = |rtol: f64, atol: Vec<f64>| Rk45::new(Rk45Options::new(rtol, atol)).unwrap_err();
        assert!(matches!(bad(0.0, vec![1.0]), NonlinearError::OutOfRange { ref field, .. } if field == "rtol"));
        assert!(matches!(bad(f64::NAN, vec![1.0]), NonlinearError::NotFinite { ref field, .. } if field == "rtol"));
        assert!(
            matches!(bad(1e-6, vec![1.0, -1.0]), NonlinearError::OutOfRange { ref field, .. } if field == "atol[1]")
        );
        assert!(matches!(bad(1e-6, vec![]), NonlinearError::WrongLength { .. }));
        let mut opts = Rk45Options::new(1e-6, vec![1.0]);
        opts.h_max = 0.0;
        assert!(Rk45::new(opts).unwrap_err().to_string().contains("`h_max`"));

        let mut integrator = rk(1e-6, 1e-9, 1);
        let mut x = [1.0];
        let err = integrator.integrate(&Linear(-1.0), 1.0, 0.0, &mut x).unwrap_err();
        assert_eq!(err, NonlinearError::BadInterval { t0: 1.0, t1: 0.0 });
        let err = integrator.integrate(&Oscillator(1.0), 0.0, 1.0, &mut [1.0, 0.0]).unwrap_err();
        assert!(matches!(err, NonlinearError::WrongLength { expected: 1, found: 2, .. }), "{err}");
        let err = integrator.integrate(&Linear(-1.0), 0.0, 1.0, &mut [f64::INFINITY]).unwrap_err();
        assert!(matches!(err, NonlinearError::NotFinite { ref field, .. } if field == "x[0]"), "{err}");
    }
}
