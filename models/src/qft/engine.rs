//! The QFT design engine: templates, bounds, loop shaping, prefilter and verification, with no
//! manual step.
//!
//! 1. **Templates** ([`crate::qft::templates`]) of the plant grid at the design frequencies and at
//!    [`GUARD_FREQUENCIES`] log-spaced guard frequencies from the first design frequency to the
//!    top of the dense grid (robust stability must hold at every frequency, not only at ten).
//! 2. **Bounds** ([`crate::qft::bounds`]): robust tracking at the design frequencies and at the
//!    guard frequencies between them, robust stability
//!    (and the optional sensitivity, input-disturbance and control-effort specs) at design and
//!    guard frequencies. The tracking bounds ask for `(1 - reserve)` of the allowed spread, so
//!    that the prefilter has a band of at least `reserve` times the allowed spread to fit in:
//!    at 0.01 rad/s the whole allowed spread is 3e-5 dB.
//! 3. **Loop shaping** ([`crate::qft::search`]): the cheapest controller of the structure, its
//!    shape searched globally, its gain exact from the bounds.
//! 4. **Dense check and correction**: the loop is analysed over the whole plant grid
//!    ([`crate::qft::analysis::analyze`], the analysis `qft analyze` runs) on the dense grid. Where
//!    `|L/(1+L)|` exceeds `M`, or where the closed-loop spread leaves the prefilter no band
//!    (a dense frequency where the spread exceeds `(1 - reserve/2)` of the allowed), that
//!    frequency gets its own template and bound and the loop is shaped again, until nothing is
//!    violated (at most `max_corrections` times); the search resumes from its last population.
//! 5. **Prefilter** ([`crate::qft::prefilter`]): bands from the closed-loop extremes over the plant
//!    grid at the design and dense frequencies, LP fit.
//! 6. **Verify**: the full analysis of `K` and `F` (tracking, `|F T|` within the bounds, `M` on
//!    the dense grid, closed-loop stability of every plant by the Routh array), and `|F T|`
//!    within the bounds on the dense tracking grid; a design that misses any spec is an error,
//!    never a result.
//!
//! Each structure of the library ([`crate::qft::structures::LIBRARY`], simplest first) is tried
//! in turn within the work budget (score evaluations, [`Options::budget`]), first with the
//! smallest prefilter reserve of [`RESERVE_STEPS`] (the loop may take the most of the allowed
//! spread), and with a larger one only where the prefilter cannot fit the band the loop leaves;
//! where no loop can be shaped (steps 3-4 fail), the next structure is tried. Past the first
//! design the richer structures are tried while they cut the cost; where none gives a design the
//! searches restart until the budget is spent; a design far dearer than the plant's gain suggests
//! is polished ([`design`] tells each step). The outcome says which structure and reserve the
//! design was made with, and every structure tried with its cost.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use rayon::prelude::*;

use crate::lti::tf::{Tf, logspace};
use crate::plant::{Param, Plant, UncertaintyBox, grid};
use crate::qft::QftDesignError;
use crate::qft::analysis::{Analysis, analyze, dense_grid};
use crate::qft::bounds::{Bound, BoundKind, PointSpec, jointly_satisfiable};
use crate::qft::design::Design;
use crate::qft::prefilter::{self, Band};
use crate::qft::search::{self, Problem, Score, Searched, Settings, Stop};
use crate::qft::shaping::{self, PaperStructure, Shaped};
use crate::qft::specs::Specs;
use crate::qft::structures::{LIBRARY, Structure};
use crate::qft::templates::Template;

/// Guard frequencies for robust stability, log-spaced from the first design frequency to the
/// top of the dense grid.
pub const GUARD_FREQUENCIES: usize = 120;

/// Dense frequencies of the tracking and prefilter check, log-spaced from the first to the last
/// design frequency: the range the tracking spec is given for. Above it the closed-loop spread
/// is the plants' own resonance spread (|L| << 1 there), which no feedback changes.
pub const DENSE_TRACKING: usize = 200;

/// Which structures the engine tries.
#[derive(Debug, Clone, Copy)]
pub enum Choice {
    /// Every structure of the library, simplest first, until one gives a design; then the richer
    /// ones while each cuts the cost by more than [`RICHER_GAIN`].
    Auto,
    /// This one alone.
    One(&'static Structure),
}

impl Choice {
    pub fn structures(&self) -> Vec<&'static Structure> {
        match *self {
            Choice::Auto => LIBRARY.iter().collect(),
            Choice::One(s) => vec![s],
        }
    }
}

/// The default work budget of the search: score evaluations over every structure and restart
/// (45 to 60 s on 2 cores where all of it is spent, as on a plant no structure serves).
pub const BUDGET: usize = 900_000;

/// The default time limit of a design, seconds: an outer cap only, past which the outcome would
/// depend on the machine's speed.
pub const TIME_LIMIT: f64 = 600.0;

/// Settings of the engine; [`Options::default`] is the paper's procedure.
#[derive(Debug, Clone)]
pub struct Options {
    /// Grid points per parameter (all ten vary).
    pub points: usize,
    pub structure: Choice,
    /// Seed of the search's random numbers: the same seed gives the same design.
    pub seed: u64,
    /// Score evaluations the search may take over every structure and restart (the work budget:
    /// the same answer on every machine).
    pub budget: usize,
    /// Seconds the design may take; past it the engine stops with the best candidate so far (the
    /// only way the outcome can depend on the machine's speed).
    pub time_limit: f64,
    /// Phase grid of the bounds and of the phase-pair search, degrees.
    pub phase_step: f64,
    /// Gain tolerance of the tracking bounds, dB.
    pub gain_tol_db: f64,
    /// Order of the prefilter (raised automatically up to `prefilter_order + 3` if infeasible).
    pub prefilter_order: usize,
    /// Dense frequencies of the stability check (0.01..1000 rad/s), as `qft analyze --dense`.
    pub dense: usize,
    /// Fraction of the allowed tracking spread left to the prefilter.
    pub reserve: f64,
    /// Frequencies of the phase pair of the paper's shaping (`qft paper`); `None` picks them
    /// (see [`default_pair`]).
    pub pair: Option<(f64, f64)>,
    /// Corrections allowed after the first shaping; with 0, any violation the dense check finds
    /// is an error.
    pub max_corrections: usize,
    /// Set by another thread to stop the design early (it then ends as not found, stopped by
    /// [`Stop::Cancelled`]): `qft serve` sets it when the client goes away.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Options {
    /// `Err(Cancelled)` once [`Options::cancel`] is set: checked at every frequency of the
    /// templates and bounds, so that a cancelled design stops within one frequency's work.
    fn unless_cancelled(&self) -> Result<(), QftDesignError> {
        if search::cancelled(&self.cancel) { Err(QftDesignError::Cancelled) } else { Ok(()) }
    }
}

impl Default for Options {
    fn default() -> Options {
        Options {
            points: 3,
            structure: Choice::Auto,
            seed: 0,
            budget: BUDGET,
            time_limit: TIME_LIMIT,
            phase_step: 1.0,
            gain_tol_db: 0.1,
            prefilter_order: 3,
            dense: 2000,
            reserve: 0.2,
            pair: None,
            max_corrections: 30,
            cancel: None,
        }
    }
}

/// Seconds spent in each stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    pub templates: f64,
    pub bounds: f64,
    pub shaping: f64,
    pub prefilter: f64,
    pub verify: f64,
}

impl Timings {
    pub fn total(&self) -> f64 {
        self.templates + self.bounds + self.shaping + self.prefilter + self.verify
    }
}

