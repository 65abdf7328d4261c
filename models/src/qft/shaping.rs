//! The paper's fixed-structure loop shaping (Theorem 1 and its PDD2 variant), which `qft paper`
//! reproduces; the engine's own search over a library of structures is [`crate::qft::search`].
//!
//! The controllers shaped here are `K(s) = (k1 + k2 s + k3 s^2) Kf(s)` with a fixed factor
//! `Kf`: `1/s` is the PID controller `kp + kd s + ki/s` of Theorem 1 (`k1 = ki`, `k2 = kp`,
//! `k3 = kd`); `1/(s (s/p + 1))` is the paper's PDD2 structure (integrator and an extra pole at
//! `p = 130` rad/s).
//!
//! ## Phase pairs (Theorem 1)
//! At `s = jw` the numerator is `N(jw) = (k1 - k3 w^2) + j k2 w`. Fixing its phase `psi` at one
//! frequency is one linear equation, `-sin(psi) k1 + w cos(psi) k2 + w^2 sin(psi) k3 = 0`; fixing
//! it at two frequencies `wa != wb` leaves a one-dimensional kernel (the matrix `A_ij` of
//! Theorem 1 has full row rank): `(k1, k2, k3) = lambda v` with `v` the cross product of the two
//! rows. So a phase pair fixes the controller's phase at every frequency, and with it the phase
//! of the nominal loop `L0 = G0 K`; only the gain `lambda` is left. Each bound then allows a
//! union of intervals of `lambda` (dB), their intersection over every bound is the set of
//! admissible gains, and its least element is the cheapest controller for that pair: the cost is
//! the high-frequency gain `k3`, which is what amplifies sensor noise. Only numerators with
//! `k1, k2, k3 > 0` (zeros in the left half plane) are considered, for which `psi` lies in
//! (0, 180) degrees.
//!
//! The pair is searched over a grid (default 1 degree), then twice refined around the best pair
//! with a grid ten times finer. A bound search cannot see a loop that is nominally unstable, so
//! each candidate, cheapest first, is kept only when the nominal closed loop's poles all have
//! negative real parts.

use num_complex::Complex64;
use rayon::prelude::*;

use crate::lti::poly::Poly;
use crate::lti::tf::{Tf, db};
use crate::plant::Plant;
use crate::qft::QftDesignError;
use crate::qft::bounds::{Bound, Interval, intersect};

/// The paper's controller structures, with a PDD2-type numerator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PaperStructure {
    /// `kp + kd s + ki/s` (Theorem 1).
    Pid,
    /// `(k1 + k2 s + k3 s^2) / (s (s/pole + 1))`: the paper's structure with `pole = 130`.
    Pdd2 { pole: f64 },
}

impl PaperStructure {
    /// The paper's PDD2 structure, extra pole at 130 rad/s.
    pub const PAPER: PaperStructure = PaperStructure::Pdd2 { pole: 130.0 };

    /// The fixed factor `Kf(s)`.
    pub fn fixed(&self) -> Tf {
        match *self {
            PaperStructure::Pid => Tf { num: Poly::constant(1.0), den: Poly::new(vec![1.0, 0.0]) },
            PaperStructure::Pdd2 { pole } => {
                Tf { num: Poly::constant(1.0), den: Poly::new(vec![1.0 / pole, 1.0, 0.0]) }
            }
        }
    }

    pub fn name(&self) -> String {
        match *self {
            PaperStructure::Pid => "PID".into(),
            PaperStructure::Pdd2 { pole } => format!("PDD2 with integrator and a pole at {pole} rad/s"),
        }
    }
}

/// The result of loop shaping.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaped {
    /// `(k1, k2, k3)`: the numerator `k1 + k2 s + k3 s^2`.
    pub k: [f64; 3],
    /// The whole controller `(k1 + k2 s + k3 s^2) Kf(s)`.
    pub controller: Tf,
    /// The phase pair (degrees) at the pair's two frequencies.
    pub phases: (f64, f64),
    /// Phase pairs whose admissible gain set was not empty, on the coarse grid.
    pub feasible_pairs: usize,
}

/// The numerator direction `v` (so that `(k1, k2, k3) = lambda v`) whose phase is `psi_a` at
/// `wa` and `psi_b` at `wb` (degrees), scaled to `v[2] = 1`; `None` unless all of `v` is
/// positive, i.e. the numerator is minimum phase with the phases asked for.
pub fn numerator_direction(wa: f64, psi_a: f64, wb: f64, psi_b: f64) -> Option<[f64; 3]> {
    let row = |w: f64, psi: f64| {
        let (s, c) = psi.to_radians().sin_cos();
        [-s, w * c, w * w * s]
    };
    let (a, b) = (row(wa, psi_a), row(wb, psi_b));
    let v = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let v = [v[0] / v[2], v[1] / v[2], 1.0];
    (v.iter().all(|&x| x > 0.0 && x.is_finite())).then_some(v)
}

