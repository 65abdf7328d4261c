//! The prefilter `F(s)`: target attenuation from the closed-loop spread, and a stable
//! minimum-phase fit by linear programming on `|F|^2` with spectral factorisation (the method of
//! MATLAB's `fitmaglp`).
//!
//! ## Target (paper section IV)
//! At each frequency the closed loop `T = L/(1+L)` ranges over `[Tmin, Tmax]` dB across the
//! plants. `|F T|` stays within `[|Bl|, |Bu|]` when `|F|` dB lies in the band
//! `[|Bl| - Tmin, |Bu| - Tmax]`; the paper's target is the average of the two ends, the band's
//! centre ([`Band::target_db`]).
//!
//! ## Fit
//! With `x = (w/ws)^2`, `|F(jw)|^2 = A(x)/B(x)`, `A = 1 + a1 x + ... + an x^n`,
//! `B = 1 + b1 x + ... + bn x^n` (so `F(0) = 1`: no steady-state error). Every condition is linear
//! in the coefficients: the band `l B <= A <= u B` is imposed as a hard constraint at every
//! band given (design and dense frequencies), the distance to the target,
//! `|A - t B| <= e max(x, x^n) (u - l)/2`, is minimised (`e` in half-band units) at the design frequencies,
//! and `A, B >= 0` on a grid of `x`. Each row is divided by `max(x, x^n)` so that the rows of
//! low and high frequencies have coefficients of comparable size. A positive `A(x)` on
//! `x >= 0` is `F(jw) F(-jw)` at `s^2 = -x ws^2`; its factor with every root in the left half
//! plane is the stable, minimum-phase `F` (the same for `B`). If a root of `A` or `B` lands on
//! `x >= 0` (a zero of `|F|` at a real frequency, possible between grid points), its location is
//! added to the positivity grid and the LP is solved again.

use microlp::{ComparisonOp, OptimizationDirection, Problem};
use num_complex::Complex64;

use crate::lti::LtiError;
use crate::lti::poly::Poly;
use crate::lti::tf::{Tf, db};
use crate::qft::QftDesignError;

/// The allowed band of `|F|` (dB) at one frequency.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Band {
    pub w: f64,
    pub lo_db: f64,
    pub hi_db: f64,
}

impl Band {
    /// The band that keeps `|F T|` within `[bl_db, bu_db]` for closed-loop gains in
    /// `[t_min_db, t_max_db]`.
    pub fn new(w: f64, bu_db: f64, bl_db: f64, t_max_db: f64, t_min_db: f64) -> Band {
        Band { w, lo_db: bl_db - t_min_db, hi_db: bu_db - t_max_db }
    }

    /// The paper's target: the average of the two ends.
    pub fn target_db(&self) -> f64 {
        0.5 * (self.lo_db + self.hi_db)
    }

    /// The band with `fraction` of its width taken off each end (a margin for rounding).
    pub fn shrunk(&self, fraction: f64) -> Band {
        let d = fraction * (self.hi_db - self.lo_db);
        Band { w: self.w, lo_db: self.lo_db + d, hi_db: self.hi_db - d }
    }
}

/// Powers of `x` from 1 to `n`.
fn powers(x: f64, n: usize) -> Vec<f64> {
    (1..=n)
        .scan(1.0, |p, _| {
            *p *= x;
            Some(*p)
        })
        .collect()
}

/// `10^(db/10) - 1` without cancellation near 0 dB.
fn power_minus_one(db: f64) -> f64 {
    (db / 10.0 * std::f64::consts::LN_10).exp_m1()
}

