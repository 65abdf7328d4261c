//! Horowitz bounds on the nominal open loop `L0 = G0 K` at one frequency, over a phase grid.
//!
//! A bound says, for each phase of `L0` on the grid (default every 1 degree over 360), which
//! gains of `L0` (dB) meet a spec for every plant of the template: plant `p` then has
//! `L_p = L0 G_p/G0`, i.e. the template shifted so that its nominal point sits on `L0`. The
//! allowed gains are a union of intervals: one interval `[b, inf)` where the bound is open, two
//! or more branches where it is closed or where it folds (e.g. `(-inf, a] U [b, inf)` around the
//! M-circle). Phases are modulo 360: every spec depends on the complex value of `L` only.
//!
//! ## Specs of one plant: exact, in closed form
//! Robust stability `|L/(1+L)| <= M`, output sensitivity `|1/(1+L)| <= Ws`, input disturbance
//! `|G/(1+L)| <= Wd` and control effort `|K/(1+L)| <= Wu` are each, for one plant at a given
//! phase, a quadratic inequality `a r^2 + b r + c >= 0` in `r = |L0|` (see [`PointSpec::quadratic`]).
//! Its roots give the forbidden gains of that plant exactly; the union over the template's
//! outline ([`crate::qft::templates::Template::outline`]) is forbidden. No gain tolerance is needed.
//! Each of these specs forbids a region around the critical point `L = -1`, so where the
//! shifted template would hold `-1` inside its boundary polygon (a plant with a closed-loop pole
//! on the imaginary axis between the outline's points) the gains are forbidden as well.
//!
//! ## Robust tracking: scanned
//! The tracking spec (spread of `|L/(1+L)|` dB over the plants at most `|Bu| - |Bl|` dB) couples
//! the plants, so it is scanned: the gain of `L0` from [`SCAN_DB`]`.0` to `.1` in 1 dB steps,
//! each change between met and not met refined by bisection to the gain tolerance (default
//! 0.1 dB). The bound is kept on the met side, so a bound point always meets the spec and the
//! point one tolerance beyond it does not. Features narrower than the 1 dB scan step can be
//! missed; the design engine verifies every design on the full plant grid for that reason.

use std::fmt;

use rayon::prelude::*;
use serde::Serialize;

use crate::qft::templates::{Template, from_nichols, vertical_extent, wrap180};

/// The range of `|L0|` (dB) the tracking scan covers; intervals reaching its ends are taken to
/// continue to infinity.
pub const SCAN_DB: (f64, f64) = (-80.0, 220.0);

/// The kinds of bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum BoundKind {
    Stability,
    Tracking,
    Sensitivity,
    InputDisturbance,
    ControlEffort,
}

impl fmt::Display for BoundKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BoundKind::Stability => "robust stability |L/(1+L)| <= M",
            BoundKind::Tracking => "robust tracking (spread of |L/(1+L)| <= |Bu| - |Bl|)",
            BoundKind::Sensitivity => "output sensitivity |1/(1+L)| <= Ws",
            BoundKind::InputDisturbance => "input disturbance |G/(1+L)| <= Wd",
            BoundKind::ControlEffort => "control effort |K/(1+L)| <= Wu",
        })
    }
}

/// A spec at one frequency, with its weight's magnitude there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointSpec {
    /// `|L/(1+L)| <= m` for every plant.
    Stability { m: f64 },
    /// `max_p |T_p| dB - min_p |T_p| dB <= allowed_db`.
    Tracking { allowed_db: f64 },
    /// `|1/(1+L)| <= ws` for every plant.
    Sensitivity { ws: f64 },
    /// `|G/(1+L)| <= wd` for every plant.
    InputDisturbance { wd: f64 },
    /// `|K/(1+L)| <= wu` for every plant.
    ControlEffort { wu: f64 },
}

impl PointSpec {
    pub fn kind(&self) -> BoundKind {
        match self {
            PointSpec::Stability { .. } => BoundKind::Stability,
            PointSpec::Tracking { .. } => BoundKind::Tracking,
            PointSpec::Sensitivity { .. } => BoundKind::Sensitivity,
            PointSpec::InputDisturbance { .. } => BoundKind::InputDisturbance,
            PointSpec::ControlEffort { .. } => BoundKind::ControlEffort,
        }
    }