/// What the engine produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub design: Design,
    /// The structure of the controller.
    pub structure: &'static Structure,
    /// Every structure the engine tried, in the order it first did, with its cost or its closest
    /// miss (this design's structure among them).
    pub tried: Vec<Tried>,
    /// The factors' variable values (rad/s, dampings), in the structure's order.
    pub values: Vec<f64>,
    /// The loop gain in front of the unit-gain shape.
    pub gain: f64,
    /// The controller's cost of feedback, V/N ([`crate::qft::structures::cost_of_feedback`]).
    pub cost: f64,
    /// Generations and score evaluations of the search, over every attempt and restart, and the
    /// work budget ([`Options::budget`]) they were counted against.
    pub generations: usize,
    pub evaluations: usize,
    pub budget: usize,
    /// The cost the plant's gain suggests ([`reference_cost`]), V/N.
    pub reference_cost: f64,
    /// Up to where the tracking spec asks for feedback ([`Specs::feedback_up_to`]), rad/s.
    pub feedback_up_to: Option<f64>,
    /// Frequencies the correction added, with the kind of bound added there.
    pub corrections: Vec<(f64, BoundKind)>,
    /// Plants of the grid the correction made stability witnesses (unstable plants the bounds
    /// did not see; see [`crate::qft::search`]).
    pub witnesses: Vec<Plant>,
    pub prefilter_order: usize,
    /// The final analysis on the design frequencies and the dense grid.
    pub analysis: Analysis,
    /// The worst `|F T|` excess over `[|Bl|, |Bu|]` (dB, negative when met) on the dense
    /// tracking grid, and where.
    pub dense_band_excess_db: f64,
    pub dense_band_frequency: f64,
    /// The reserve the design was made with ([`RESERVE_STEPS`]).
    pub reserve: f64,
    pub timings: Timings,
    pub plants: usize,
}

/// The phase-pair frequencies: the design frequencies nearest 1 rad/s and 50 rad/s in log
/// distance, where the PDD2 numerator's phase is well spread for loops that cross over near
/// 10-30 rad/s (two distinct frequencies in any case).
pub fn default_pair(freqs: &[f64]) -> (f64, f64) {
    let nearest = |target: f64, skip: Option<f64>| {
        freqs
            .iter()
            .copied()
            .filter(|&w| Some(w) != skip)
            .min_by(|a, b| (a / target).ln().abs().total_cmp(&(b / target).ln().abs()))
            .expect("two design frequencies")
    };
    let a = nearest(1.0, None);
    (a, nearest(50.0, Some(a)))
}

fn check_options(specs: &Specs, o: &Options) -> Result<(), QftDesignError> {
    let bad = |field: &str, value: f64, allowed: &str| {
        Err(QftDesignError::BadOption { field: field.into(), value, allowed: allowed.into() })
    };
    if specs.frequencies.len() < 2 {
        return bad("frequencies", specs.frequencies.len() as f64, "at least 2 design frequencies");
    }
    if !(2..=4).contains(&o.points) {
        return bad(
            "points",
            o.points as f64,
            "2 to 4 points per parameter (a single plant has no uncertainty to design against)",
        );
    }
    if !(o.phase_step > 0.0 && o.phase_step <= 10.0 && (360.0 / o.phase_step).fract() == 0.0) {
        return bad("phase_step", o.phase_step, "a divisor of 360 degrees, at most 10");
    }
    if !(o.gain_tol_db > 0.0 && o.gain_tol_db <= 1.0) {
        return bad("gain_tol_db", o.gain_tol_db, "in (0, 1] dB");
    }
    if !(1..=8).contains(&o.prefilter_order) {
        return bad("prefilter_order", o.prefilter_order as f64, "1 to 8");
    }
    if o.dense < 2 {
        return bad("dense", o.dense as f64, "at least 2 frequencies");
    }
    if !(o.reserve > 0.0 && o.reserve < 1.0) {
        return bad("reserve", o.reserve, "in (0, 1)");
    }
    if o.budget < MIN_SEARCH {
        return bad("budget", o.budget as f64, "at least 2000 score evaluations");
    }
    if !(o.time_limit > 0.0 && o.time_limit.is_finite()) {
        return bad("time_limit", o.time_limit, "a finite number of seconds greater than 0");
    }
    Ok(())
}

/// The fraction by which the stability bounds tighten `M`: the cheapest loop of a shape sits on
/// its bounds, and the dense check, which holds it to `M` itself, then finds it a hair over `M`
/// between bound frequencies and phases; corrections chasing such hairs do not converge.
pub const M_MARGIN: f64 = 0.01;

/// The single-plant specs at `w`: stability with `M` times `(1 - margin)` (the design's bounds
/// take [`M_MARGIN`], the spec-infeasibility check none) and each weighted spec whose range holds
/// `w`, its weight likewise tightened.
pub fn point_specs(specs: &Specs, w: f64, margin: f64) -> Vec<PointSpec> {
    let mut out = vec![PointSpec::Stability { m: specs.m * (1.0 - margin) }];
    out.extend(specs.weighted.iter().filter(|s| s.holds_at(w)).map(|s| s.kind.point_spec(s.limit(w) * (1.0 - margin))));
    out
}

/// The bounds of `specs` for `template`, failing on one that allows nothing at any phase.
fn bounds_for(template: &Template, list: &[PointSpec], o: &Options) -> Result<Vec<Bound>, QftDesignError> {
    list.iter()
        .map(|&spec| {
            let b = Bound::new(spec, template, o.phase_step, o.gain_tol_db);
            if b.allowed.iter().all(Vec::is_empty) {
                return Err(QftDesignError::EmptyBound { frequency: template.w, bound: b.kind });
            }
            Ok(b)
        })
        .collect()
}

/// The design with controller `k`, prefilter `f` and the specs' frequencies replaced by `freqs`.
fn with_frequencies(k: &Tf, f: &Tf, specs: &Specs, freqs: &[f64]) -> Design {
    Design {
        controller: k.clone(),
        prefilter: f.clone(),
        specs: Specs { frequencies: freqs.to_vec(), ..specs.clone() },
    }
}

/// The first violation the dense check finds, as (frequency, kind, excess).
fn dense_violation(
    dense: &Analysis,
    tracking: Option<&Analysis>,
    specs: &Specs,
    reserve: f64,
) -> Option<(f64, BoundKind, f64)> {
    let Some(tracking) = tracking.filter(|_| dense.m_bound_met && dense.unstable_plants == 0) else {
        return Some((dense.worst_m_frequency, BoundKind::Stability, crate::lti::tf::db(dense.worst_m / specs.m)));
    };
    if let Some(r) = dense.weighted.iter().find(|r| !r.met) {
        return Some((r.frequency, r.kind.bound_kind(), crate::lti::tf::db(r.worst / r.limit_at_worst)));
    }
    (0..tracking.frequencies.len())
        .map(|i| (tracking.frequencies[i], tracking.spread_db[i] - (1.0 - 0.5 * reserve) * tracking.allowed_db[i]))
        .filter(|&(_, excess)| excess > 0.0)
        .max_by(|a, b| (a.1 / specs.allowed_db_at(a.0)).total_cmp(&(b.1 / specs.allowed_db_at(b.0))))
        .map(|(w, excess)| (w, BoundKind::Tracking, excess))
}

/// The reserves tried in turn, as fractions of [`Options::reserve`]. A smaller reserve asks less
/// of the loop (more of the allowed spread for `|T|`, so a cheaper controller) and leaves the
/// prefilter a narrower band; the final check is the same. So each structure is shaped with the
/// smallest first, and with a larger one only when the prefilter cannot fit the band the loop
/// leaves; a structure that cannot be shaped with the smallest cannot with a larger one.
pub const RESERVE_STEPS: [f64; 3] = [0.25, 0.5, 1.0];