/// The coefficients `(a, b)` of the LP fit, or `None` when infeasible.
fn solve_lp(
    design: &[Band],
    dense: &[Band],
    order: usize,
    ws: f64,
    positive_x: &[f64],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut lp = Problem::new(OptimizationDirection::Minimize);
    let a: Vec<_> = (0..order).map(|_| lp.add_var(0.0, (f64::NEG_INFINITY, f64::INFINITY))).collect();
    let b: Vec<_> = (0..order).map(|_| lp.add_var(0.0, (f64::NEG_INFINITY, f64::INFINITY))).collect();
    let e = lp.add_var(1.0, (0.0, f64::INFINITY));
    // sum_k (ca a_k + cb b_k) x^k / s  (op)  rhs / s, with s = max(x, x^n).
    let mut row = |x: f64, ca: f64, cb: f64, extra: Option<f64>, op: ComparisonOp, rhs: f64| {
        let p = powers(x, order);
        let s = x.max(p[order - 1]);
        let mut terms: Vec<_> = (0..order).flat_map(|k| [(a[k], ca * p[k] / s), (b[k], cb * p[k] / s)]).collect();
        if let Some(c) = extra {
            terms.push((e, c));
        }
        lp.add_constraint(terms.as_slice(), op, rhs / s);
    };
    for band in design.iter().chain(dense) {
        let x = (band.w / ws).powi(2);
        let (l1, u1) = (power_minus_one(band.lo_db), power_minus_one(band.hi_db));
        let (l, u) = (1.0 + l1, 1.0 + u1);
        // A - l B >= 0: sum (a_k - l b_k) x^k >= l - 1; u B - A >= 0: sum (u b_k - a_k) x^k >= 1 - u.
        row(x, 1.0, -l, None, ComparisonOp::Ge, l1);
        row(x, -1.0, u, None, ComparisonOp::Ge, -u1);
    }
    for band in design {
        let x = (band.w / ws).powi(2);
        let t1 = power_minus_one(band.target_db());
        let half = 0.5 * (power_minus_one(band.hi_db) - power_minus_one(band.lo_db));
        // |A - t B| <= e half max(x, x^n), as two rows in the scaled units.
        row(x, 1.0, -(1.0 + t1), Some(-half), ComparisonOp::Le, t1);
        row(x, 1.0, -(1.0 + t1), Some(half), ComparisonOp::Ge, t1);
    }
    for &x in positive_x {
        // A(x) >= 0 and B(x) >= 0: sum a_k x^k >= -1.
        row(x, 1.0, 0.0, None, ComparisonOp::Ge, -1.0);
        row(x, 0.0, 1.0, None, ComparisonOp::Ge, -1.0);
    }
    // |F(j inf)|^2 = a_n / b_n: a negative leading coefficient makes A or B negative beyond some
    // frequency, a root the positivity grid cannot exclude when the LP pins A or B to zero at
    // the grid's top (each re-solve then finds it again).
    lp.add_constraint([(a[order - 1], 1.0)], ComparisonOp::Ge, 0.0);
    lp.add_constraint([(b[order - 1], 1.0)], ComparisonOp::Ge, 0.0);
    let solution = lp.solve().ok()?.into_solution().ok()?;
    Some((a.iter().map(|&v| solution.var_value(v)).collect(), b.iter().map(|&v| solution.var_value(v)).collect()))
}

/// A real root of `p(x)` (ascending coefficients `1, c1, .., cn`) on `x >= 0`, if any; an
/// error where its roots cannot be computed.
fn nonnegative_root(c: &[f64]) -> Result<Option<f64>, LtiError> {
    let desc: Vec<f64> = c.iter().rev().copied().chain([1.0]).collect();
    let roots = Poly::new(desc).roots()?;
    Ok(roots.iter().find(|r| r.re >= 0.0 && r.im.abs() <= 1e-9 * r.norm().max(1.0)).map(|r| r.re))
}