    /// The single-plant spec as `a r^2 + b r + c >= 0`, `r = |L0|`, for a plant with
    /// `L_p = r rp e^(j psi)`, `|G_p| = gp` and `|G0| = g0`; `None` for tracking.
    ///
    /// Stability: `r^2 rp^2 <= M^2 |1 + L_p|^2`; sensitivity: `Ws^2 |1 + L_p|^2 >= 1`; input
    /// disturbance: `Wd^2 |1 + L_p|^2 >= gp^2`; control effort: `Wu^2 |1 + L_p|^2 >= r^2/g0^2`,
    /// with `|1 + L_p|^2 = 1 + 2 r rp cos(psi) + r^2 rp^2`.
    pub fn quadratic(&self, rp: f64, cos_psi: f64, gp: f64, g0: f64) -> Option<[f64; 3]> {
        let circle = |w2: f64| [w2 * rp * rp, 2.0 * w2 * rp * cos_psi, w2];
        Some(match *self {
            PointSpec::Tracking { .. } => return None,
            PointSpec::Stability { m } => {
                let m2 = m * m;
                [rp * rp * (m2 - 1.0), 2.0 * m2 * rp * cos_psi, m2]
            }
            PointSpec::Sensitivity { ws } => {
                let [a, b, c] = circle(ws * ws);
                [a, b, c - 1.0]
            }
            PointSpec::InputDisturbance { wd } => {
                let [a, b, c] = circle(wd * wd);
                [a, b, c - gp * gp]
            }
            PointSpec::ControlEffort { wu } => {
                let [a, b, c] = circle(wu * wu);
                [a - 1.0 / (g0 * g0), b, c]
            }
        })
    }

    /// How far the plants `points` (absolute `(phase deg, gain dB)` of `G_p`, nominal plant at
    /// `nominal`) miss the spec when `L0` is at `(phase, gain)`: the worst `|X_p| dB - limit dB`
    /// over the plants (for tracking: spread minus allowed spread). At most 0 means met.
    pub fn excess_db(&self, points: &[(f64, f64)], nominal: (f64, f64), phase: f64, gain: f64) -> f64 {
        let loops = points.iter().map(|&(p, g)| (from_nichols(phase + p - nominal.0, gain + g - nominal.1), g));
        let db = crate::lti::tf::db;
        let worst = |f: &dyn Fn(num_complex::Complex64, f64) -> f64| {
            loops.clone().map(|(l, g)| f(l, g)).fold(f64::NEG_INFINITY, f64::max)
        };
        match *self {
            PointSpec::Tracking { allowed_db } => {
                let t: Vec<f64> = loops.clone().map(|(l, _)| db((l / (l + 1.0)).norm())).collect();
                let (lo, hi) = t.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                hi - lo - allowed_db
            }
            PointSpec::Stability { m } => worst(&|l, _| db((l / (l + 1.0)).norm()) - db(m)),
            PointSpec::Sensitivity { ws } => worst(&|l, _| -db((l + 1.0).norm()) - db(ws)),
            PointSpec::InputDisturbance { wd } => worst(&|l, g| g - db((l + 1.0).norm()) - db(wd)),
            PointSpec::ControlEffort { wu } => worst(&|l, _| gain - nominal.1 - db((l + 1.0).norm()) - db(wu)),
        }
    }
}

/// An interval of gains in dB; either end may be infinite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    pub const ALL: Interval = Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };

    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// The intersection of two sorted lists of disjoint intervals.
pub fn intersect(a: &[Interval], b: &[Interval]) -> Vec<Interval> {
    let mut out = Vec::new();
    intersect_into(a, b, &mut out);
    out
}

/// [`intersect`] appended to `out`: for a caller that reuses one buffer (the search scores
/// hundreds of bounds per shape, and an allocation each cost a tenth of its time).
pub fn intersect_into(a: &[Interval], b: &[Interval], out: &mut Vec<Interval>) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let lo = a[i].lo.max(b[j].lo);
        let hi = a[i].hi.min(b[j].hi);
        if lo <= hi {
            out.push(Interval { lo, hi });
        }
        if a[i].hi < b[j].hi { i += 1 } else { j += 1 }
    }
}