/// Designs `K` and `F` for the uncertainty box `uncertainty` to meet `specs`, within the work
/// budget `o.budget` (score evaluations) and the time limit `o.time_limit`:
///
/// 1. **Climb**: each structure of `o.structure` in turn, simplest first, with the reserves of
///    [`RESERVE_STEPS`] (times `o.reserve`) while the prefilter does not fit. Once one gives a
///    verified design, the next richer ones are tried while each lowers the cost by more than
///    [`RICHER_GAIN`] (5 %); the cheapest verified design is kept.
/// 2. **Restarts**: while no structure has given a design, the search of the structure whose
///    candidate came closest (its violation in dB times one more than its restarts so far, so
///    that one stuck structure does not take the whole budget) starts again, from a seed drawn
///    from `o.seed` ([`restart_seed`]), afresh with the first search's recipe ([`Run::restart`]
///    says why). A design found climbs on from there.
/// 3. **Polish**: where the design costs more than [`POLISH_ABOVE`] times the plant's
///    paper-scaled reference ([`reference_cost`]), fresh restarts of the structures that gave a
///    design, each held below the best cost and given up at [`POLISH_MET_WITHIN`] generations
///    without a met shape, until [`POLISH_PATIENCE`] searches in a row lower the cost by less
///    than 1 % or the budget is spent.
///
/// Every step is counted in evaluations, so the same seed gives the same design bit for bit on
/// any machine and thread count; only the time limit, an outer cap, depends on the machine.
/// Where no design is found, [`QftDesignError::NotFound`] gives the closest candidate of all and
/// what stopped the search.
pub fn design(uncertainty: &UncertaintyBox, specs: &Specs, o: &Options) -> Result<Outcome, QftDesignError> {
    check_options(specs, o)?;
    let mut run = Run::new(uncertainty, specs, o)?;
    let structures = o.structure.structures();
    let mut best = run.climb(&structures, 0, None)?;
    while best.is_none() {
        let Some(i) = run.closest_to_restart(&structures) else { break };
        best = run.restart(&structures, i)?;
    }
    let Some(best) = best else { return Err(run.not_found()) };
    run.polish(&structures, best)
}

/// What fails the search when no structure gives a design: the closest candidate, and what
/// stopped it.
fn not_found(tried: &[Tried], work: &Work, seconds: f64, feedback_up_to: Option<f64>) -> QftDesignError {
    let closest = tried
        .iter()
        .filter_map(|t| t.closest.as_ref())
        .min_by(|a, b| a.violation_db.total_cmp(&b.violation_db))
        .expect("a failed design tried a structure");
    QftDesignError::NotFound {
        structures: tried.iter().map(|t| t.structure.name.to_string()).collect(),
        best: closest.structure.into(),
        frequency: closest.frequency,
        bound: closest.bound,
        violation_db: closest.violation_db,
        seconds,
        evaluations: work.used,
        budget: work.limit,
        stopped: work.stopped(),
        feedback_up_to,
    }
}

/// The cost above which a design is polished, as a multiple of [`reference_cost`].
pub const POLISH_ABOVE: f64 = 2.0;

/// Polish searches in a row that may lower the cost by less than 1 % before the polish stops.
/// `valve-gain-25pct` seed 0 reaches its cheap basin (4.1e-3 V/N, against 2.8e-2) on its eighth
/// (README).
pub const POLISH_PATIENCE: usize = 12;

/// Generations after which a polish search that has met no bound set gives up for the next seed.
/// A design is in hand, so a new basin is worth more than a long search: on `worn-valve` and
/// `valve-gain-25pct` every polish search that gave a design met the bounds by its 184th
/// generation, and those not met by their 200th never did (they ran 250 to 900).
pub const POLISH_MET_WITHIN: usize = 200;

/// How much cheaper (relative) a richer structure's design must be for the climb to go on.
pub const RICHER_GAIN: f64 = 0.05;

/// The frequency the paper's nominal loop crosses 0 dB at, rad/s: where the loop gain of any
/// plant must come to about 1 for the paper's tracking bounds.
const PAPER_CROSSOVER: f64 = 17.1;

/// The cost a plant's gain suggests: the paper's `K` (3.113e-3 V/N) scaled by the paper's
/// nominal plant gain over this nominal's at the paper's crossover, so that the loop crosses
/// over where the paper's does. A design far above it is polished ([`POLISH_ABOVE`]); the zoo
/// bench prints each design's cost over it.
pub fn reference_cost(nominal: &Plant, specs: &Specs) -> f64 {
    let paper = UncertaintyBox::paper().nominal().tf().freqresp(PAPER_CROSSOVER).norm();
    paper_cost(specs) * paper / nominal.tf().freqresp(PAPER_CROSSOVER).norm()
}

