//! The global search over the shapes of a [`Structure`]: differential evolution over its
//! variables, with the loop gain of each shape found exactly from the bounds.
//!
//! ## The exact gain of a shape
//! For fixed factor values the controller is `K = k S(s)`, so at a bound's frequency the nominal
//! loop is `L0 = k G0 S`: its phase is fixed by the shape, only its gain moves with `k`. Each
//! bound allows, at that phase, a union of gain intervals ([`Bound::allowed_at`]); shifted by
//! `|G0 S|` they are the allowed `k` (dB), and their intersection over every bound is the set of
//! admissible gains. Its least element whose nominal closed loop is stable is the design for
//! that shape, and its cost is the peak of `k |S|` from the nominal loop's crossover on, its
//! limit at infinity included ([`crate::qft::structures::cost_of_feedback`]).
//!
//! ## Nominal stability as one more set of gains
//! The nominal closed loop changes stability only where the loop passes through `-1`: at a
//! phase crossover `w_pc` of `G0 S` (phase -180 degrees, modulo 360), at the gain
//! `k = 1/|G0 S(j w_pc)|`. Those gains cut the gain axis into segments of constant stability;
//! one stability test (the Routh array) per segment gives the stabilizing gains. A segment above
//! the first (a conditionally stable loop) is kept only 6 dB (`DOWNWARD_MARGIN_DB`) above its
//! lower end, so that the loop stays stable when the plant's gain drops, as it does over a plant
//! set with an uncertain valve gain. The phase crossovers are searched on
//! [`crate::qft::structures::GRID`] log-spaced frequencies; the engine's robust analysis then
//! tests the closed loop of every plant, so a crossing missed between two of them cannot
//! pass unseen.
//!
//! The bounds cannot see every unstable plant: a plant whose type differs from the nominal's
//! (no leakage, `Kp = 0`, so a pole at the origin) winds around `-1` below the lowest frequency
//! the templates are taken at. Such a plant, once the analysis finds it, joins the nominal as a
//! stability witness ([`Problem::with_witness`]): the gains must stabilize every witness.
//!
//! ## A score for every shape
//! A shape with no admissible gain scores by its smallest violation: the least, over gains, of
//! the worst distance (dB) to one of the sets (a bound's, or the stabilizing gains), so that the
//! search can walk out of infeasibility. Every met shape ranks before every violating one.
//!
//! ## Differential evolution
//! DE/current-to-best/1/bin over the unit box of the variables (log-scaled frequencies and
//! dampings), started from the given points (the structure's start, or the last population when
//! the engine resumes after adding bounds) and seeded random ones. The random numbers are drawn
//! on one thread and the scores computed on all ([`rayon`]); a score depends on the shape alone,
//! so a seed gives the same result bit for bit on any number of threads.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use num_complex::Complex64;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use crate::lti::tf::Tf;
use crate::plant::Plant;
use crate::qft::bounds::{Bound, BoundKind, Interval, Lookup, below_zero, intersect, intersect_into};
use crate::qft::structures::{Structure, grid, peak_above_crossover};

/// Distance (dB) charged for a set that allows no gain at all.
const NOTHING_ALLOWED_DB: f64 = 60.0;

/// How far inside a segment of stabilizing gains the design stays, dB: at a segment's end the
/// nominal loop passes through `-1`.
const STABILITY_MARGIN_DB: f64 = 0.1;

/// The violation (dB) charged for a shape whose gains meet every set but fail the stability test,
/// and added to the bounds' miss of a shape that no gain keeps nominally stable.
const MISSED_CROSSOVER_DB: f64 = 3.0;

/// How far above the lower end of a segment of stabilizing gains (a conditionally stable loop)
/// the design stays, dB: the gain margin downwards, twice the 25 % drop of a worn valve's gain.
const DOWNWARD_MARGIN_DB: f64 = 6.0;

/// How a shape does against the bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Score {
    /// Every bound met and the nominal closed loop stable at loop gain `gain` (the factor `k`
    /// in front of the unit-gain shape); `cost` is the controller's cost of feedback.
    Met { gain: f64, cost: f64 },
    /// No admissible gain: the least worst violation over gains (dB), and the set where it is
    /// reached: a bound (index into [`Problem::bounds`]), or `None` for nominal stability.
    Violated { db: f64, bound: Option<usize> },
}