/// Whether some loop value meets every one of `bounds` together at some phase of their grid: the
/// bounds of one frequency, on one phase grid. When none does, no controller of any structure
/// meets the specs the bounds come from.
pub fn jointly_satisfiable(bounds: &[Bound]) -> bool {
    let Some(first) = bounds.first() else { return true };
    first.phases.iter().any(|&phase| {
        !bounds.iter().fold(vec![Interval::ALL], |allowed, b| intersect(&allowed, &b.allowed_at(phase))).is_empty()
    })
}

/// The complement in `(-inf, inf)` of a union of (possibly overlapping) open intervals.
fn complement(mut forbidden: Vec<Interval>) -> Vec<Interval> {
    forbidden.sort_by(|a, b| a.lo.total_cmp(&b.lo));
    let mut allowed = Vec::new();
    let mut from = f64::NEG_INFINITY;
    for f in forbidden {
        if f.lo > from {
            allowed.push(Interval { lo: from, hi: f.lo });
        }
        from = from.max(f.hi);
    }
    if from < f64::INFINITY {
        allowed.push(Interval { lo: from, hi: f64::INFINITY });
    }
    allowed
}

/// The bound of one spec at one frequency.
#[derive(Debug, Clone, Serialize)]
pub struct Bound {
    pub kind: BoundKind,
    /// Frequency in rad/s (infinite for the U-contour).
    pub w: f64,
    /// Phase grid of `L0`, degrees: 0, -step, -2 step, ... down to above -360.
    pub phases: Vec<f64>,
    /// Allowed gains of `L0` (dB) at each phase, sorted, disjoint; empty where nothing is allowed.
    pub allowed: Vec<Vec<Interval>>,
}

impl Bound {
    /// The bound of `spec` for `template` over a phase grid of `phase_step` degrees; `tol_db` is
    /// the gain tolerance of the tracking scan.
    pub fn new(spec: PointSpec, template: &Template, phase_step: f64, tol_db: f64) -> Bound {
        let (outline, polygon) = (template.outline_offsets(), template.boundary_offsets());
        Bound::from_offsets(spec, template.w, &outline, &polygon, template.nominal.1, phase_step, tol_db)
    }

    /// The bound for a template given as offsets `(phase deg, gain dB)` of `G_p/G0` from a
    /// nominal plant of gain `g0_db`: the outline points and the boundary polygon (which may be
    /// empty).
    pub fn from_offsets(
        spec: PointSpec,
        w: f64,
        offsets: &[(f64, f64)],
        polygon: &[(f64, f64)],
        g0_db: f64,
        phase_step: f64,
        tol_db: f64,
    ) -> Bound {
        let n = (360.0 / phase_step).round() as usize;
        let phases: Vec<f64> = (0..n).map(|k| -(k as f64) * phase_step).collect();
        let rp: Vec<f64> = offsets.iter().map(|o| 10f64.powf(o.1 / 20.0)).collect();
        let g0 = 10f64.powf(g0_db / 20.0);
        let allowed = phases
            .par_iter()
            .map(|&phase| {
                let cos: Vec<f64> = offsets.iter().map(|o| (phase + o.0).to_radians().cos()).collect();
                // L_p = -1 for a plant of the filled template when L0's gain is in `critical`.
                let critical =
                    vertical_extent(polygon, wrap180(-180.0 - phase)).map(|(lo, hi)| Interval { lo: -hi, hi: -lo });
                match spec {
                    PointSpec::Tracking { allowed_db } => tracking_allowed(&rp, &cos, critical, allowed_db, tol_db),
                    _ => {
                        let forbidden = critical
                            .into_iter()
                            .chain((0..offsets.len()).flat_map(|i| {
                                let q = spec.quadratic(rp[i], cos[i], g0 * rp[i], g0).expect("a single-plant spec");
                                forbidden_db(q)
                            }))
                            .collect();
                        complement(forbidden)
                    }
                }
            })
            .collect();
        Bound { kind: spec.kind(), w, phases, allowed }
    }

    /// Phase step of the grid, degrees.
    pub fn phase_step(&self) -> f64 {
        360.0 / self.phases.len() as f64
    }