/// `N(jw)` for the numerator `v`.
fn numerator(v: &[f64; 3], w: f64) -> Complex64 {
    Complex64::new(v[0] - v[2] * w * w, v[1] * w)
}

/// One bound with the nominal plant and the fixed factor evaluated at its frequency.
struct Prepared<'a> {
    bound: &'a Bound,
    fixed: Complex64,
}

/// The admissible `lambda` (dB) for numerator `v`, or the index of the bound that emptied it.
fn admissible(v: &[f64; 3], prepared: &[Prepared]) -> Result<Vec<Interval>, usize> {
    let mut set = vec![Interval::ALL];
    for (i, p) in prepared.iter().enumerate() {
        let l = p.fixed * numerator(v, p.bound.w);
        let (phase, gain) = (l.arg().to_degrees(), db(l.norm()));
        let shifted: Vec<Interval> =
            p.bound.allowed_at(phase).iter().map(|iv| Interval { lo: iv.lo - gain, hi: iv.hi - gain }).collect();
        set = intersect(&set, &shifted);
        if set.is_empty() {
            return Err(i);
        }
    }
    Ok(set)
}

/// A candidate: phase pair, direction, admissible set and its cost (least `k3`, dB).
#[derive(Debug, Clone)]
struct Candidate {
    phases: (f64, f64),
    v: [f64; 3],
    set: Vec<Interval>,
}

impl Candidate {
    fn cost(&self) -> f64 {
        self.set[0].lo
    }
}