impl Score {
    /// Lexicographic rank: met before violated, then by cost or by violation.
    fn key(&self) -> (u8, f64) {
        match *self {
            Score::Met { cost, .. } => (0, cost),
            Score::Violated { db, .. } => (1, db),
        }
    }

    /// The order of two scores, best first.
    fn order(&self, other: &Score) -> std::cmp::Ordering {
        let (a, b) = (self.key(), other.key());
        a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
    }

    pub fn is_met(&self) -> bool {
        matches!(self, Score::Met { .. })
    }
}

/// What one search is run against: the structure, the bounds, the nominal plant.
pub struct Problem<'a> {
    pub structure: &'static Structure,
    pub bounds: &'a [Bound],
    /// The frequency range of the variables (rad/s).
    pub frequencies: (f64, f64),
    /// The bounds' frequencies, each once (several bounds share one), and `G0(jw)` there.
    frequencies_of_bounds: Vec<f64>,
    g0_at_bounds: Vec<Complex64>,
    /// Each bound's place in `frequencies_of_bounds`.
    bound_at: Vec<usize>,
    /// Each bound's allowed gains by phase.
    lookups: Vec<Lookup>,
    /// The scan frequencies ([`crate::qft::structures::grid`]).
    grid: Vec<f64>,
    /// The plants whose nominal closed loop must be stable (the nominal first), with `G(jw)` on
    /// the scan frequencies.
    witnesses: Vec<(Tf, Vec<Complex64>)>,
}

impl<'a> Problem<'a> {
    pub fn new(structure: &'static Structure, bounds: &'a [Bound], nominal: &Plant, frequencies: (f64, f64)) -> Self {
        let g0 = nominal.tf();
        let mut frequencies_of_bounds: Vec<f64> = Vec::new();
        let bound_at = bounds
            .iter()
            .map(|b| {
                frequencies_of_bounds.iter().position(|&w| w == b.w).unwrap_or_else(|| {
                    frequencies_of_bounds.push(b.w);
                    frequencies_of_bounds.len() - 1
                })
            })
            .collect();
        let g0_at_bounds = frequencies_of_bounds.iter().map(|&w| g0.freqresp(w)).collect();
        let grid = grid(frequencies);
        Problem {
            structure,
            bounds,
            frequencies,
            frequencies_of_bounds,
            g0_at_bounds,
            bound_at,
            lookups: bounds.iter().map(Lookup::new).collect(),
            grid,
            witnesses: Vec::new(),
        }
        .with_witness(nominal)
    }

    /// The problem with `plant`'s closed loop required stable too.
    pub fn with_witness(mut self, plant: &Plant) -> Self {
        let g = plant.tf();
        let on_grid = self.grid.iter().map(|&w| g.freqresp(w)).collect();
        self.witnesses.push((g, on_grid));
        self
    }

    /// The unit-gain shape of the unit point `u`.
    fn shape(&self, u: &[f64]) -> Tf {
        self.structure.shape(&self.structure.values(u, self.frequencies))
    }