    /// The allowed gains at any phase: the intersection of the two grid phases either side of it
    /// (the phase is taken modulo 360).
    pub fn allowed_at(&self, phase: f64) -> Vec<Interval> {
        let mut out = Vec::new();
        self.allowed_below_zero_into(below_zero(phase), &mut out);
        out
    }

    /// [`Bound::allowed_at`] appended to `out`, at the phase `below_zero(phase)` degrees below 0
    /// (what a caller that looks up many bounds at one phase computes once).
    pub fn allowed_below_zero_into(&self, below_zero: f64, out: &mut Vec<Interval>) {
        let n = self.phases.len();
        match grid_place(below_zero, self.phase_step(), n) {
            (k, true) => out.extend_from_slice(&self.allowed[k]),
            (k, false) => intersect_into(&self.allowed[k], &self.allowed[(k + 1) % n], out),
        }
    }

    /// True when every phase has some allowed gain.
    pub fn is_satisfiable(&self) -> bool {
        self.allowed.iter().all(|a| !a.is_empty())
    }

    /// True when the bound is open (no low gain is allowed at any phase): the shape of the
    /// tracking bounds at low frequency. A closed bound lets the loop pass below it.
    pub fn is_open(&self) -> bool {
        self.allowed.iter().all(|a| a.first().is_none_or(|i| i.lo > f64::NEG_INFINITY))
    }

    /// The largest number of separate allowed branches at one phase.
    pub fn branches(&self) -> usize {
        self.allowed.iter().map(Vec::len).max().unwrap_or(0)
    }
}

/// Where `below_zero` degrees below 0 falls on a grid of `n` phases `step` apart: the grid phase
/// at or above it, and whether it is that grid phase itself.
fn grid_place(below_zero: f64, step: f64, n: usize) -> (usize, bool) {
    let x = below_zero / step;
    ((x.floor() as usize) % n, x == x.floor())
}

/// A bound's allowed gains at any phase, computed once for every place a phase can fall: at each
/// grid phase, and between each two neighbours (their intersection), as
/// [`Bound::allowed_below_zero_into`] gives them. The search looks up every bound at each shape
/// it scores, tens of thousands of times; this makes a lookup a slice.
#[derive(Debug, Clone)]
pub struct Lookup {
    step: f64,
    /// Place `2k` is grid phase `k`, place `2k + 1` between `k` and `k + 1`; place `i` holds
    /// `intervals[ends[i - 1]..ends[i]]`.
    intervals: Vec<Interval>,
    ends: Vec<usize>,
}

impl Lookup {
    pub fn new(b: &Bound) -> Lookup {
        let n = b.phases.len();
        let (mut intervals, mut ends) = (Vec::new(), Vec::with_capacity(2 * n));
        for k in 0..n {
            intervals.extend_from_slice(&b.allowed[k]);
            ends.push(intervals.len());
            intersect_into(&b.allowed[k], &b.allowed[(k + 1) % n], &mut intervals);
            ends.push(intervals.len());
        }
        Lookup { step: b.phase_step(), intervals, ends }
    }

    /// What [`Bound::allowed_below_zero_into`] appends, at `below_zero` degrees below 0.
    pub fn below_zero(&self, below_zero: f64) -> &[Interval] {
        let place = match grid_place(below_zero, self.step, self.ends.len() / 2) {
            (k, true) => 2 * k,
            (k, false) => 2 * k + 1,
        };
        let start = if place == 0 { 0 } else { self.ends[place - 1] };
        &self.intervals[start..self.ends[place]]
    }
}

/// How far `phase` (degrees) lies below 0 on the bounds' phase grid, in [0, 360).
pub fn below_zero(phase: f64) -> f64 {
    (-phase).rem_euclid(360.0)
}