/// The stable minimum-phase factor of `1 + c1 x + ... + cn x^n` at `x = -(s/ws)^2`, as a
/// polynomial in `s` with value 1 at `s = 0`.
fn spectral_factor(c: &[f64], ws: f64) -> Result<Poly, LtiError> {
    let desc: Vec<f64> = c.iter().rev().copied().chain([1.0]).collect();
    let x_roots = Poly::new(desc).roots()?;
    // s^2 = -x ws^2: of the two square roots keep the one in the left half plane.
    let s_roots: Vec<Complex64> = x_roots
        .iter()
        .map(|&x| {
            let r = (-x).sqrt() * ws;
            if r.re > 0.0 { -r } else { r }
        })
        .collect();
    // prod (1 - s/z) = prod(-1/z) prod (s - z), real for conjugate pairs.
    let scale: Complex64 = s_roots.iter().map(|z| -1.0 / z).product();
    Ok(Poly::from_roots(&s_roots).scale(scale.re))
}

/// A fitted prefilter.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub prefilter: Tf,
    /// The order used (the one asked for, or higher when that was infeasible).
    pub order: usize,
    /// The LP's objective: the largest distance from the target at a design frequency, in
    /// half-band units (0 is on target, 1 at the band's edge).
    pub target_error: f64,
}