    /// The score of the shape at the unit point `u`.
    pub fn score(&self, u: &[f64]) -> Score {
        let shape = self.shape(u);
        // The nominal loop's (gain dB, phase degrees below 0) at each frequency of the bounds.
        let loops: Vec<(f64, f64)> = self
            .frequencies_of_bounds
            .iter()
            .zip(&self.g0_at_bounds)
            .map(|(&w, g)| {
                let l = g * shape.freqresp(w);
                (10.0 * l.norm_sqr().log10(), below_zero(l.arg().to_degrees()))
            })
            .collect();
        let mut sets = Sets::with_capacity(self.bounds.len() + 1);
        for (lookup, &i) in self.lookups.iter().zip(&self.bound_at) {
            let (gain, phase) = loops[i];
            sets.intervals
                .extend(lookup.below_zero(phase).iter().map(|iv| Interval { lo: iv.lo - gain, hi: iv.hi - gain }));
            sets.close();
        }
        let admissible = sets.common();
        let on_grid: Vec<Complex64> = self.grid.iter().map(|&w| shape.freqresp(w)).collect();
        let stabilizing = self.stabilizing(&shape, &on_grid);
        // Without a gain meeting every bound the violation is still measured against the
        // stabilizing gains too: a shape that nearly meets the bounds only at gains that destabilize
        // the nominal loop is far from a design (measured on a |K S| spec, such shapes missed the
        // bounds alone by 1e-7 dB and drew every search to them).
        let Some(admissible) = admissible else {
            if stabilizing.is_empty() {
                // No gain keeps the nominal loop stable: the bounds' miss, charged as a clear
                // violation on top, so that such shapes still rank among themselves.
                return match least_violation(&sets, false) {
                    Score::Violated { db, .. } => Score::Violated { db: db + MISSED_CROSSOVER_DB, bound: None },
                    met => met,
                };
            }
            sets.push(&stabilizing);
            return least_violation(&sets, true);
        };
        // The least gain of each candidate interval, its stability tested by the Routh array (a phase
        // crossover beyond the scan frequencies would escape the sets). A set open below would let
        // the gain vanish: no integral action left.
        let met = intersect(&admissible, &stabilizing)
            .into_iter()
            .filter(|iv| iv.lo.is_finite())
            .map(|iv| 10f64.powf(iv.lo / 20.0))
            .find(|&gain| {
                let k = Tf { num: shape.num.scale(gain), den: shape.den.clone() };
                self.witnesses.iter().all(|(g, _)| g.feedback_is_stable(&k))
            });
        match met {
            Some(gain) => Score::Met { gain, cost: peak_above_crossover(&shape, gain, &on_grid, &self.witnesses[0].1) },
            None => {
                sets.push(&stabilizing);
                match least_violation(&sets, true) {
                    // Every set meets, but no candidate is stable (a crossover the scan missed):
                    // charged as a clear violation, so that the search does not settle there.
                    Score::Violated { db: 0.0, .. } => Score::Violated { db: MISSED_CROSSOVER_DB, bound: None },
                    v => v,
                }
            }
        }
    }

    /// The stabilizing gains (dB) of every witness's loop with `shape` (see the module docs):
    /// each segment ends [`STABILITY_MARGIN_DB`] below its upper end and starts
    /// [`DOWNWARD_MARGIN_DB`] above a finite lower end.
    fn stabilizing(&self, shape: &Tf, on_grid: &[Complex64]) -> Vec<Interval> {
        self.witnesses.iter().fold(vec![Interval::ALL], |set, (g, g_on_grid)| {
            if set.is_empty() { set } else { intersect(&set, &stabilizing_for(g, g_on_grid, shape, on_grid)) }
        })
    }

    /// The controller `k S(s)` of the unit point `u` at loop gain `gain`.
    pub fn controller(&self, u: &[f64], gain: f64) -> Tf {
        let shape = self.shape(u);
        Tf { num: shape.num.scale(gain), den: shape.den }
    }

    /// The frequency and kind of the set a violation names: a bound's, or for nominal stability
    /// the nominal loop's first phase crossover (the lowest scan frequency if it has none).
    pub fn blame(&self, u: &[f64], bound: Option<usize>) -> (f64, BoundKind) {
        if let Some(i) = bound {
            return (self.bounds[i].w, self.bounds[i].kind);
        }
        let shape = self.shape(u);
        let g0_on_grid = &self.witnesses[0].1;
        let l: Vec<Complex64> = self.grid.iter().zip(g0_on_grid).map(|(&w, g)| g * shape.freqresp(w)).collect();
        let i = l.windows(2).position(|p| p[0].im * p[1].im <= 0.0 && p[0].re + p[1].re < 0.0).unwrap_or(0);
        (self.grid[i], BoundKind::Stability)
    }
}