/// The gains (dB) where `a r^2 + b r + c < 0` for `r > 0`.
fn forbidden_db([a, b, c]: [f64; 3]) -> Vec<Interval> {
    let to_db = |r: f64| if r <= 0.0 { f64::NEG_INFINITY } else { crate::lti::tf::db(r) };
    let span =
        |lo: f64, hi: f64| if hi > lo.max(0.0) { vec![Interval { lo: to_db(lo), hi: to_db(hi) }] } else { vec![] };
    if a == 0.0 {
        // b r + c < 0.
        return match b.partial_cmp(&0.0) {
            Some(std::cmp::Ordering::Greater) => span(0.0, -c / b),
            Some(std::cmp::Ordering::Less) => span(-c / b, f64::INFINITY),
            _ if c < 0.0 => span(0.0, f64::INFINITY),
            _ => vec![],
        };
    }
    let disc = b * b - 4.0 * a * c;
    if disc <= 0.0 {
        return if a < 0.0 { span(0.0, f64::INFINITY) } else { vec![] };
    }
    // Roots without cancellation.
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (mut r1, mut r2) = (q / a, c / q);
    if r1 > r2 {
        std::mem::swap(&mut r1, &mut r2);
    }
    if a > 0.0 {
        span(r1, r2)
    } else {
        let mut out = span(0.0, r1);
        out.extend(span(r2, f64::INFINITY));
        out
    }
}

/// Allowed gains of the tracking spec at one phase; `rp[i]` and `cos[i]` describe plant `i`.
/// `critical` holds the gains where the template would hold `L = -1` (never met).
fn tracking_allowed(
    rp: &[f64],
    cos: &[f64],
    critical: Option<Interval>,
    allowed_db: f64,
    tol_db: f64,
) -> Vec<Interval> {
    let limit = 10f64.powf(allowed_db / 10.0);
    // max |T|^2 / min |T|^2 <= limit; stops as soon as the ratio is exceeded. The extremes only
    // widen as plants are added, so any order gives the same answer; the two plants that ended
    // the last check go first, as they are likely to end this one too.
    let last_extremes = std::cell::Cell::new((0, 0));
    let met = |gain: f64| {
        if critical.is_some_and(|c| c.contains(gain)) {
            return false;
        }
        let r = 10f64.powf(gain / 20.0);
        let t2 = |i: usize| {
            let x = r * rp[i];
            x * x / (1.0 + 2.0 * x * cos[i] + x * x)
        };
        let (a, b) = last_extremes.get();
        let ((mut lo, mut low), (mut hi, mut high)) = ((f64::INFINITY, a), (0.0, b));
        // (Before any check ended there are no such plants: (0, 0) stands for them, and an
        // empty template has no plant 0.)
        for i in [a, b].into_iter().filter(|&i| i < rp.len()).chain(0..rp.len()) {
            let t2 = t2(i);
            if t2 < lo {
                (lo, low) = (t2, i);
            }
            if t2 > hi {
                (hi, high) = (t2, i);
            }
            if hi > limit * lo {
                last_extremes.set((low, high));
                return false;
            }
        }
        true
    };
    let refine = |mut good: f64, mut bad: f64| {
        while (good - bad).abs() > tol_db {
            let mid = 0.5 * (good + bad);
            if met(mid) { good = mid } else { bad = mid }
        }
        good
    };
    let steps = (SCAN_DB.1 - SCAN_DB.0).round() as usize;
    let (first, last, below) = scan_window(rp, limit, steps);
    let g = |k: usize| SCAN_DB.0 + k as f64;
    let mut out = Vec::new();
    let mut start = if below.unwrap_or_else(|| met(g(first))) { Some(f64::NEG_INFINITY) } else { None };
    let mut prev = g(first);
    for k in first + 1..=last {
        let g = g(k);
        let ok = met(g);
        match (start, ok) {
            (None, true) => start = Some(refine(g, prev)),
            (Some(lo), false) => {
                out.push(Interval { lo, hi: refine(prev, g) });
                start = None;
            }
            _ => {}
        }
        prev = g;
    }
    if let Some(lo) = start {
        out.push(Interval { lo, hi: f64::INFINITY });
    }
    out
}