/// Where the cheapest candidate's loop, at its least admissible gain, passes above a closed
/// bound near -180 degrees (phase within 90 degrees of it): the highest such frequency, and the
/// bound. Passing above the region around `-1` there is what encircles it.
fn passed_over(c: &Candidate, prepared: &[Prepared]) -> (f64, crate::qft::bounds::BoundKind) {
    let lambda_db = c.cost();
    prepared
        .iter()
        .filter_map(|p| {
            let l = p.fixed * numerator(&c.v, p.bound.w);
            let (phase, gain) = (l.arg().to_degrees(), db(l.norm()) + lambda_db);
            let allowed = p.bound.allowed_at(phase);
            let above = allowed.iter().position(|iv| iv.contains(gain)).is_some_and(|j| j > 0);
            (above && l.re < 0.0).then_some((p.bound.w, p.bound.kind))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((prepared[0].bound.w, prepared[0].bound.kind))
}

/// True when the nominal closed loop with `controller` has every pole in the open left half plane.
pub fn nominally_stable(nominal: &Plant, controller: &Tf) -> bool {
    nominal.tf().feedback_is_stable(controller)
}

/// Shapes the loop: the cheapest controller of `structure` whose nominal loop
/// meets every bound in `bounds` and is nominally stable. Phase pairs are taken at the
/// frequencies `pair` over a grid of `phase_step` degrees.
///
/// Fails with [`QftDesignError::StructureInfeasible`] naming the frequency and kind of the bound
/// that rules out most phase pairs, or [`QftDesignError::NominallyUnstable`].
pub fn shape(
    structure: PaperStructure,
    nominal: &Plant,
    bounds: &[Bound],
    pair: (f64, f64),
    phase_step: f64,
) -> Result<Shaped, QftDesignError> {
    let fixed = structure.fixed();
    let g0 = nominal.tf();
    let prepared: Vec<Prepared> =
        bounds.iter().map(|b| Prepared { bound: b, fixed: g0.freqresp(b.w) * fixed.freqresp(b.w) }).collect();
    let grid = |centre: (f64, f64), half: f64, step: f64| -> Vec<(f64, f64)> {
        let n = (half / step).round() as i64;
        let axis = |c: f64| (-n..=n).map(move |i| c + i as f64 * step).filter(|&p| p > 0.0 && p < 180.0);
        axis(centre.0).flat_map(|a| axis(centre.1).map(move |b| (a, b))).collect()
    };
    let evaluate = |pairs: Vec<(f64, f64)>| -> (Vec<Candidate>, Vec<usize>) {
        let results: Vec<Result<Candidate, Option<usize>>> = pairs
            .into_par_iter()
            .map(|phases| {
                let v = numerator_direction(pair.0, phases.0, pair.1, phases.1).ok_or(None)?;
                let set = admissible(&v, &prepared).map_err(Some)?;
                // A set with no lower end would let the gain vanish: no integral action left.
                if set[0].lo == f64::NEG_INFINITY {
                    return Err(None);
                }
                Ok(Candidate { phases, v, set })
            })
            .collect();
        let mut blame = vec![0; bounds.len()];
        let mut ok = Vec::new();
        for r in results {
            match r {
                Ok(c) => ok.push(c),
                Err(Some(i)) => blame[i] += 1,
                Err(None) => {}
            }
        }
        ok.sort_by(|a, b| a.cost().total_cmp(&b.cost()));
        (ok, blame)
    };
    let build = |c: &Candidate, lambda_db: f64| {
        let lambda = 10f64.powf(lambda_db / 20.0);
        let k = c.v.map(|x| x * lambda);
        let num = Poly::new(vec![k[2], k[1], k[0]]);
        (k, Tf { num: num.mul(&fixed.num), den: fixed.den.clone() })
    };
    // The cheapest nominally stable controller among candidates; each candidate's admissible
    // intervals are tried from the lowest gain up.
    let pick = |candidates: &[Candidate]| -> Option<(Candidate, [f64; 3], Tf)> {
        let mut by_gain: Vec<(f64, &Candidate)> =
            candidates.iter().flat_map(|c| c.set.iter().map(move |iv| (iv.lo, c))).collect();
        by_gain.sort_by(|a, b| a.0.total_cmp(&b.0));
        by_gain.into_iter().find_map(|(g, c)| {
            let (k, controller) = build(c, g);
            nominally_stable(nominal, &controller).then(|| (c.clone(), k, controller))
        })
    };

    let coarse = grid((90.0, 90.0), 90.0, phase_step);
    let (candidates, blame) = evaluate(coarse);
    let feasible_pairs = candidates.len();
    if candidates.is_empty() {
        let worst = (0..bounds.len()).max_by_key(|&i| blame[i]).expect("at least one bound");
        return Err(QftDesignError::StructureInfeasible {
            structure: structure.name(),
            frequency: bounds[worst].w,
            bound: bounds[worst].kind,
            pairs: blame[worst],
        });
    }
    let Some(mut best) = pick(&candidates) else {
        let (frequency, bound) = passed_over(&candidates[0], &prepared);
        return Err(QftDesignError::NominallyUnstable { structure: structure.name(), frequency, bound });
    };
    let mut step = phase_step;
    for _ in 0..2 {
        let (fine, _) = evaluate(grid(best.0.phases, 2.0 * step, step / 10.0));
        if let Some(better) = pick(&fine).filter(|b| b.1[2] < best.1[2]) {
            best = better;
        }
        step /= 10.0;
    }
    let (c, k, controller) = best;
    Ok(Shaped { k, controller, phases: c.phases, feasible_pairs })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_phase_pair_recovers_the_numerator_up_to_scale() {
        // The paper's PDD2 numerator 0.004 + 0.002 s + 4.9778e-5 s^2.
        let k = [0.004, 0.002, 4.9778e-5];
        let phase = |w: f64| numerator(&k, w).arg().to_degrees();
        let v = numerator_direction(1.0, phase(1.0), 50.0, phase(50.0)).unwrap();
        for i in 0..3 {
            assert!((v[i] * k[2] / k[i] - 1.0).abs() < 1e-9, "{v:?}");
        }
    }

    #[test]
    fn theorem_1_closed_form_agrees() {
        // Theorem 1: kd/kp = (wi tan psi_i - wj tan psi_j)/(wi^2 - wj^2),
        // ki/kp = wi wj (wj tan psi_i - wi tan psi_j)/(wi^2 - wj^2).
        let (wi, pi, wj, pj) = (2.0f64, 20.0f64, 9.0f64, 75.0f64);
        let (ti, tj) = (pi.to_radians().tan(), pj.to_radians().tan());
        let kd = (wi * ti - wj * tj) / (wi * wi - wj * wj);
        let ki = wi * wj * (wj * ti - wi * tj) / (wi * wi - wj * wj);
        // Theorem 1 fixes the phase psi of K = kp + kd s + ki/s (kp = 1); the numerator
        // s K(s) = ki + kp s + kd s^2 has phase psi + 90 degrees.
        let v = numerator_direction(wi, pi + 90.0, wj, pj + 90.0).unwrap();
        assert!((v[1] / v[2] - 1.0 / kd).abs() < 1e-9 && (v[0] / v[2] - ki / kd).abs() < 1e-9, "{v:?} {kd} {ki}");
    }

    #[test]
    fn phases_outside_a_minimum_phase_numerator_are_refused() {
        // At a low frequency the phase of k1 + j k2 w is small; 170 degrees there and 10 degrees
        // at a higher frequency needs a negative coefficient.
        assert!(numerator_direction(0.1, 170.0, 10.0, 10.0).is_none());
    }

    #[test]
    fn ten_times_the_paper_gain_is_nominally_unstable() {
        let p = crate::plant::UncertaintyBox::paper().nominal();
        let mut k = crate::qft::design::Design::paper().controller;
        assert!(nominally_stable(&p, &k));
        k.num = k.num.scale(10.0);
        assert!(!nominally_stable(&p, &k));
    }
}