/// The stabilizing gains (dB) of plant `g` (`g_on_grid` on the scan frequencies) with `shape`
/// (`on_grid` there), as [`Problem::stabilizing`] describes.
fn stabilizing_for(g: &Tf, g_on_grid: &[Complex64], shape: &Tf, on_grid: &[Complex64]) -> Vec<Interval> {
    let l: Vec<Complex64> = on_grid.iter().zip(g_on_grid).map(|(s, g)| s * g).collect();
    let mut cuts: Vec<f64> = l
        .windows(2)
        .filter(|p| p[0].im * p[1].im <= 0.0 && p[0].im != p[1].im && p[0].re + p[1].re < 0.0)
        .map(|p| {
            // Where Im L = 0 between the two points, by linear interpolation of log |L|.
            let t = p[0].im / (p[0].im - p[1].im);
            -10.0 * (p[0].norm_sqr().log10() * (1.0 - t) + p[1].norm_sqr().log10() * t)
        })
        .collect();
    cuts.sort_by(f64::total_cmp);
    let edges: Vec<f64> = std::iter::once(f64::NEG_INFINITY).chain(cuts).chain([f64::INFINITY]).collect();
    edges
        .windows(2)
        .map(|e| {
            let lo = if e[0].is_finite() { e[0] + DOWNWARD_MARGIN_DB } else { e[0] };
            (e, Interval { lo, hi: e[1] - STABILITY_MARGIN_DB })
        })
        .filter(|(_, iv)| iv.lo < iv.hi)
        .filter(|(e, _)| {
            let probe = match (e[0].is_finite(), e[1].is_finite()) {
                (true, true) => 0.5 * (e[0] + e[1]),
                (true, false) => e[0] + 20.0,
                (false, true) => e[1] - 20.0,
                (false, false) => 0.0,
            };
            let k = Tf { num: shape.num.scale(10f64.powf(probe / 20.0)), den: shape.den.clone() };
            g.feedback_is_stable(&k)
        })
        .map(|(_, iv)| iv)
        .collect()
}

/// The allowed gains (dB, relative to the shape's loop) of each set one score weighs, in one
/// buffer so that a score allocates once: set `i` is `intervals[ends[i - 1]..ends[i]]`.
struct Sets {
    intervals: Vec<Interval>,
    ends: Vec<usize>,
}

impl Sets {
    fn with_capacity(sets: usize) -> Sets {
        Sets { intervals: Vec::with_capacity(2 * sets), ends: Vec::with_capacity(sets) }
    }

    fn len(&self) -> usize {
        self.ends.len()
    }

    fn get(&self, i: usize) -> &[Interval] {
        let start = if i == 0 { 0 } else { self.ends[i - 1] };
        &self.intervals[start..self.ends[i]]
    }

    /// Ends the set whose intervals were appended to `intervals` since the last one ended.
    fn close(&mut self) {
        self.ends.push(self.intervals.len());
    }

    fn push(&mut self, set: &[Interval]) {
        self.intervals.extend_from_slice(set);
        self.close();
    }

    /// The gains every set allows, or `None` as soon as the sets so far leave none.
    fn common(&self) -> Option<Vec<Interval>> {
        let (mut set, mut next) = (vec![Interval::ALL], Vec::new());
        for i in 0..self.len() {
            next.clear();
            intersect_into(&set, self.get(i), &mut next);
            if next.is_empty() {
                return None;
            }
            std::mem::swap(&mut set, &mut next);
        }
        Some(set)
    }
}

/// The distance (dB) from `x` to the union `set`.
fn distance(x: f64, set: &[Interval]) -> f64 {
    if set.is_empty() {
        return NOTHING_ALLOWED_DB;
    }
    set.iter().map(|iv| (iv.lo - x).max(x - iv.hi).max(0.0)).fold(f64::INFINITY, f64::min)
}