/// The scan steps `first..=last` of [`tracking_allowed`] whose outcome is not known in advance
/// (the same 1 dB grid, so the bound is the same as a scan of every step), and the outcome below
/// `first` where known. With `x = |L|` of every plant below `EPS`, `|T| = x / |1 + L|` spreads
/// over the plants by their gain ratio `rp_max / rp_min` times a factor within
/// `((1 - EPS)/(1 + EPS))^±2`; with every `x` above `X = (sqrt(l) + 1)/(sqrt(l) - 1)` the
/// spread is at most `((X + 1)/(X - 1))^2 = l`, the limit: met. Neither region can hold the
/// critical point, where `x = 1`.
fn scan_window(rp: &[f64], limit: f64, steps: usize) -> (usize, usize, Option<bool>) {
    const EPS: f64 = 0.01;
    let (lo, hi) = rp.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
    let step_of = |gain_db: f64| ((gain_db - SCAN_DB.0).max(0.0) as usize).min(steps);
    let ratio = (hi / lo).powi(2);
    let factor = ((1.0 + EPS) / (1.0 - EPS)).powi(2);
    let (first, below) = if ratio * factor <= limit {
        (step_of(20.0 * (EPS / hi).log10()), Some(true))
    } else if ratio / factor > limit {
        (step_of(20.0 * (EPS / hi).log10()), Some(false))
    } else {
        (0, None)
    };
    let root = limit.sqrt();
    // Past the first step above X / rp_min the scan has nothing left to find.
    let last =
        if root > 1.0 { steps.min(step_of(20.0 * ((root + 1.0) / (root - 1.0) / lo).log10()) + 1) } else { steps };
    (first, last.max(first), below)
}

