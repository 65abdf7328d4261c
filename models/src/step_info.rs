//! Step-response characteristics (python-control's `step_info`), measured against the reference.
//!
//! For samples `y_k` at times `t_k` of the response to a step of height `r`:
//! - overshoot: `max(0, max_k y_k - r) / r`, in percent;
//! - rise time: from the first sample at or above `0.1 r` to the first at or above `0.9 r`;
//! - settling time: the time of the sample after the last one outside `|y - r| <= 0.02 r`
//!   (0 when none is outside; `NaN` when the last sample is, i.e. not settled by the end);
//! - steady-state error: `r - y_n`, the last sample.
//!
//! Unlike python-control, which measures against the final value, every figure here is against
//! the reference: a controller that settles off target shows it in the steady-state error, not
//! as a shifted band. Crossing times are sample times, not interpolated, so that a second
//! implementation of these definitions (the Dask campaign's) agrees exactly.
//!
//! ```
//! use models::step_info::StepInfo;
//! // y = 1 - exp(-t) sampled every 1 ms for 10 s: rise time ln 9, settling time ln 50.
//! let t: Vec<f64> = (0..=10_000).map(|k| k as f64 * 1e-3).collect();
//! let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
//! let info = StepInfo::of(&t, &y, 1.0);
//! assert!((info.rise_time - 9f64.ln()).abs() < 2e-3);
//! assert!((info.settling_time - 50f64.ln()).abs() < 2e-3);
//! assert_eq!(info.overshoot_pct, 0.0);
//! ```

/// The figures of one step response (SI units: s, and the unit of `y`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    pub overshoot_pct: f64,
    pub rise_time: f64,
    pub settling_time: f64,
    pub steady_state_error: f64,
}

/// The settling band, a fraction of the reference.
pub const SETTLING_BAND: f64 = 0.02;

impl StepInfo {
    /// The figures of `y` sampled at `t` (same length, at least one sample) for a step of
    /// height `reference` (non-zero; a negative step is measured as its mirror image).
    pub fn of(t: &[f64], y: &[f64], reference: f64) -> StepInfo {
        assert!(!y.is_empty() && t.len() == y.len() && reference != 0.0, "one time per sample, a non-zero step");
        let r = reference.abs();
        let y_of = |k: usize| y[k] * reference.signum();
        let n = y.len() - 1;
        let first_at = |level: f64| (0..=n).find(|&k| y_of(k) >= level).map(|k| t[k]);
        let peak = (0..=n).map(y_of).fold(f64::NEG_INFINITY, f64::max);
        let rise_time = match (first_at(0.1 * r), first_at(0.9 * r)) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        let settling_time = match (0..=n).rev().find(|&k| (y_of(k) - r).abs() > SETTLING_BAND * r) {
            None => 0.0,
            Some(j) if j == n => f64::NAN,
            Some(j) => t[j + 1],
        };
        StepInfo {
            overshoot_pct: (peak - r).max(0.0) / r * 100.0,
            rise_time,
            settling_time,
            steady_state_error: reference - y[n],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(dt: f64, t_end: f64) -> Vec<f64> {
        (0..=(t_end / dt).round() as usize).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn a_second_order_step_has_the_textbook_overshoot_and_settling_envelope() {
        // y = 1 - exp(-z w t)/sqrt(1 - z^2) sin(wd t + acos z): overshoot exp(-z pi/sqrt(1-z^2)).
        let (z, w, dt) = (0.5f64, 10.0f64, 1e-4);
        let wd = w * (1.0 - z * z).sqrt();
        let t = times(dt, 5.0);
        let y: Vec<f64> =
            t.iter().map(|&t| 1.0 - (-z * w * t).exp() / (1.0 - z * z).sqrt() * (wd * t + z.acos()).sin()).collect();
        let info = StepInfo::of(&t, &y, 1.0);
        let overshoot = 100.0 * (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp();
        assert!((info.overshoot_pct - overshoot).abs() < 1e-3, "{info:?} vs {overshoot}");
        // The last excursion beyond 2% lies inside the envelope's settling time ln(50/sqrt(1-z^2))/(z w).
        let envelope = (50.0 / (1.0 - z * z).sqrt()).ln() / (z * w);
        assert!(info.settling_time <= envelope && info.settling_time > 0.5 * envelope, "{info:?} vs {envelope}");
        assert!(info.steady_state_error.abs() < 1e-9);
    }

    #[test]
    fn a_scaled_and_negative_step_measures_the_same() {
        let t = times(1e-3, 10.0);
        let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
        let unit = StepInfo::of(&t, &y, 1.0);
        let scaled: Vec<f64> = y.iter().map(|y| -1000.0 * y).collect();
        let info = StepInfo::of(&t, &scaled, -1000.0);
        assert_eq!((info.rise_time, info.settling_time, info.overshoot_pct), (unit.rise_time, unit.settling_time, 0.0));
        assert!((info.steady_state_error + 1000.0 * unit.steady_state_error).abs() < 1e-9);
    }

    #[test]
    fn a_response_that_never_arrives_has_no_rise_and_no_settling() {
        let t = times(1e-3, 1.0);
        let y = vec![0.5; t.len()];
        let info = StepInfo::of(&t, &y, 1.0);
        assert!(info.rise_time.is_nan() && info.settling_time.is_nan());
        assert_eq!(info.steady_state_error, 0.5);
    }
}