/// The least, over the finite ends of every set, of the worst distance to a set; with
/// `stabilizing`, the last set is the stabilizing gains.
fn least_violation(sets: &Sets, stabilizing: bool) -> Score {
    // Where a set allows nothing, the violation is its own until some gain does worse.
    let empty = (0..sets.len()).position(|i| sets.get(i).is_empty());
    let (mut least, mut at) = (NOTHING_ALLOWED_DB, empty.unwrap_or(sets.len() - 1));
    // The sets in the order they are checked: the one that last ended a check first, as it is
    // likely to end the next one too.
    let mut order: Vec<usize> = (0..sets.len()).collect();
    for x in sets.intervals.iter().flat_map(|iv| [iv.lo, iv.hi]).filter(|x| x.is_finite()) {
        // The worst distance at x (the first such set on ties), abandoned as soon as it reaches
        // the least found so far.
        let mut worst = (0.0, 0);
        for k in 0..order.len() {
            let i = order[k];
            let d = distance(x, sets.get(i));
            if d >= least {
                order.swap(0, k);
                worst.0 = d;
                break;
            }
            if d > worst.0 || (d == worst.0 && i < worst.1) {
                worst = (d, i);
            }
        }
        if worst.0 < least {
            (least, at) = worst;
        }
    }
    Score::Violated { db: least, bound: (!stabilizing || at + 1 < sets.len()).then_some(at) }
}

/// Settings of one search.
#[derive(Debug, Clone)]
pub struct Settings {
    pub seed: u64,
    /// Points in the population.
    pub population: usize,
    /// Generations at most.
    pub generations: usize,
    /// Stop when the best met cost has improved by less than [`Settings::tolerance`] (relative)
    /// over this many generations, or the best violation by less than 1e-3 dB over twice as many.
    pub patience: usize,
    pub tolerance: f64,
    /// Score evaluations at most: the search stops (with the best so far) before a generation
    /// that would pass it. The work budget, the same on every machine.
    pub evaluations: usize,
    /// Give up (with the best so far) when no shape has met every bound after this many
    /// generations: for a caller that would rather start again from a new seed.
    pub met_within: Option<usize>,
    /// Stop (with the best so far) once past this instant: the outer cap in seconds.
    pub deadline: Option<Instant>,
    /// Stop (with the best so far) once this flag is set: a caller that no longer wants the
    /// answer (`qft serve` when its client goes away).
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Settings {
    /// The defaults for a structure of `dimension` variables, within `evaluations` scores.
    pub fn for_dimension(dimension: usize, seed: u64, evaluations: usize, deadline: Option<Instant>) -> Settings {
        Settings {
            seed,
            population: population_size(dimension),
            generations: 100 + 100 * dimension,
            patience: 40,
            tolerance: 1e-3,
            evaluations,
            met_within: None,
            deadline,
            cancel: None,
        }
    }
}

/// Whether a caller's cancel flag (the `cancel` of [`Settings`] and of the engine's options) is
/// given and set.
pub fn cancelled(flag: &Option<Arc<AtomicBool>>) -> bool {
    flag.as_ref().is_some_and(|c| c.load(Ordering::Relaxed))
}

/// What stopped a search before it converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The work budget ([`Settings::evaluations`]) was spent.
    Budget,
    /// The time limit ([`Settings::deadline`]) passed.
    TimeLimit,
    /// The caller set [`Settings::cancel`].
    Cancelled,
}

/// The result of a search.
#[derive(Debug, Clone)]
pub struct Searched {
    /// The best unit point and its score.
    pub best: Vec<f64>,
    pub score: Score,
    /// The final population (unit points), best first, to resume from.
    pub population: Vec<Vec<f64>>,
    pub generations: usize,
    pub evaluations: usize,
    /// What stopped the search, where it did not converge.
    pub stopped: Option<Stop>,
}

/// Population size for `dimension` variables.
pub fn population_size(dimension: usize) -> usize {
    (10 * dimension).clamp(20, 80)
}