/// The U-contour: the robust stability bound of the high-frequency template, a vertical segment
/// from `spread.0` to `spread.1` dB about the nominal plant (see
/// [`crate::qft::templates::high_frequency_spread`]; its length is `V_inf`), sampled every 0.05 dB.
pub fn u_contour(m: f64, spread: (f64, f64), phase_step: f64) -> Bound {
    let n = ((spread.1 - spread.0) / 0.05).ceil().max(1.0) as usize;
    let offsets: Vec<(f64, f64)> =
        (0..=n).map(|i| (0.0, spread.0 + (spread.1 - spread.0) * i as f64 / n as f64)).collect();
    Bound::from_offsets(PointSpec::Stability { m }, f64::INFINITY, &offsets, &[], 0.0, phase_step, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_jointly_satisfiable_only_where_their_allowed_gains_overlap_at_one_phase() {
        let bound = |kind, allowed: [Vec<Interval>; 2]| Bound {
            kind,
            w: 1.0,
            phases: vec![0.0, -180.0],
            allowed: allowed.to_vec(),
        };
        let gains = |lo: f64, hi: f64| vec![Interval { lo, hi }];
        // Above 10 dB at phase 0 and below 0 dB there; at -180 only the second allows anything.
        let high = bound(BoundKind::Tracking, [gains(10.0, f64::INFINITY), vec![]]);
        let low = bound(BoundKind::Stability, [gains(f64::NEG_INFINITY, 0.0), gains(f64::NEG_INFINITY, 5.0)]);
        assert!(!jointly_satisfiable(&[high.clone(), low.clone()]));
        let overlapping = bound(BoundKind::Stability, [gains(f64::NEG_INFINITY, 12.0), vec![]]);
        assert!(jointly_satisfiable(&[high.clone(), overlapping]));
        assert!(jointly_satisfiable(&[low]) && jointly_satisfiable(&[]));
    }
    use crate::plant::{Param, UncertaintyBox, grid};

    fn paper_template(w: f64) -> Template {
        let a = UncertaintyBox::paper();
        Template::new(&grid(&a, &Param::ALL, 3).unwrap(), &a.nominal(), w)
    }

    /// Every edge of every allowed interval, tested on the template the bound is computed from
    /// (its outline; [`crate::qft::templates`] tests that the outline has the whole plant set's
    /// closed-loop extremes): the edge meets the spec with equality within `tol` dB of gain (a
    /// point `tol` beyond it, or half-way to the next allowed interval if that is nearer, does not
    /// meet it), and a point 0.5 dB on the good side meets it strictly.
    ///
    /// Edges where a plant of the shifted template comes within 0.3 of `L = -1` are skipped:
    /// there single grid plants make the spec jagged on a scale finer than the 1 dB scan.
    fn check_edges(spec: PointSpec, t: &Template, tol: f64) -> usize {
        let b = Bound::new(spec, t, 1.0, 0.1);
        let excess = |phase, gain| spec.excess_db(&t.outline, t.nominal, phase, gain);
        let near_critical = |phase: f64, gain: f64| {
            t.outline
                .iter()
                .any(|&(p, g)| (from_nichols(phase + p - t.nominal.0, gain + g - t.nominal.1) + 1.0).norm() < 0.3)
        };
        let mut edges = 0;
        for (k, &phase) in b.phases.iter().enumerate() {
            let intervals = &b.allowed[k];
            for (j, iv) in intervals.iter().enumerate() {
                let gap_below = if j > 0 { iv.lo - intervals[j - 1].hi } else { f64::INFINITY };
                let gap_above = intervals.get(j + 1).map_or(f64::INFINITY, |next| next.lo - iv.hi);
                for (edge, inward, gap) in [(iv.lo, 1.0, gap_below), (iv.hi, -1.0, gap_above)] {
                    if !edge.is_finite() || (iv.hi - iv.lo) < 1.2 || near_critical(phase, edge) {
                        continue;
                    }
                    edges += 1;
                    let at = excess(phase, edge);
                    assert!(at <= 1e-9, "{:?} at w {} phase {phase} gain {edge}: excess {at}", b.kind, t.w);
                    let beyond = excess(phase, edge - inward * tol.min(0.5 * gap));
                    assert!(beyond > 0.0, "{:?} at w {} phase {phase} gain {edge}: not tight", b.kind, t.w);
                    let inside = excess(phase, edge + inward * 0.5);
                    assert!(inside < 0.0, "{:?} at w {} phase {phase} gain {edge}: not strict", b.kind, t.w);
                }
            }
        }
        edges
    }

    #[test]
    fn the_tracking_scan_skips_only_gains_whose_outcome_the_spread_limits_give() {
        let steps = (SCAN_DB.1 - SCAN_DB.0).round() as usize;
        let mut skipped = 0;
        for w in [0.01, 1.0, 10.0, 100.0] {
            let t = paper_template(w);
            let rp: Vec<f64> = t.outline_offsets().iter().map(|o| 10f64.powf(o.1 / 20.0)).collect();
            let spread = t.extents().1.1 - t.extents().1.0;
            // Below, near and above the template's own gain spread, which the spread tends to
            // at low loop gains.
            for allowed_db in [1e-4, 0.5 * spread, spread - 0.05, spread + 0.5, 3.0 * spread + 1.0] {
                let spec = PointSpec::Tracking { allowed_db };
                let (first, last, below) = scan_window(&rp, 10f64.powf(allowed_db / 10.0), steps);
                for phase in (0..360).step_by(20).map(|p| -(p as f64)) {
                    let met = |k: usize| spec.excess_db(&t.outline, t.nominal, phase, SCAN_DB.0 + k as f64) <= 0.0;
                    for k in 0..first {
                        assert_eq!(Some(met(k)), below, "w {w} allowed {allowed_db} phase {phase} step {k}");
                    }
                    for k in last..=steps {
                        assert!(met(k), "w {w} allowed {allowed_db} phase {phase} step {k}");
                    }
                }
                skipped += first + steps - last;
            }
        }
        // The window is what makes the many tracking bounds affordable: over these 20 cases more
        // than half of the steps are skipped.
        assert!(skipped > 10 * steps, "{skipped} of {}", 20 * steps);
    }

    #[test]
    fn stability_bound_edges_meet_m_with_equality() {
        for w in [5.0, 50.0] {
            let t = paper_template(w);
            assert!(check_edges(PointSpec::Stability { m: 1.4 }, &t, 0.1) > 50);
        }
    }

    #[test]
    fn tracking_bound_edges_meet_the_spread_within_the_tolerance() {
        let s = crate::qft::specs::Specs::paper();
        for (i, w) in [(4, 1.0), (5, 5.0), (6, 10.0)] {
            let t = paper_template(w);
            let spec = PointSpec::Tracking { allowed_db: s.allowed_db()[i] };
            assert!(check_edges(spec, &t, 0.1) > 50);
        }
    }

    #[test]
    fn sensitivity_disturbance_and_effort_bound_edges_are_exact() {
        let t = paper_template(10.0);
        assert!(check_edges(PointSpec::Sensitivity { ws: 2.0 }, &t, 0.1) > 50);
        // |G/(1+L)| <= 0.1 x the nominal plant's gain, |K/(1+L)| <= 20 dB above 1/|G0|.
        let g0 = 10f64.powf(t.nominal.1 / 20.0);
        assert!(check_edges(PointSpec::InputDisturbance { wd: 0.1 * g0 }, &t, 0.1) > 50);
        assert!(check_edges(PointSpec::ControlEffort { wu: 10.0 / g0 }, &t, 0.1) > 20);
    }

    #[test]
    fn low_frequency_tracking_bounds_are_open_high_frequency_stability_bounds_closed() {
        let s = crate::qft::specs::Specs::paper();
        let t = paper_template(1.0);
        let b = Bound::new(PointSpec::Tracking { allowed_db: s.allowed_db()[4] }, &t, 1.0, 0.1);
        assert!(b.is_open() && b.is_satisfiable());
        let t = paper_template(70.0);
        let b = Bound::new(PointSpec::Stability { m: 1.4 }, &t, 1.0, 0.1);
        assert!(!b.is_open() && b.branches() >= 2, "branches {}", b.branches());
        // Far from -180 degrees every gain is allowed.
        assert_eq!(b.allowed_at(-10.0), vec![Interval::ALL]);
    }

    #[test]
    fn a_lookup_gives_what_the_bound_gives_at_and_between_its_grid_phases() {
        // A stability bound of two branches near -180 degrees and a tracking bound, on a 2-degree
        // grid: grid phases, phases between them, and phases wrapped from below -360 and above 0.
        let s = crate::qft::specs::Specs::paper();
        for (b, w) in [
            (Bound::new(PointSpec::Stability { m: 1.4 }, &paper_template(70.0), 2.0, 0.1), 70.0),
            (Bound::new(PointSpec::Tracking { allowed_db: s.allowed_db()[5] }, &paper_template(5.0), 2.0, 0.1), 5.0),
        ] {
            let lookup = Lookup::new(&b);
            for k in 0..2000 {
                let phase = -400.0 + 0.23 * k as f64;
                assert_eq!(lookup.below_zero(below_zero(phase)), &b.allowed_at(phase)[..], "{w} rad/s, {phase} deg");
            }
            assert!(b.phases.iter().all(|&p| lookup.below_zero(below_zero(p)) == &b.allowed_at(p)[..]));
        }
    }

    #[test]
    fn m_circle_bound_of_a_single_plant_is_the_m_contour() {
        // One plant: at -180 degrees |L/(1+L)| = M where r/(1 - r) = M or r/(r - 1) = M.
        let b = Bound::from_offsets(PointSpec::Stability { m: 1.4 }, 1.0, &[(0.0, 0.0)], &[], 0.0, 1.0, 0.1);
        let at = b.allowed_at(-180.0);
        let (lo, hi) = (crate::lti::tf::db(1.4 / 2.4), crate::lti::tf::db(1.4 / 0.4));
        assert_eq!(at.len(), 2);
        assert!((at[0].hi - lo).abs() < 1e-9 && (at[1].lo - hi).abs() < 1e-9, "{at:?}");
    }

    #[test]
    fn u_contour_is_the_m_contour_stretched_by_v_inf() {
        let spread = (-13.0, 13.5);
        let u = u_contour(1.4, spread, 1.0);
        let at = u.allowed_at(-180.0);
        let (lo, hi) = (crate::lti::tf::db(1.4 / 2.4), crate::lti::tf::db(1.4 / 0.4));
        assert!((at[0].hi - (lo - spread.1)).abs() < 1e-9 && (at[1].lo - (hi - spread.0)).abs() < 1e-9, "{at:?}");
    }

    #[test]
    fn interval_algebra() {
        let i = |lo, hi| Interval { lo, hi };
        let inf = f64::INFINITY;
        assert_eq!(intersect(&[i(-inf, 1.0), i(3.0, inf)], &[i(0.0, 5.0)]), vec![i(0.0, 1.0), i(3.0, 5.0)]);
        assert_eq!(complement(vec![i(2.0, 4.0), i(-inf, 0.0), i(3.0, 5.0)]), vec![i(0.0, 2.0), i(5.0, inf)]);
        assert_eq!(complement(vec![]), vec![Interval::ALL]);
        assert_eq!(complement(vec![i(-inf, inf)]), vec![]);
    }
}