/// The seed of restart `restart` of structure `structure` (its place in the library): `seed`
/// itself for the first search, then a splitmix64 draw from it, so that restarts are
/// independent of each other and of the seeds a user gives next.
pub fn restart_seed(seed: u64, structure: usize, restart: usize) -> u64 {
    if restart == 0 {
        return seed;
    }
    let mut z = seed ^ ((structure as u64) << 32 | restart as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The work budget: score evaluations used and allowed, the time limit and the caller's cancel.
#[derive(Debug)]
struct Work {
    used: usize,
    limit: usize,
    deadline: Instant,
    timed_out: bool,
    cancel: Option<Arc<AtomicBool>>,
}

impl Work {
    fn remaining(&self) -> usize {
        self.limit.saturating_sub(self.used)
    }

    fn cancelled(&self) -> bool {
        search::cancelled(&self.cancel)
    }

    /// True when no search can run any more.
    fn spent(&self) -> bool {
        self.remaining() == 0 || self.timed_out || Instant::now() > self.deadline || self.cancelled()
    }

    fn stopped(&self) -> Option<Stop> {
        if self.cancelled() {
            Some(Stop::Cancelled)
        } else if self.timed_out || Instant::now() > self.deadline {
            Some(Stop::TimeLimit)
        } else if self.remaining() < MIN_SEARCH {
            Some(Stop::Budget)
        } else {
            None
        }
    }
}

/// Evaluations below which a restart is not worth starting: one population of the richest
/// structure for a few generations.
const MIN_SEARCH: usize = 2_000;

/// One structure as the engine tried it: how often, its best design's cost, its closest miss.
/// Serialised as `{structure, searches, cost, violation_db}` (the structure by name).
#[derive(Debug, Clone)]
pub struct Tried {
    pub structure: &'static Structure,
    /// Searches run (the first and each restart or polish).
    pub searches: usize,
    /// The cost of its cheapest verified design, V/N.
    pub cost: Option<f64>,
    /// Its closest failed candidate.
    closest: Option<Closest>,
}

impl Tried {
    /// The closest failed candidate's worst violation (dB), where a search of it failed.
    pub fn violation_db(&self) -> Option<f64> {
        self.closest.as_ref().map(|c| c.violation_db)
    }
}

impl serde::Serialize for Tried {
    fn serialize<S: serde::Serializer>(&self, to: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut s = to.serialize_struct("Tried", 4)?;
        s.serialize_field("structure", self.structure.name)?;
        s.serialize_field("searches", &self.searches)?;
        s.serialize_field("cost", &self.cost)?;
        s.serialize_field("violation_db", &self.violation_db())?;
        s.end()
    }
}

/// The state of one [`design`]: what every attempt shares, the work done, each structure tried.
struct Run<'a> {
    setup: Setup,
    point_bounds: PointBounds,
    specs: &'a Specs,
    o: &'a Options,
    /// The bounds at the design frequencies of each reserve, computed once for every structure.
    reserve_bounds: [Option<Result<Vec<Bound>, Failure>>; RESERVE_STEPS.len()],
    time: Timings,
    work: Work,
    start: Instant,
    tried: Vec<Tried>,
    generations: usize,
    /// A shaped loop whose prefilter no reserve could fit: the furthest a failed attempt got.
    prefilter_error: Option<QftDesignError>,
    /// Set once the polish starts: its searches give up at [`POLISH_MET_WITHIN`].
    polishing: bool,
}

impl<'a> Run<'a> {
    fn new(uncertainty: &UncertaintyBox, specs: &'a Specs, o: &'a Options) -> Result<Run<'a>, QftDesignError> {
        let start = Instant::now();
        let mut time = Timings::default();
        let setup = Setup::new(uncertainty, specs, o)?;
        time.templates += start.elapsed().as_secs_f64();
        let clock = Instant::now();
        let point_bounds = PointBounds::new(&setup, specs, o)?;
        time.bounds += clock.elapsed().as_secs_f64();
        let deadline = start + std::time::Duration::from_secs_f64(o.time_limit);
        Ok(Run {
            setup,
            point_bounds,
            specs,
            o,
            reserve_bounds: Default::default(),
            time,
            work: Work { used: 0, limit: o.budget, deadline, timed_out: false, cancel: o.cancel.clone() },
            start,
            tried: Vec::new(),
            generations: 0,
            prefilter_error: None,
            polishing: false,
        })
    }

    /// The entry of `structure` in [`Run::tried`], added on first use.
    fn tried(&mut self, structure: &'static Structure) -> &mut Tried {
        let i = match self.tried.iter().position(|t| std::ptr::eq(t.structure, structure)) {
            Some(i) => i,
            None => {
                let t = Tried { structure, searches: 0, cost: None, closest: None };
                self.tried.push(t);
                self.tried.len() - 1
            }
        };
        &mut self.tried[i]
    }

    /// Step 1 of [`design`] from `structures[from]` on, with `best` the design so far.
    fn climb(
        &mut self,
        structures: &[&'static Structure],
        from: usize,
        mut best: Option<Outcome>,
    ) -> Result<Option<Outcome>, QftDesignError> {
        for (i, &structure) in structures.iter().enumerate().skip(from) {
            if self.work.spent() {
                break;
            }
            // Each structure a fair share of what is left, so that the first pass reaches them all.
            let share = self.work.remaining() / (structures.len() - i);
            // The best design so far, or else the closest candidate of the structure tried before,
            // where this structure extends its structure. After a restart the best design's
            // structure need not be the last one tried.
            let range = search_range(self.specs);
            let before = match &best {
                Some(b) => structure.extend(b.structure, &b.values, range),
                None => self.tried.last().and_then(|t| {
                    let c = t.closest.as_ref().filter(|c| !c.values.is_empty())?;
                    structure.extend(t.structure, &c.values, range)
                }),
            };
            let ceiling = best.as_ref().map_or(f64::INFINITY, |b| (1.0 - RICHER_GAIN) * b.cost);
            // A larger reserve than the design's asks more of the loop: it cannot be cheaper.
            let reserves = best.as_ref().map_or(RESERVE_STEPS.len(), |b| reserve_steps_to(b.reserve, self.o));
            let found = self.attempt(structure, 0, before.into_iter().collect(), ceiling, share, reserves)?;
            // A design found is below the ceiling, so cheaper than `best` by RICHER_GAIN.
            match (found, &best) {
                (Some(o), _) => best = Some(o),
                (None, Some(_)) => break,
                (None, None) => {}
            }
        }
        Ok(best)
    }

    /// The structure step 2 of [`design`] restarts next, by its place in `structures`; `None`
    /// when the budget is spent or no candidate can be restarted from.
    fn closest_to_restart(&self, structures: &[&'static Structure]) -> Option<usize> {
        if self.work.remaining() < MIN_SEARCH || self.work.spent() {
            return None;
        }
        let rank = |t: &Tried| t.closest.as_ref().map(|c| c.violation_db * t.searches as f64);
        self.tried
            .iter()
            // A structure without variables (the integrator) gives the same candidate every time.
            .filter(|t| t.structure.dimension() > 0 && rank(t).is_some_and(f64::is_finite))
            .min_by(|a, b| rank(a).unwrap().total_cmp(&rank(b).unwrap()))
            .and_then(|t| structures.iter().position(|s| std::ptr::eq(*s, t.structure)))
    }

    /// Restarts the search of `structures[i]` afresh: the first search's recipe (population,
    /// strategy, the structure's start) with the next seed drawn from `o.seed`. A search started
    /// from a closest candidate converges back to it (the candidate is a local minimum of the
    /// violation), and one that explores without the pull to the best stalls further off (both
    /// measured on `worn-valve`, README); a new seed lands the population in another basin. A
    /// design found climbs on to the richer structures.
    fn restart(&mut self, structures: &[&'static Structure], i: usize) -> Result<Option<Outcome>, QftDesignError> {
        let structure = structures[i];
        let restart = self.tried(structure).searches;
        let share = self.work.remaining();
        match self.attempt(structure, restart, Vec::new(), f64::INFINITY, share, RESERVE_STEPS.len())? {
            Some(o) => self.climb(structures, i + 1, Some(o)),
            None => Ok(None),
        }
    }

    /// Step 3 of [`design`]: `best` polished where it costs far more than its reference: fresh
    /// searches (as [`Run::restart`] starts them) of the structures that have given a design,
    /// in turn, each held below 99 % of the best cost so far. The basins of a hard plant's
    /// designs differ in cost more than tenfold (`valve-gain-25pct`, README), and a new seed is what
    /// reaches another; a structure that gave no design gives none below it either. Each search
    /// gives up when it has met no bound set by [`POLISH_MET_WITHIN`] generations. The polish
    /// ends after [`POLISH_PATIENCE`] searches in a row that lower the cost by less than 1 %, or
    /// with the budget.
    fn polish(mut self, structures: &[&'static Structure], mut best: Outcome) -> Result<Outcome, QftDesignError> {
        let reference = reference_cost(&self.setup.nominal, self.specs);
        let designed: Vec<&'static Structure> = structures
            .iter()
            .copied()
            .filter(|s| {
                s.dimension() > 0 && self.tried.iter().any(|t| std::ptr::eq(t.structure, *s) && t.cost.is_some())
            })
            .collect();
        let mut idle = 0;
        self.polishing = true;
        for &structure in designed.iter().cycle() {
            let spent = self.work.remaining() < MIN_SEARCH || self.work.spent();
            if spent || idle >= POLISH_PATIENCE || best.cost <= POLISH_ABOVE * reference {
                break;
            }
            let restart = self.tried(structure).searches;
            let (share, reserves) = (self.work.remaining(), reserve_steps_to(best.reserve, self.o));
            match self.attempt(structure, restart, Vec::new(), 0.99 * best.cost, share, reserves)? {
                Some(o) => (best, idle) = (o, 0),
                None => idle += 1,
            }
        }
        best.tried = self.tried.clone();
        best.generations = self.generations;
        best.evaluations = self.work.used;
        best.budget = self.work.limit;
        best.reference_cost = reference;
        best.feedback_up_to = self.setup.feedback_up_to(self.specs);
        best.timings = self.time;
        Ok(best)
    }

    fn not_found(self) -> QftDesignError {
        if let Some(e) = self.prefilter_error {
            return e;
        }
        let feedback_up_to = self.setup.feedback_up_to(self.specs);
        not_found(&self.tried, &self.work, self.start.elapsed().as_secs_f64(), feedback_up_to)
    }

    /// Search `restart` of `structure` (0 is the first), with the reserves of [`RESERVE_STEPS`]
    /// while the prefilter does not fit, its population started from the values `starts`. The
    /// design, if it costs less than `ceiling`, or `None` with the structure's closest candidate
    /// updated; its searches stop after `share` evaluations, and it tries the first `reserves`
    /// reserves of [`RESERVE_STEPS`] at most.
    fn attempt(
        &mut self,
        structure: &'static Structure,
        restart: usize,
        starts: Vec<Vec<f64>>,
        ceiling: f64,
        share: usize,
        reserves: usize,
    ) -> Result<Option<Outcome>, QftDesignError> {
        let until = self.work.used + share;
        let index = LIBRARY.iter().position(|s| std::ptr::eq(s, structure)).unwrap_or(LIBRARY.len());
        let seed = restart_seed(self.o.seed, index, restart);
        self.tried(structure).searches += 1;
        for (i, factor) in RESERVE_STEPS.into_iter().enumerate().take(reserves) {
            let reserve = self.o.reserve * factor;
            let (setup, point_bounds, specs, o) = (&self.setup, &self.point_bounds, self.specs, self.o);
            let time = &mut self.time;
            let bounds = self.reserve_bounds[i].get_or_insert_with(|| {
                let clock = Instant::now();
                let b = design_frequency_bounds(setup, point_bounds, specs, o, reserve);
                time.bounds += clock.elapsed().as_secs_f64();
                b
            });
            let met_within = self.polishing.then_some(POLISH_MET_WITHIN);
            let attempt = Attempt { structure, reserve, seed, starts: &starts, ceiling, until, met_within };
            // The bounds a dense check adds stay: they hold for every controller, so the searches
            // after it see them at once.
            let result = match bounds {
                Ok(bounds) => {
                    design_with_reserve(setup, bounds, specs, o, &attempt, &mut self.work, time, &mut self.generations)
                }
                Err(Failure::Shaping(c)) => Err(Failure::Shaping(Closest { structure: structure.name, ..c.clone() })),
                Err(e) => Err(e.clone()),
            };
            match result {
                Ok(outcome) => {
                    let t = self.tried(structure);
                    t.cost = Some(t.cost.map_or(outcome.cost, |c| c.min(outcome.cost)));
                    return Ok(Some(outcome));
                }
                Err(Failure::Error(e)) => return Err(e),
                Err(Failure::Shaping(c)) => {
                    let t = self.tried(structure);
                    if t.closest.as_ref().is_none_or(|b| c.violation_db < b.violation_db) {
                        t.closest = Some(c);
                    }
                    return Ok(None);
                }
                Err(Failure::Prefilter(e)) => self.prefilter_error = Some(e),
                Err(Failure::NotCheaper) => return Ok(None),
            }
            if self.work.spent() {
                break;
            }
        }
        Ok(None)
    }
}

/// The number of [`RESERVE_STEPS`] up to and including the reserve `reserve` (of a design).
fn reserve_steps_to(reserve: f64, o: &Options) -> usize {
    RESERVE_STEPS.iter().position(|&f| o.reserve * f >= reserve).map_or(RESERVE_STEPS.len(), |i| i + 1)
}

/// One attempt of [`design`]: a structure, a prefilter reserve, the seed and the values its
/// search starts from.
struct Attempt<'s> {
    structure: &'static Structure,
    reserve: f64,
    seed: u64,
    starts: &'s [Vec<f64>],
    /// A cost the design must come below; a loop shaped at or above it ends the attempt
    /// ([`Failure::NotCheaper`]) before its dense check.
    ceiling: f64,
    /// The evaluation count ([`Work::used`]) the attempt must stop at.
    until: usize,
    /// [`Settings::met_within`] of its searches.
    met_within: Option<usize>,
}

/// How an attempt fails: no loop shaped (the next structure may succeed), with the closest
/// candidate; a loop shaped whose prefilter does not fit (a larger reserve may leave a wider
/// band); or an error that ends the design.
#[derive(Debug, Clone)]
enum Failure {
    Shaping(Closest),
    Prefilter(QftDesignError),
    Error(QftDesignError),
    /// The loop shaped costs no less than the attempt's ceiling: it cannot improve on the design
    /// in hand (bounds the dense check adds only raise the cost).
    NotCheaper,
}

impl From<QftDesignError> for Failure {
    fn from(e: QftDesignError) -> Failure {
        Failure::Error(e)
    }
}

/// The candidate of a failed attempt that came closest: the bound it misses most, where, and by
/// how much (dB).
#[derive(Debug, Clone)]
struct Closest {
    structure: &'static str,
    /// Its variable values, to start the next structure's search from ([`Structure::extend`])
    /// and its own restarts; empty where no search ran.
    values: Vec<f64>,
    frequency: f64,
    bound: BoundKind,
    violation_db: f64,
}

/// The bounds of the single-plant specs (stability and any weighted spec) at the design and guard
/// frequencies: the same for every prefilter reserve, so computed once.
struct PointBounds {
    design: Vec<Vec<Bound>>,
    guard: Vec<Bound>,
}

impl PointBounds {
    fn new(setup: &Setup, specs: &Specs, o: &Options) -> Result<PointBounds, QftDesignError> {
        let of = |templates: &[Template]| -> Result<Vec<Vec<Bound>>, QftDesignError> {
            templates
                .iter()
                .map(|t| {
                    o.unless_cancelled()?;
                    bounds_for(t, &point_specs(specs, t.w, M_MARGIN), o)
                })
                .collect()
        };
        // The design frequencies first: an empty bound there is named before any at a guard frequency.
        let design = of(&setup.design_templates)?;
        Ok(PointBounds { design, guard: of(&setup.guard_templates)?.into_iter().flatten().collect() })
    }
}

/// Fails with [`QftDesignError::SpecInfeasible`] when no loop value at any phase meets the
/// single-plant specs at `t`'s frequency together with the tracking bound there, given the whole
/// allowed spread (no prefilter reserve) and `M` itself (no [`M_MARGIN`]), so that the verdict
/// holds for every controller. Called only where the design's tighter bounds already leave no
/// overlap, so a design pays for the extra bounds only then.
fn check_spec_feasible(t: &Template, specs: &Specs, o: &Options) -> Result<(), QftDesignError> {
    let mut list = vec![PointSpec::Tracking { allowed_db: specs.allowed_db_at(t.w) }];
    list.extend(point_specs(specs, t.w, 0.0));
    let together = bounds_for(t, &list, o)?;
    if jointly_satisfiable(&together) {
        return Ok(());
    }
    Err(QftDesignError::SpecInfeasible { frequency: t.w, bounds: together.iter().map(|b| b.kind).collect() })
}

/// What every attempt of [`design`] shares, whatever its reserve: the plant grid, the dense grid,
/// and the templates at the design and guard frequencies.
struct Setup {
    plants: Vec<Plant>,
    nominal: Plant,
    dense: Vec<f64>,
    design_templates: Vec<Template>,
    guard_templates: Vec<Template>,
}

impl Setup {
    fn new(uncertainty: &UncertaintyBox, specs: &Specs, o: &Options) -> Result<Setup, QftDesignError> {
        let plants = grid(uncertainty, &Param::ALL, o.points).expect("checked points");
        let nominal = uncertainty.nominal();
        let freqs = &specs.frequencies;
        let dense = dense_grid(o.dense);
        let top = dense[dense.len() - 1];
        let guards: Vec<f64> = logspace(freqs[0], top, GUARD_FREQUENCIES)
            .into_iter()
            .filter(|w| !freqs.iter().any(|f| (f / w - 1.0).abs() < 1e-9))
            .collect();
        let at = |ws: &[f64]| -> Result<Vec<Template>, QftDesignError> {
            ws.par_iter()
                .map(|&w| {
                    o.unless_cancelled()?;
                    Ok(Template::new(&plants, &nominal, w))
                })
                .collect()
        };
        let (design_templates, guard_templates) = (at(freqs)?, at(&guards)?);
        Ok(Setup { plants, nominal, dense, design_templates, guard_templates })
    }

    /// [`Specs::feedback_up_to`] over the design and guard templates.
    fn feedback_up_to(&self, specs: &Specs) -> Option<f64> {
        specs.feedback_up_to(self.design_templates.iter().chain(&self.guard_templates))
    }
}

/// The frequency range of the search variables: from the lowest design frequency to ten times
/// the highest.
pub fn search_range(specs: &Specs) -> (f64, f64) {
    let f = &specs.frequencies;
    (f[0], 10.0 * f[f.len() - 1])
}

/// The cost of the controller `k` designed for `specs` on the nominal plant `nominal`: its cost
/// of feedback ([`crate::qft::structures::cost_of_feedback`] over the search's frequency range),
/// V/N for the force loop.
pub fn cost(k: &Tf, nominal: &Plant, specs: &Specs) -> f64 {
    crate::qft::structures::cost_of_feedback(k, &nominal.tf(), search_range(specs))
}

/// The cost of the paper's K on the paper's nominal plant, measured as a design's is: 3.113e-3 V/N.
pub fn paper_cost(specs: &Specs) -> f64 {
    cost(&Design::paper().controller, &UncertaintyBox::paper().nominal(), specs)
}

/// The bounds of reserve `reserve` at the design frequencies (tracking with `1 - reserve` of the
/// allowed spread, and the single-plant ones) and at the guard frequencies.
fn design_frequency_bounds(
    setup: &Setup,
    point_bounds: &PointBounds,
    specs: &Specs,
    o: &Options,
    reserve: f64,
) -> Result<Vec<Bound>, Failure> {
    let mut bounds = Vec::new();
    for (t, point) in setup.design_templates.iter().zip(&point_bounds.design) {
        o.unless_cancelled()?;
        let mut here = tracking_bound(t, specs, o, reserve)?;
        here.extend(point.iter().cloned());
        if !jointly_satisfiable(&here) {
            check_spec_feasible(t, specs, o)?;
        }
        bounds.extend(here);
    }
    // Tracking holds between the design frequencies too (the dense check asks it): the guard
    // frequencies in their range carry a tracking bound, so that the search sees it at once
    // rather than one correction at a time.
    for t in setup.guard_templates.iter().filter(|t| t.w < specs.frequencies[specs.frequencies.len() - 1]) {
        o.unless_cancelled()?;
        bounds.extend(tracking_bound(t, specs, o, reserve)?);
    }
    bounds.extend(point_bounds.guard.iter().cloned());
    Ok(bounds)
}

/// The tracking bound at `t`'s frequency with `1 - reserve` of the allowed spread. Where it is
/// empty, the attempt fails; where it is empty with the whole allowed spread too, no controller
/// of any structure meets it and the design ends.
fn tracking_bound(t: &Template, specs: &Specs, o: &Options, reserve: f64) -> Result<Vec<Bound>, Failure> {
    let tracking = PointSpec::Tracking { allowed_db: (1.0 - reserve) * specs.allowed_db_at(t.w) };
    match bounds_for(t, &[tracking], o) {
        Err(e @ QftDesignError::EmptyBound { .. })
            if bounds_for(t, &[PointSpec::Tracking { allowed_db: specs.allowed_db_at(t.w) }], o).is_err() =>
        {
            Err(Failure::Error(e))
        }
        Err(QftDesignError::EmptyBound { frequency, bound }) => {
            let c = Closest { structure: "", values: Vec::new(), frequency, bound, violation_db: f64::INFINITY };
            Err(Failure::Shaping(c))
        }
        other => Ok(other?),
    }
}

/// [`design`] with one structure and one reserve from the bounds of that reserve (extended with
/// those its dense check adds), adding the time of each stage to `time`, the evaluations to
/// `work` and the generations to `generations`.
#[allow(clippy::too_many_arguments)]
fn design_with_reserve(
    setup: &Setup,
    bounds: &mut Vec<Bound>,
    specs: &Specs,
    o: &Options,
    attempt: &Attempt,
    work: &mut Work,
    time: &mut Timings,
    generations: &mut usize,
) -> Result<Outcome, Failure> {
    let Setup { plants, nominal, dense, .. } = setup;
    let Attempt { structure, reserve, seed, starts, ceiling, until, met_within } = *attempt;
    let o = &Options { reserve, ..o.clone() };
    let shaping_failure = |values, frequency, bound, violation_db| {
        Failure::Shaping(Closest { structure: structure.name, values, frequency, bound, violation_db })
    };
    let freqs = &specs.frequencies;
    let range = search_range(specs);
    let mut settings = Settings::for_dimension(structure.dimension(), seed, 0, Some(work.deadline));
    settings.cancel = work.cancel.clone();
    settings.met_within = met_within;
    let mut population: Vec<Vec<f64>> =
        starts.iter().chain([&structure.start(range)]).map(|x| structure.unit(x, range)).collect();
    let tracking_grid = logspace(freqs[0], freqs[freqs.len() - 1], DENSE_TRACKING);
    let unity = Tf::gain(1.0);
    let mut corrections = Vec::new();
    let mut witnesses: Vec<usize> = Vec::new();
    let (found, controller, gain, cost, first, dense_tracking) = loop {
        let clock = Instant::now();
        let problem =
            witnesses.iter().fold(Problem::new(structure, bounds, nominal, range), |p, &w| p.with_witness(&plants[w]));
        settings.evaluations = until.min(work.limit).saturating_sub(work.used);
        let found: Searched = search::search(&problem, &population, &settings);
        *generations += found.generations;
        work.used += found.evaluations;
        work.timed_out |= found.stopped == Some(Stop::TimeLimit);
        // The search resumes from the better half of its population; the other half is drawn
        // again from the seed (the first round's random points, scored against the new bounds),
        // so that it can leave the region the added bounds have just closed.
        population = found.population[..found.population.len().div_ceil(2)].to_vec();
        time.shaping += clock.elapsed().as_secs_f64();
        let (gain, cost) = match found.score {
            Score::Met { cost, .. } if cost >= ceiling => return Err(Failure::NotCheaper),
            Score::Met { gain, cost } => (gain, cost),
            Score::Violated { db, bound } => {
                let (w, kind) = problem.blame(&found.best, bound);
                return Err(shaping_failure(structure.values(&found.best, range), w, kind, db));
            }
        };
        let controller = problem.controller(&found.best, gain);
        let clock = Instant::now();
        let full = analyze(plants, nominal, &with_frequencies(&controller, &unity, specs, freqs), dense);
        // The tracking sweep only once the loop is robustly stable: a stability correction
        // reshapes the loop anyway.
        let tracking = (full.m_bound_met && full.unstable_plants == 0).then(|| {
            let k = with_frequencies(&controller, &unity, specs, &tracking_grid);
            analyze(plants, nominal, &k, &dense[..2])
        });
        time.verify += clock.elapsed().as_secs_f64();
        let Some((w, kind, excess_db)) = dense_violation(&full, tracking.as_ref(), specs, o.reserve) else {
            break (found, controller, gain, cost, full, tracking.expect("computed when the loop is stable"));
        };
        if corrections.len() + witnesses.len() >= o.max_corrections {
            return Err(shaping_failure(structure.values(&found.best, range), w, kind, excess_db));
        }
        // An unstable plant the bounds did not see joins the stability witnesses (see
        // `search`); the nominal is one already, so its instability is a frequency's to correct.
        if full.unstable_plants > 0 {
            let clock = Instant::now();
            let unstable = plants.par_iter().position_first(|p| !p.tf().feedback_is_stable(&controller));
            time.verify += clock.elapsed().as_secs_f64();
            if let Some(i) = unstable.filter(|&i| plants[i] != *nominal && !witnesses.contains(&i)) {
                witnesses.push(i);
                continue;
            }
        }
        let clock = Instant::now();
        let t = Template::new(plants, nominal, w);
        time.templates += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let list = match kind {
            BoundKind::Tracking => vec![PointSpec::Tracking { allowed_db: (1.0 - o.reserve) * specs.allowed_db_at(w) }],
            _ => point_specs(specs, w, M_MARGIN),
        };
        bounds.extend(bounds_for(&t, &list, o)?);
        time.bounds += clock.elapsed().as_secs_f64();
        corrections.push((w, kind));
    };

    let clock = Instant::now();
    // A loop whose closed-loop gains leave the prefilter no fit fails this attempt alone: a
    // larger reserve may leave a wider band.
    let fit = fit_bands(&first, &dense_tracking, o.prefilter_order);
    time.prefilter += clock.elapsed().as_secs_f64();
    let fit = fit.map_err(|e| {
        if matches!(e, QftDesignError::PrefilterInfeasible { .. }) { Failure::Prefilter(e) } else { e.into() }
    })?;

    let clock = Instant::now();
    let result = Design { controller, prefilter: fit.prefilter.clone(), specs: specs.clone() };
    let analysis = analyze(plants, nominal, &result, dense);
    time.verify += clock.elapsed().as_secs_f64();
    // On the dense tracking grid, |F T| of every plant is |F| times its |T|, whose extremes the
    // last sweep of the correction loop measured with this same K.
    let d = &dense_tracking;
    let band_excess = |i: usize| {
        let f = result.prefilter.mag_db(d.frequencies[i]);
        (d.cl_max_db[i] + f - d.upper_db[i]).max(d.lower_db[i] - d.cl_min_db[i] - f)
    };
    let (dense_band_frequency, dense_band_excess_db) = (0..d.frequencies.len())
        .map(|i| (d.frequencies[i], band_excess(i)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a dense tracking grid");
    // The checks the loop passed already (stability, spread) pass again; what can fail is |F T|
    // at a band's edge, where a larger reserve leaves a wider band.
    verified(&analysis, specs, dense_band_frequency, dense_band_excess_db).map_err(Failure::Prefilter)?;
    Ok(Outcome {
        design: result,
        structure,
        // The run's own account (structures tried, work, timings) is filled in by `Run::polish`.
        tried: Vec::new(),
        values: structure.values(&found.best, range),
        gain,
        cost,
        generations: 0,
        evaluations: 0,
        budget: 0,
        reference_cost: 0.0,
        feedback_up_to: None,
        corrections,
        witnesses: witnesses.iter().map(|&i| plants[i]).collect(),
        prefilter_order: fit.order,
        analysis,
        dense_band_excess_db,
        dense_band_frequency,
        reserve: o.reserve,
        timings: Timings::default(),
        plants: plants.len(),
    })
}

/// The prefilter for the closed-loop extremes `at_design` (an analysis at the design
/// frequencies) and `dense` (on the dense tracking grid): each band narrowed by 5 %, fitted with
/// `order` (raised up to `order + 3`).
fn fit_bands(at_design: &Analysis, dense: &Analysis, order: usize) -> Result<prefilter::Fit, QftDesignError> {
    let bands = |a: &Analysis| -> Vec<Band> {
        (0..a.frequencies.len())
            .map(|i| {
                Band::new(a.frequencies[i], a.upper_db[i], a.lower_db[i], a.cl_max_db[i], a.cl_min_db[i]).shrunk(0.05)
            })
            .collect()
    };
    let freqs = &at_design.frequencies;
    // Dense bands other than at the design frequencies themselves.
    let dense_bands: Vec<Band> =
        bands(dense).into_iter().filter(|b| !freqs.iter().any(|f| (f / b.w - 1.0).abs() < 1e-9)).collect();
    prefilter::fit(&bands(at_design), &dense_bands, order, order + 3)
}

/// The engine's prefilter step alone, for a controller `k` shaped elsewhere (by hand, in
/// `qft serve`): the closed-loop extremes of `plants` with `k` at the design frequencies and on
/// the dense tracking grid, and the prefilter of `order` (raised up to `order + 3`) that keeps
/// every `|F T|` inside the tracking bounds there.
pub fn fit_prefilter(
    plants: &[Plant],
    nominal: &Plant,
    k: &Tf,
    specs: &Specs,
    order: usize,
) -> Result<prefilter::Fit, QftDesignError> {
    let freqs = &specs.frequencies;
    let sweep = |w: &[f64]| analyze(plants, nominal, &with_frequencies(k, &Tf::gain(1.0), specs, w), &dense_grid(2));
    let tracking_grid = logspace(freqs[0], freqs[freqs.len() - 1], DENSE_TRACKING);
    fit_bands(&sweep(freqs), &sweep(&tracking_grid), order)
}

/// Fails with [`QftDesignError::Verification`] unless the analysis meets every spec and `|F T|`
/// stays within the bounds on the dense grid too.
fn verified(a: &Analysis, specs: &Specs, dense_w: f64, dense_excess: f64) -> Result<(), QftDesignError> {
    let fail = |frequency, bound, value, limit| Err(QftDesignError::Verification { frequency, bound, value, limit });
    if !a.m_bound_met || a.unstable_plants > 0 {
        return fail(a.worst_m_frequency, BoundKind::Stability, a.worst_m, specs.m);
    }
    if let Some(r) = a.weighted.iter().find(|r| !r.met) {
        return fail(r.frequency, r.kind.bound_kind(), r.worst, r.limit_at_worst);
    }
    for i in 0..a.frequencies.len() {
        if a.spread_db[i] > a.allowed_db[i] {
            return fail(a.frequencies[i], BoundKind::Tracking, a.spread_db[i], a.allowed_db[i]);
        }
        if a.pf_max_db[i] > a.upper_db[i] {
            return fail(a.frequencies[i], BoundKind::Tracking, a.pf_max_db[i], a.upper_db[i]);
        }
        if a.pf_min_db[i] < a.lower_db[i] {
            return fail(a.frequencies[i], BoundKind::Tracking, a.pf_min_db[i], a.lower_db[i]);
        }
    }
    if dense_excess > 0.0 {
        return fail(dense_w, BoundKind::Tracking, dense_excess, 0.0);
    }
    Ok(())
}

/// The paper's own loop-shaping step: `structure` shaped once against the paper's bound set at
/// the design frequencies alone, no dense check, no correction: the robust tracking bounds (with
/// the whole allowed spread) and the U-contour (the M-circle stretched by the model's
/// high-frequency spread, [`crate::qft::bounds::u_contour`]) at every design frequency. With
/// [`PaperStructure::PAPER`] this is what the paper optimised to `k = (0.004, 0.002, 4.9778e-5)`.
pub fn shape_at_design_frequencies(
    uncertainty: &UncertaintyBox,
    specs: &Specs,
    structure: PaperStructure,
    o: &Options,
) -> Result<Shaped, QftDesignError> {
    check_options(specs, o)?;
    let plants = grid(uncertainty, &Param::ALL, o.points).expect("checked points");
    let nominal = uncertainty.nominal();
    let u =
        crate::qft::bounds::u_contour(specs.m, crate::qft::templates::high_frequency_spread(uncertainty), o.phase_step);
    let mut bounds = Vec::new();
    for t in Template::at(&plants, &nominal, &specs.frequencies) {
        bounds.extend(bounds_for(&t, &[PointSpec::Tracking { allowed_db: specs.allowed_db_at(t.w) }], o)?);
        bounds.push(Bound { w: t.w, ..u.clone() });
    }
    let pair = o.pair.unwrap_or_else(|| default_pair(&specs.frequencies));
    shaping::shape(structure, &nominal, &bounds, pair, o.phase_step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prefilter_step_alone_fits_the_engines_own_prefilter_for_its_controller() {
        let u = UncertaintyBox::paper();
        let o = design(&u, &Specs::paper(), &Options::default()).unwrap();
        let plants = grid(&u, &Param::ALL, 3).unwrap();
        let fit = fit_prefilter(&plants, &u.nominal(), &o.design.controller, &o.design.specs, 3).unwrap();
        assert_eq!(fit.prefilter, o.design.prefilter);
        // The paper's K spends all but 3e-7 dB of the allowed spread at 0.01 rad/s, and a
        // prefilter still fits the band left: |F T| of every plant within the bounds, where the
        // paper's own F leaves them (tests/python/test_numpy_reference.py).
        let paper = Design::paper();
        let fit = fit_prefilter(&plants, &u.nominal(), &paper.controller, &paper.specs, 3).unwrap();
        let with_fit = Design { prefilter: fit.prefilter, ..paper.clone() };
        assert!(analyze(&plants, &u.nominal(), &with_fit, &dense_grid(2)).within_bounds);
        assert!(!analyze(&plants, &u.nominal(), &paper, &dense_grid(2)).within_bounds);
    }

    #[test]
    fn the_phase_pair_is_taken_at_1_and_50_rad_s_for_the_paper() {
        assert_eq!(default_pair(&crate::qft::specs::PAPER_FREQUENCIES), (1.0, 50.0));
        // Two distinct frequencies even when both targets are nearest the same one.
        assert_eq!(default_pair(&[0.01, 0.02]), (0.02, 0.01));
    }

    #[test]
    fn the_tracking_spec_asks_for_feedback_up_to_where_the_plant_spread_fits_its_tolerance() {
        // The numpy reference on the same grid and frequencies (tests/python/numpy_analysis.py:
        // the gain spread of the 3^10 plants against |Bu| - |Bl|) puts the last excess at the
        // guard frequency 18.937 rad/s (0.157 dB), none from the next one (20.861) to 100 rad/s.
        let specs = Specs::paper();
        let setup = Setup::new(&UncertaintyBox::paper(), &specs, &Options::default()).unwrap();
        let w = setup.feedback_up_to(&specs).unwrap();
        assert!((w - crate::qft::specs::PAPER_FEEDBACK_UP_TO).abs() < 1e-3, "{w}");
        let spread = |t: &Template| t.extents().1.1 - t.extents().1.0;
        let templates = || setup.design_templates.iter().chain(&setup.guard_templates);
        assert!(templates().filter(|t| t.w > w && t.w <= 100.0).all(|t| spread(t) <= specs.allowed_db_at(t.w)));
        // Tracking is asked up to the top design frequency only: with the design frequencies up
        // to 10 rad/s (where the plant spreads 14.9 dB against 7.9 allowed), 10 rad/s.
        let to_10 = Specs { frequencies: specs.frequencies[..7].to_vec(), ..specs.clone() };
        assert_eq!(setup.feedback_up_to(&to_10), Some(10.0));
        // A tolerance of 40 dB everywhere holds every plant: no feedback is asked for.
        let upper = Tf { num: specs.lower.num.scale(100.0), den: specs.lower.den.clone() };
        assert_eq!(setup.feedback_up_to(&Specs { upper, ..specs.clone() }), None);
    }

    #[test]
    fn a_spec_no_controller_meets_is_reported_as_such_not_as_a_shaping_failure() {
        // M = 0.9 asks |L/(1+L)| <= 0.9 of every plant, so |L| below about 19 dB, while the
        // tracking spread allowed at 0.01 rad/s (0.04 dB) needs a far larger loop gain there.
        let specs = Specs { m: 0.9, ..Specs::paper() };
        let err = design(&UncertaintyBox::paper(), &specs, &Options::default()).expect_err("no design");
        match &err {
            QftDesignError::SpecInfeasible { frequency, bounds } => {
                assert_eq!(*frequency, 0.01);
                assert_eq!(bounds, &[BoundKind::Tracking, BoundKind::Stability]);
            }
            other => panic!("{other}"),
        }
        assert!(err.to_string().contains("no controller of any structure"), "{err}");
        // M = 1.0 can be met at every design frequency (a loop with phase lead near 0.01 rad/s
        // keeps Re L > -1/2): what fails is the structure, and the advice says so.
        let specs = Specs { m: 1.0, ..Specs::paper() };
        // Restarts fill the budget (20000 evaluations here) before the search gives up.
        let pdd2 = Options {
            structure: Choice::One(Structure::by_name("pdd2").unwrap()),
            budget: 20_000,
            ..Options::default()
        };
        let err = design(&UncertaintyBox::paper(), &specs, &pdd2).expect_err("no PDD2 design");
        match &err {
            QftDesignError::NotFound { structures, evaluations, stopped, .. } => {
                assert_eq!(structures, &["pdd2"]);
                assert_eq!(*stopped, Some(Stop::Budget), "{err}");
                assert!(*evaluations > 20_000 - MIN_SEARCH, "{err}");
            }
            other => panic!("{other}"),
        }
        assert!(
            err.to_string().contains("whole budget was spent: give a larger --budget or a richer structure"),
            "{err}"
        );
        assert!(!err.to_string().contains("loosen"), "{err}");
    }

    #[test]
    fn restarts_give_the_same_outcome_on_any_thread_count() {
        // No PDD2 meets M = 1.0: the restarts fill the budget, each from its own seed, and the
        // closest candidate they end with is the same on one thread and on three.
        let specs = Specs { m: 1.0, ..Specs::paper() };
        let o = Options {
            structure: Choice::One(Structure::by_name("pdd2").unwrap()),
            budget: 12_000,
            ..Options::default()
        };
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            match pool.install(|| design(&UncertaintyBox::paper(), &specs, &o)) {
                Err(QftDesignError::NotFound {
                    seconds: _,
                    structures,
                    best,
                    frequency,
                    bound,
                    violation_db,
                    evaluations,
                    budget,
                    stopped,
                    feedback_up_to,
                }) => (structures, best, frequency, bound, violation_db, evaluations, budget, stopped, feedback_up_to),
                other => panic!("{other:?}"),
            }
        };
        let one = on(1);
        assert!(one.5 >= 12_000 - MIN_SEARCH, "the restarts spent the budget: {one:?}");
        assert_eq!(one, on(3));
        assert_ne!(restart_seed(0, 1, 1), restart_seed(0, 1, 2));
        assert_eq!(restart_seed(7, 3, 0), 7);
    }

    #[test]
    fn a_zero_allowed_spread_is_reported_at_the_first_design_frequency_not_as_a_search_failure() {
        // Bu = Bl: the plants' spread of |T| would have to vanish, which no loop gain gives.
        let paper = Specs::paper();
        let specs = Specs { lower: paper.upper.clone(), ..paper };
        let err = design(&UncertaintyBox::paper(), &specs, &Options::default()).expect_err("no design");
        assert_eq!(err, QftDesignError::EmptyBound { frequency: 0.01, bound: BoundKind::Tracking }, "{err}");
        assert!(err.to_string().contains("widen it"), "{err}");
    }

    #[test]
    fn a_design_cancelled_before_it_starts_stops_in_the_setup() {
        let o = Options { cancel: Some(Arc::new(AtomicBool::new(true))), ..Options::default() };
        let err = design(&UncertaintyBox::paper(), &Specs::paper(), &o).expect_err("cancelled");
        assert_eq!(err, QftDesignError::Cancelled);
    }

    #[test]
    fn a_box_of_zero_width_one_plant_gets_a_verified_design() {
        // Every range shrunk to its nominal: the grid is 3^10 copies of one plant, the templates
        // are points, and the engine still designs (the prefilter does the tracking).
        let paper = UncertaintyBox::paper();
        let text: String = paper
            .to_toml()
            .lines()
            .scan(String::new(), |nominal, line| {
                if let Some(v) = line.strip_prefix("nominal = ") {
                    *nominal = v.to_string();
                }
                Some(match line.split_once(" = ") {
                    Some((key @ ("min" | "max"), _)) => format!("{key} = {nominal}\n"),
                    _ => format!("{line}\n"),
                })
            })
            .collect();
        let point = UncertaintyBox::from_toml_str(&text).unwrap();
        assert_eq!(point.range(Param::Ksp).min, point.range(Param::Ksp).max);
        let o = design(&point, &Specs::paper(), &Options::default()).expect("a design for one plant");
        assert!(o.analysis.tracking_met && o.analysis.within_bounds && o.analysis.m_bound_met);
        assert_eq!(o.analysis.unstable_plants, 0);
    }

    #[test]
    fn bad_options_are_refused_before_any_work() {
        let (a, s) = (UncertaintyBox::paper(), Specs::paper());
        for (o, field) in [
            (Options { points: 0, ..Options::default() }, "points"),
            (Options { phase_step: 7.0, ..Options::default() }, "phase_step"),
            (Options { reserve: 1.0, ..Options::default() }, "reserve"),
            (Options { prefilter_order: 0, ..Options::default() }, "prefilter_order"),
        ] {
            let err = design(&a, &s, &o).unwrap_err();
            assert!(matches!(&err, QftDesignError::BadOption { field: f, .. } if f == field), "{err}");
        }
    }
}