/// Searches `problem` from the unit points `start` (the first ones kept, the rest of the
/// population random).
pub fn search(problem: &Problem, start: &[Vec<f64>], settings: &Settings) -> Searched {
    let d = problem.structure.dimension();
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let n = if d == 0 { 1 } else { settings.population.max(4) };
    let mut population: Vec<Vec<f64>> = start.iter().take(n).cloned().collect();
    while population.len() < n {
        population.push((0..d).map(|_| rng.random::<f64>()).collect());
    }
    let mut scores: Vec<Score> = population.par_iter().map(|u| problem.score(u)).collect();
    let mut evaluations = n;
    let best_of =
        |scores: &[Score]| (0..scores.len()).min_by(|&a, &b| scores[a].order(&scores[b])).expect("a population");
    let mut history = vec![scores[best_of(&scores)]];
    let (mut generations, mut stopped) = (0, None);
    while d > 0 && generations < settings.generations && !stalled(&history, settings) {
        let last = history[history.len() - 1];
        if settings.met_within.is_some_and(|g| generations >= g) && !last.is_met() {
            break;
        }
        if evaluations + n > settings.evaluations {
            stopped = Some(Stop::Budget);
            break;
        }
        if settings.deadline.is_some_and(|t| Instant::now() > t) {
            stopped = Some(Stop::TimeLimit);
            break;
        }
        if cancelled(&settings.cancel) {
            stopped = Some(Stop::Cancelled);
            break;
        }
        let best = population[best_of(&scores)].clone();
        let f = 0.5 + 0.4 * rng.random::<f64>();
        let trials: Vec<Vec<f64>> = (0..n).map(|i| trial(&population, i, &best, f, &mut rng)).collect();
        let trial_scores: Vec<Score> = trials.par_iter().map(|u| problem.score(u)).collect();
        evaluations += n;
        for (i, (t, s)) in trials.into_iter().zip(trial_scores).enumerate() {
            if s.order(&scores[i]).is_le() {
                population[i] = t;
                scores[i] = s;
            }
        }
        history.push(scores[best_of(&scores)]);
        generations += 1;
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| scores[a].order(&scores[b]));
    let best = population[order[0]].clone();
    let population = order.iter().map(|&i| population[i].clone()).collect();
    Searched { best, score: scores[order[0]], population, generations, evaluations, stopped }
}

/// True when the best score has stopped improving (see [`Settings::patience`]).
fn stalled(history: &[Score], s: &Settings) -> bool {
    let last = history[history.len() - 1];
    let window = if last.is_met() { s.patience } else { 2 * s.patience };
    let Some(&before) = history.len().checked_sub(window + 1).map(|i| &history[i]) else { return false };
    match (before, last) {
        (Score::Met { cost: a, .. }, Score::Met { cost: b, .. }) => b > a * (1.0 - s.tolerance),
        (Score::Violated { db: a, .. }, Score::Violated { db: b, .. }) => b > a - 1e-3,
        _ => false,
    }
}

/// DE/current-to-best/1/bin, `x_i + f (best - x_i) + f (x_r1 - x_r2)`, crossed over with `x_i`
/// at rate 0.9 (at least one coordinate from the mutant), reflected into the unit box.
fn trial(population: &[Vec<f64>], i: usize, best: &[f64], f: f64, rng: &mut StdRng) -> Vec<f64> {
    let n = population.len();
    let (r1, r2) = loop {
        let (a, b) = (rng.random_range(0..n), rng.random_range(0..n));
        if a != b && a != i && b != i {
            break (a, b);
        }
    };
    let x = &population[i];
    let forced = rng.random_range(0..x.len());
    (0..x.len())
        .map(|j| {
            let cross = j == forced || rng.random::<f64>() < 0.9;
            let v =
                if cross { x[j] + f * (best[j] - x[j]) + f * (population[r1][j] - population[r2][j]) } else { x[j] };
            reflect(v)
        })
        .collect()
}