/// Fits a stable minimum-phase `F` of order `order` (raised by one up to `max_order` while the
/// LP is infeasible) whose `|F|` lies in every band of `design` and `dense` and is nearest the
/// targets of `design`. The frequency scale `ws` is where the target first departs 1 dB from
/// 0 dB (the geometric mean of the design frequencies if it never does).
pub fn fit(design: &[Band], dense: &[Band], order: usize, max_order: usize) -> Result<Fit, QftDesignError> {
    let ws = design
        .iter()
        .find(|b| b.target_db().abs() >= 1.0)
        .map_or_else(|| (design.iter().map(|b| b.w.ln()).sum::<f64>() / design.len() as f64).exp(), |b| b.w);
    let w_max = design.iter().chain(dense).map(|b| b.w).fold(0.0, f64::max);
    let w_min = design.iter().chain(dense).map(|b| b.w).fold(f64::INFINITY, f64::min);
    for n in order..=max_order {
        // Positivity on x from (w_min/100/ws)^2 to (100 w_max/ws)^2, 8 points a decade of w.
        let mut positive_x: Vec<f64> =
            crate::lti::tf::logspace(w_min / 100.0, 100.0 * w_max, 8 * (w_max / w_min * 1e4).log10().ceil() as usize)
                .iter()
                .map(|w| (w / ws).powi(2))
                .collect();
        for _ in 0..8 {
            let Some((a, b)) = solve_lp(design, dense, n, ws, &positive_x) else { break };
            // An LP solution whose polynomials have no computable roots serves no prefilter of
            // this order: the next order is tried.
            let root = match nonnegative_root(&a) {
                Ok(None) => nonnegative_root(&b),
                other => other,
            };
            let Ok(root) = root else { break };
            match root {
                Some(x) => positive_x.push(x.max(1e-12)),
                None => {
                    let (Ok(num), Ok(den)) = (spectral_factor(&a, ws), spectral_factor(&b, ws)) else { break };
                    let prefilter = Tf { num, den };
                    let target_error = design
                        .iter()
                        .map(|band| {
                            let got = db(prefilter.freqresp(band.w).norm());
                            (got - band.target_db()).abs() / (0.5 * (band.hi_db - band.lo_db)).max(f64::MIN_POSITIVE)
                        })
                        .fold(0.0, f64::max);
                    return Ok(Fit { prefilter, order: n, target_error });
                }
            }
        }
    }
    let narrowest = design
        .iter()
        .chain(dense)
        .min_by(|x, y| (x.hi_db - x.lo_db).total_cmp(&(y.hi_db - y.lo_db)))
        .expect("at least one band");
    Err(QftDesignError::PrefilterInfeasible {
        order: max_order,
        frequency: narrowest.w,
        lower_db: narrowest.lo_db,
        upper_db: narrowest.hi_db,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectral_factor_of_a_known_filter() {
        // |F|^2 of F = (s/10 + 1)/((s/2)^2 + s/2 + 1) with ws = 1: A = 1 + x/100,
        // B = |1 - w^2/4 + j w/2|^2 = 1 - x/4 + x^2/16 (x = w^2).
        let num = spectral_factor(&[0.01], 1.0).unwrap();
        let den = spectral_factor(&[-0.25, 1.0 / 16.0], 1.0).unwrap();
        for (got, want) in num.coeffs().iter().zip([0.1, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{:?}", num.coeffs());
        }
        for (got, want) in den.coeffs().iter().zip([0.25, 0.5, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{:?}", den.coeffs());
        }
    }

    #[test]
    fn fit_reproduces_the_papers_prefilter_within_its_band() {
        // Bands of +-0.5 dB around the paper's F at the design frequencies: an order-3 fit must
        // land in every band, be stable and minimum phase, and have unit DC gain.
        let paper = crate::qft::design::Design::paper().prefilter;
        let bands: Vec<Band> = crate::qft::specs::PAPER_FREQUENCIES
            .iter()
            .map(|&w| {
                let g = paper.mag_db(w);
                Band { w, lo_db: g - 0.5, hi_db: g + 0.5 }
            })
            .collect();
        let fit = fit(&bands, &[], 3, 3).unwrap();
        assert_eq!(fit.order, 3);
        for b in &bands {
            let g = fit.prefilter.mag_db(b.w);
            assert!(g >= b.lo_db - 1e-9 && g <= b.hi_db + 1e-9, "{} rad/s: {g} not in {b:?}", b.w);
        }
        assert!(fit.target_error < 0.5, "{}", fit.target_error);
        assert!((fit.prefilter.dcgain() - 1.0).abs() < 1e-12);
        for r in fit.prefilter.poles().unwrap().iter().chain(&fit.prefilter.zeros().unwrap()) {
            assert!(r.re < 0.0, "{r}");
        }
    }

    #[test]
    fn bands_whose_lp_optimum_has_a_negative_leading_coefficient_still_fit() {
        // The bands of a loop shaped for `valve-gain-25pct` (seed 0's eighth polish search):
        // without the leading coefficients held at or above 0, the LP's optimum pins A to zero at
        // the top of the positivity grid and every order from 3 to 6 was refused.
        let rows = [
            (0.01, -2.150546e-5, -1.927477e-5),
            (0.05, -5.375958e-4, -4.818455e-4),
            (0.1, -2.149876e-3, -1.927085e-3),
            (0.5, -5.335177e-2, -4.794643e-2),
            (1.0, -2.089296e-1, -1.892088e-1),
            (5.0, -4.222123, -3.736610),
            (10.0, -13.80972, -9.047547),
            (50.0, -37.79133, -32.97147),
            (70.0, -43.00073, -38.07992),
            (100.0, -49.05427, -44.53333),
        ];
        let bands: Vec<Band> = rows.iter().map(|&(w, lo_db, hi_db)| Band { w, lo_db, hi_db }).collect();
        let fit = fit(&bands, &[], 3, 3).unwrap();
        for b in &bands {
            let g = fit.prefilter.mag_db(b.w);
            assert!(g >= b.lo_db - 1e-9 && g <= b.hi_db + 1e-9, "{} rad/s: {g} not in {b:?}", b.w);
        }
        assert!((fit.prefilter.dcgain() - 1.0).abs() < 1e-12);
        for r in fit.prefilter.poles().unwrap().iter().chain(&fit.prefilter.zeros().unwrap()) {
            assert!(r.re < 0.0, "{r}");
        }
    }

    #[test]
    fn an_empty_band_is_infeasible_and_named() {
        let bands = [Band { w: 1.0, lo_db: -1.0, hi_db: 1.0 }, Band { w: 5.0, lo_db: 2.0, hi_db: 1.0 }];
        let err = fit(&bands, &[], 1, 2).unwrap_err();
        assert!(matches!(err, QftDesignError::PrefilterInfeasible { order: 2, frequency: 5.0, .. }), "{err}");
    }
}