/// `v` folded back into `[0, 1]`.
fn reflect(v: f64) -> f64 {
    let v = v.rem_euclid(2.0);
    if v > 1.0 { 2.0 - v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Param, UncertaintyBox, grid};
    use crate::qft::bounds::PointSpec;
    use crate::qft::structures::Structure;
    use crate::qft::templates::Template;

    /// The tracking bound at 1 rad/s of the paper's box for a spread of 6 dB, with nothing
    /// allowed at any phase where `empty`.
    fn tracking_bound(empty: bool) -> (Bound, Plant) {
        let u = UncertaintyBox::paper();
        let plants = grid(&u, &Param::ALL, 2).unwrap();
        let t = Template::new(&plants, &u.nominal(), 1.0);
        let mut bound = Bound::new(PointSpec::Tracking { allowed_db: 6.0 }, &t, 5.0, 0.05);
        if empty {
            bound.allowed.iter_mut().for_each(Vec::clear);
        }
        (bound, u.nominal())
    }

    /// `pdd2` against [`tracking_bound`], giving up after `met_within` generations without a met
    /// shape.
    fn search_tracking(empty: bool, met_within: Option<usize>) -> Searched {
        let (bound, nominal) = tracking_bound(empty);
        let structure = Structure::by_name("pdd2").unwrap();
        let range = (0.01, 1000.0);
        let problem = Problem::new(structure, std::slice::from_ref(&bound), &nominal, range);
        let settings = Settings { met_within, ..Settings::for_dimension(structure.dimension(), 7, 1_000_000, None) };
        search(&problem, &[structure.unit(&structure.start(range), range)], &settings)
    }

    #[test]
    fn a_search_with_no_met_shape_by_met_within_gives_up_there_and_a_met_one_goes_on() {
        // A bound that allows nothing: every shape scores the same violation, so the search
        // stalls at its 80th generation (twice the patience), or gives up at the 5th.
        let (stalled, given_up) = (search_tracking(true, None), search_tracking(true, Some(5)));
        assert_eq!(stalled.score, Score::Violated { db: NOTHING_ALLOWED_DB, bound: Some(0) });
        assert_eq!(stalled.generations, 80);
        assert!(!given_up.score.is_met() && given_up.generations == 5);
        assert_eq!(given_up.evaluations, 6 * population_size(3));
        assert_eq!(given_up.stopped, None);
        // A spread of 6 dB is met within 5 generations; the search then lowers the cost as it
        // would without the limit.
        let (free, limited) = (search_tracking(false, None), search_tracking(false, Some(5)));
        assert!(limited.score.is_met() && limited.generations > 5);
        assert_eq!((limited.score, limited.generations), (free.score, free.generations));
    }

    #[test]
    fn a_shape_whose_bounds_nearly_meet_only_at_destabilizing_gains_scores_its_distance_to_stability() {
        // pdd2 at its start on the paper's nominal plant: the nominal loop is stable for loop
        // gains below `top` dB alone (a phase crossover above). Two bounds at 10 rad/s, each the
        // same at every phase, allow k >= top + 20 and k <= top + 18 dB: 2 dB apart, both far in
        // the destabilizing gains.
        let nominal = UncertaintyBox::paper().nominal();
        let structure = Structure::by_name("pdd2").unwrap();
        let range = (0.01, 1000.0);
        let u = structure.unit(&structure.start(range), range);
        let free = Problem::new(structure, &[], &nominal, range);
        let shape = free.shape(&u);
        let on_grid: Vec<Complex64> = free.grid.iter().map(|&w| shape.freqresp(w)).collect();
        let stabilizing = free.stabilizing(&shape, &on_grid);
        assert_eq!(stabilizing.len(), 1, "{stabilizing:?}");
        let top = stabilizing[0].hi;
        assert!(stabilizing[0].lo == f64::NEG_INFINITY && top.is_finite());
        let l0_db = crate::lti::tf::db((nominal.tf().freqresp(10.0) * shape.freqresp(10.0)).norm());
        let flat = |iv: Interval| {
            let phases: Vec<f64> = (0..72).map(|k| -5.0 * k as f64).collect();
            Bound { kind: BoundKind::Stability, w: 10.0, allowed: vec![vec![iv]; phases.len()], phases }
        };
        let bounds = [
            flat(Interval { lo: l0_db + top + 20.0, hi: f64::INFINITY }),
            flat(Interval { lo: f64::NEG_INFINITY, hi: l0_db + top + 18.0 }),
        ];
        // The bounds alone are missed by 2 dB (at either end); the least worst distance to them and
        // to the stabilizing gains is 18 dB, at top + 18, and it is stability's.
        let Score::Violated { db, bound } = Problem::new(structure, &bounds, &nominal, range).score(&u) else {
            panic!("no gain meets both bounds");
        };
        assert!((db - 18.0).abs() < 1e-9 && bound.is_none(), "{db} dB at {bound:?}");
    }
}
