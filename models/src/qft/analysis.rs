//! Robust analysis of a design over a plant set: tracking spread and bounds at the design
//! frequencies, the worst `|L/(1+L)|` on a dense grid, closed-loop stability of every plant,
//! nominal crossover and bandwidth, and each weighted spec of the design
//! ([`crate::qft::specs::Weighted`]) on the dense frequencies of its range.
//!
//! `L = G K` is the loop, `T = L/(1+L)` the closed loop without prefilter, `F T` with it.
//! The plant sweep runs on all cores (rayon); each plant is evaluated from its parameters in
//! closed form ([`Plant::freqresp`]) against a precomputed `K(jw)`, and `|T|^2` is
//! compared without square roots or logarithms, which keeps the full 59049 x 2000 sweep fast.

use std::sync::atomic::{AtomicBool, Ordering};

use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

use crate::lti::tf::{Tf, db};
use crate::plant::Plant;
use crate::qft::design::Design;
use crate::qft::specs::{Weighted, WeightedSpec};

pub use crate::qft::specs::dense_grid;

/// What `qft analyze` reports. Per-frequency lists follow `frequencies`; gains are in dB.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    pub plants: usize,
    pub frequencies: Vec<f64>,
    /// Max over plants of `|T|` dB, no prefilter.
    pub cl_max_db: Vec<f64>,
    pub cl_min_db: Vec<f64>,
    pub spread_db: Vec<f64>,
    /// `|Bu| dB - |Bl| dB`.
    pub allowed_db: Vec<f64>,
    /// Spread within the allowed band at every design frequency.
    pub tracking_met: bool,
    /// Max over plants of `|F T|` dB.
    pub pf_max_db: Vec<f64>,
    pub pf_min_db: Vec<f64>,
    pub upper_db: Vec<f64>,
    pub lower_db: Vec<f64>,
    /// Every plant's `|F T|` between `|Bl|` and `|Bu|` at the design frequencies.
    pub within_bounds: bool,
    /// Max over plants and dense frequencies of `|T|` (absolute, not dB).
    pub worst_m: f64,
    pub worst_m_frequency: f64,
    /// The bound `worst_m` is checked against.
    pub m_bound: f64,
    pub m_bound_met: bool,
    /// Plants whose closed loop has a pole with real part >= 0.
    pub unstable_plants: usize,
    /// Number of dense frequencies.
    pub dense: usize,
    /// Nominal loop `|G0 K| = 1`, rad/s (the first crossing).
    pub crossover_rad_s: Option<f64>,
    /// Nominal closed loop `|T0|` = -3 dB, rad/s (the first crossing).
    pub bandwidth_rad_s: Option<f64>,
    /// Each weighted spec of the design, in the order of its specs; in JSON each under its key
    /// (`sensitivity`, ...).
    #[serde(serialize_with = "by_key")]
    #[serde(flatten)]
    pub weighted: Vec<WeightedResult>,
}

/// How the plant set does against one weighted spec, on its frequencies
/// ([`WeightedSpec::frequencies`]: the dense ones and the design ones in its range, and its ends).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeightedResult {
    #[serde(skip)]
    pub kind: Weighted,
    /// The worst value: `max_p |X_p|` at the frequency where it is largest relative to the
    /// weight (absolute, not dB).
    pub worst: f64,
    /// Where, rad/s.
    pub frequency: f64,
    /// `|W|` there.
    pub limit_at_worst: f64,
    /// `max_p |X_p| <= |W|` at every frequency of the range.
    pub met: bool,
    pub from: f64,
    pub to: f64,
    /// The frequencies checked, and at each `max_p |X_p|` and `|W|`: the curves of the report's
    /// plot.
    pub frequencies: Vec<f64>,
    pub max: Vec<f64>,
    pub limit: Vec<f64>,
}

/// The weighted results as a map from each kind's key, for `#[serde(flatten)]`.
fn by_key<S: serde::Serializer>(results: &[WeightedResult], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut map = s.serialize_map(Some(results.len()))?;
    for r in results {
        map.serialize_entry(r.kind.key(), r)?;
    }
    map.end()
}

/// Extremes over a chunk of plants, merged across threads.
#[derive(Debug, Clone)]
struct Extremes {
    cl_max: Vec<f64>,
    cl_min: Vec<f64>,
    pf_max: Vec<f64>,
    pf_min: Vec<f64>,
    worst_t2: f64,
    worst_index: usize,
    unstable: usize,
}

impl Extremes {
    fn new(n: usize) -> Extremes {
        Extremes {
            cl_max: vec![f64::NEG_INFINITY; n],
            cl_min: vec![f64::INFINITY; n],
            pf_max: vec![f64::NEG_INFINITY; n],
            pf_min: vec![f64::INFINITY; n],
            worst_t2: f64::NEG_INFINITY,
            worst_index: 0,
            unstable: 0,
        }
    }

    fn merge(mut self, o: Extremes) -> Extremes {
        for i in 0..self.cl_max.len() {
            self.cl_max[i] = self.cl_max[i].max(o.cl_max[i]);
            self.cl_min[i] = self.cl_min[i].min(o.cl_min[i]);
            self.pf_max[i] = self.pf_max[i].max(o.pf_max[i]);
            self.pf_min[i] = self.pf_min[i].min(o.pf_min[i]);
        }
        if o.worst_t2 > self.worst_t2 || (o.worst_t2 == self.worst_t2 && o.worst_index < self.worst_index) {
            self.worst_t2 = o.worst_t2;
            self.worst_index = o.worst_index;
        }
        self.unstable += o.unstable;
        self
    }
}

/// The dense grid in the layout the inner loop wants: frequencies, `K(jw)` and `1/|K(jw)|^2` as
/// separate arrays.
struct DenseLoop {
    w: Vec<f64>,
    k_re: Vec<f64>,
    k_im: Vec<f64>,
    inv_k2: Vec<f64>,
}

impl DenseLoop {
    fn new(controller: &Tf, dense: &[f64]) -> DenseLoop {
        let k: Vec<Complex64> = dense.iter().map(|&w| controller.freqresp(w)).collect();
        DenseLoop {
            w: dense.to_vec(),
            k_re: k.iter().map(|k| k.re).collect(),
            k_im: k.iter().map(|k| k.im).collect(),
            inv_k2: k.iter().map(|k| 1.0 / k.norm_sqr()).collect(),
        }
    }
}

/// Analyses `design` over `plants`; `nominal` gives the crossover and bandwidth, `dense` the
/// frequencies of the stability check.
pub fn analyze(plants: &[Plant], nominal: &Plant, design: &Design, dense: &[f64]) -> Analysis {
    analyze_unless(plants, nominal, design, dense, &AtomicBool::new(false)).expect("nothing cancels it")
}

/// [`analyze`], given up (`None`) once `cancel` is set, which it checks before each chunk of
/// plants: how `qft serve` stops the work of a client that went away.
pub fn analyze_unless(
    plants: &[Plant],
    nominal: &Plant,
    design: &Design,
    dense: &[f64],
    cancel: &AtomicBool,
) -> Option<Analysis> {
    let specs = &design.specs;
    let freqs = &specs.frequencies;
    let k_design: Vec<Complex64> = freqs.iter().map(|&w| design.controller.freqresp(w)).collect();
    let f2: Vec<f64> = freqs.iter().map(|&w| design.prefilter.freqresp(w).norm_sqr()).collect();
    let dense_loop = DenseLoop::new(&design.controller, dense);

    let ext = plants
        .par_chunks(256)
        .map(|chunk| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let mut e = Extremes::new(freqs.len());
            for p in chunk {
                design_frequencies(p, freqs, &k_design, &f2, &mut e);
                if let (t2, Some(i)) = worst_closed_loop(p, &dense_loop, e.worst_t2) {
                    e.worst_t2 = t2;
                    e.worst_index = i;
                }
                e.unstable += usize::from(!p.tf().feedback_is_stable(&design.controller));
            }
            Some(e)
        })
        .try_reduce(|| Extremes::new(freqs.len()), |a, b| Some(a.merge(b)))?;

    let to_db = |v: &[f64]| v.iter().map(|&x| 10.0 * x.log10()).collect::<Vec<_>>();
    let (cl_max_db, cl_min_db) = (to_db(&ext.cl_max), to_db(&ext.cl_min));
    let (pf_max_db, pf_min_db) = (to_db(&ext.pf_max), to_db(&ext.pf_min));
    let spread_db: Vec<f64> = cl_max_db.iter().zip(&cl_min_db).map(|(a, b)| a - b).collect();
    let allowed_db = specs.allowed_db();
    let upper_db: Vec<f64> = freqs.iter().map(|&w| specs.upper.mag_db(w)).collect();
    let lower_db: Vec<f64> = freqs.iter().map(|&w| specs.lower.mag_db(w)).collect();
    let within_bounds = (0..freqs.len()).all(|i| pf_max_db[i] <= upper_db[i] && pf_min_db[i] >= lower_db[i]);
    let worst_m = ext.worst_t2.sqrt();
    let nominal_loop = nominal.tf().series(&design.controller);
    let weighted = specs
        .weighted
        .iter()
        .map(|spec| (!cancel.load(Ordering::Relaxed)).then(|| weighted(plants, design, spec, dense)))
        .collect::<Option<Vec<_>>>()?;
    Some(Analysis {
        plants: plants.len(),
        frequencies: freqs.clone(),
        tracking_met: spread_db.iter().zip(&allowed_db).all(|(s, a)| s <= a),
        cl_max_db,
        cl_min_db,
        spread_db,
        allowed_db,
        pf_max_db,
        pf_min_db,
        upper_db,
        lower_db,
        within_bounds,
        worst_m,
        worst_m_frequency: dense.get(ext.worst_index).copied().unwrap_or(f64::NAN),
        m_bound: specs.m,
        m_bound_met: worst_m <= specs.m,
        unstable_plants: ext.unstable,
        dense: dense.len(),
        crossover_rad_s: first_crossing(&nominal_loop, dense, 0.0),
        bandwidth_rad_s: first_crossing(&nominal_loop.feedback(&Tf::gain(1.0)), dense, -3.0),
        weighted,
    })
}

/// The plants' largest `|X|` against `spec` at its frequencies. With `G = g/den` and
/// `D = den + g K` at `jw`: `|S| = |den|/|D|`, `|G S| = g/|D|`, `|K S| = |K| |den|/|D|`.
fn weighted(plants: &[Plant], design: &Design, spec: &WeightedSpec, dense: &[f64]) -> WeightedResult {
    let w = spec.frequencies(dense, &design.specs.frequencies);
    let k: Vec<Complex64> = w.iter().map(|&w| design.controller.freqresp(w)).collect();
    let kind = spec.kind;
    let max2 = plants
        .par_chunks(256)
        .map(|chunk| {
            let mut max2 = vec![0.0f64; w.len()];
            for p in chunk {
                let kernel = DenseKernel::new(p);
                for i in 0..w.len() {
                    let den = kernel.den(w[i]);
                    let d2 = (den + kernel.g * k[i]).norm_sqr();
                    let x2 = match kind {
                        Weighted::Sensitivity => den.norm_sqr() / d2,
                        Weighted::InputDisturbance => kernel.g * kernel.g / d2,
                        Weighted::ControlEffort => k[i].norm_sqr() * den.norm_sqr() / d2,
                    };
                    max2[i] = max2[i].max(x2);
                }
            }
            max2
        })
        .reduce(|| vec![0.0; w.len()], |a, b| a.iter().zip(&b).map(|(x, y)| x.max(*y)).collect());
    let max: Vec<f64> = max2.iter().map(|x| x.sqrt()).collect();
    let limit: Vec<f64> = w.iter().map(|&w| spec.limit(w)).collect();
    let worst = (0..w.len()).max_by(|&a, &b| (max[a] / limit[a]).total_cmp(&(max[b] / limit[b])));
    let (worst, frequency, limit_at_worst) = match worst {
        Some(i) => (max[i], w[i], limit[i]),
        None => (0.0, f64::NAN, f64::NAN),
    };
    WeightedResult {
        kind,
        worst,
        frequency,
        limit_at_worst,
        met: max.iter().zip(&limit).all(|(x, l)| x <= l),
        from: spec.from,
        to: spec.to,
        frequencies: w,
        max,
        limit,
    }
}

/// `|T|^2` and `|F T|^2` of one plant at the design frequencies, folded into the extremes.
fn design_frequencies(p: &Plant, freqs: &[f64], k: &[Complex64], f2: &[f64], e: &mut Extremes) {
    for i in 0..freqs.len() {
        let l = p.freqresp(freqs[i]) * k[i];
        let t2 = l.norm_sqr() / (l + 1.0).norm_sqr();
        e.cl_max[i] = e.cl_max[i].max(t2);
        e.cl_min[i] = e.cl_min[i].min(t2);
        e.pf_max[i] = e.pf_max[i].max(t2 * f2[i]);
        e.pf_min[i] = e.pf_min[i].min(t2 * f2[i]);
    }
}

/// `|T(jw)|^2` of one plant at dense point `i`, written for the sweep's inner loop.
///
/// With `G = g/den(s)` and `den(s) = c4 s^4 + c3 s^3 + c2 s^2 + c1 s + c0`,
/// `|T|^2 = g^2 |K|^2 / |den(jw) + g K|^2` and `den(jw) = (c4 w^4 - c2 w^2 + c0) + j (c1 w - c3 w^3)`.
/// The sweep looks for the smallest `g^2/|T|^2 = |den(jw) + g K|^2 / |K|^2`: a handful of
/// multiply-adds with `1/|K|^2` precomputed, and no division at all.
#[derive(Debug, Clone, Copy)]
struct DenseKernel {
    g: f64,
    c: [f64; 5],
}

impl DenseKernel {
    fn new(p: &Plant) -> DenseKernel {
        let g = p.tf();
        let mut c = [0.0; 5];
        let coeffs = g.den.coeffs();
        // Ascending order c[0] = c0 ..; a plant with tau = 0 has degree 3 and c[4] stays 0.
        for (k, &ck) in coeffs.iter().rev().enumerate() {
            c[k] = ck;
        }
        DenseKernel { g: g.num.leading(), c }
    }

    /// `g^2/|T|^2` at frequency `w` where `K(jw) = k_re + j k_im` and `1/|K|^2 = inv_k2`.
    #[inline(always)]
    fn g2_over_t2(&self, w: f64, k_re: f64, k_im: f64, inv_k2: f64) -> f64 {
        let [c0, c1, c2, c3, c4] = self.c;
        let w2 = w * w;
        let re = (c4 * w2 - c2) * w2 + c0 + self.g * k_re;
        let im = (c1 - c3 * w2) * w + self.g * k_im;
        (re * re + im * im) * inv_k2
    }

    /// `den(jw)`.
    fn den(&self, w: f64) -> Complex64 {
        let [c0, c1, c2, c3, c4] = self.c;
        let w2 = w * w;
        Complex64::new((c4 * w2 - c2) * w2 + c0, (c1 - c3 * w2) * w)
    }

    fn g2_over_t2_at(&self, dl: &DenseLoop, i: usize) -> f64 {
        self.g2_over_t2(dl.w[i], dl.k_re[i], dl.k_im[i], dl.inv_k2[i])
    }
}

/// The largest `|T(jw)|^2` of one plant over the dense grid, and its first index when it exceeds
/// `above` (the index search costs a second pass, so it runs only for a new worst plant).
fn worst_closed_loop(p: &Plant, dl: &DenseLoop, above: f64) -> (f64, Option<usize>) {
    let kernel = DenseKernel::new(p);
    let least = min_g2_over_t2(&kernel, dl);
    let worst_t2 = kernel.g * kernel.g / least;
    if worst_t2 <= above {
        return (worst_t2, None);
    }
    (worst_t2, (0..dl.w.len()).find(|&i| kernel.g2_over_t2_at(dl, i) == least))
}

/// `min_i g^2 / |T(jw_i)|^2`, in AVX2 registers where the processor has them (the same
/// operations in the same order, so the result is bit-identical to the portable path).
fn min_g2_over_t2(kernel: &DenseKernel, dl: &DenseLoop) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2, checked on the line above.
        return unsafe { min_g2_over_t2_avx2(kernel, dl) };
    }
    min_g2_over_t2_portable(kernel, dl)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn min_g2_over_t2_avx2(kernel: &DenseKernel, dl: &DenseLoop) -> f64 {
    min_g2_over_t2_portable(kernel, dl)
}

/// Four frequencies per iteration in independent lanes so the compiler keeps them in vector
/// registers; `if v < b` (not `f64::min`) maps to the processor's min instruction.
#[inline(always)]
fn min_g2_over_t2_portable(kernel: &DenseKernel, dl: &DenseLoop) -> f64 {
    const LANES: usize = 4;
    let (w, w_rest) = dl.w.as_chunks::<LANES>();
    let (k_re, _) = dl.k_re.as_chunks::<LANES>();
    let (k_im, _) = dl.k_im.as_chunks::<LANES>();
    let (inv_k2, _) = dl.inv_k2.as_chunks::<LANES>();
    let mut best = [f64::INFINITY; LANES];
    for (((w, kr), ki), ik) in w.iter().zip(k_re).zip(k_im).zip(inv_k2) {
        for lane in 0..LANES {
            let v = kernel.g2_over_t2(w[lane], kr[lane], ki[lane], ik[lane]);
            best[lane] = if v < best[lane] { v } else { best[lane] };
        }
    }
    let tail = dl.w.len() - w_rest.len();
    let least = best.iter().copied().fold(f64::INFINITY, f64::min);
    (tail..dl.w.len()).map(|i| kernel.g2_over_t2_at(dl, i)).fold(least, f64::min)
}

/// The first frequency where `|sys|` falls through `level_db`, refined by bisection in log
/// frequency between the dense-grid points that bracket it; `None` if it never does.
pub fn first_crossing(sys: &Tf, dense: &[f64], level_db: f64) -> Option<f64> {
    let above = |w: f64| sys.mag_db(w) > level_db;
    let k = dense.windows(2).position(|pair| above(pair[0]) && !above(pair[1]))?;
    let (mut lo, mut hi) = (dense[k].ln(), dense[k + 1].ln());
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if above(mid.exp()) { lo = mid } else { hi = mid }
    }
    Some((0.5 * (lo + hi)).exp())
}

/// `20 log10 |sys(jw)|` at each frequency.
pub fn mag_db(sys: &Tf, w: &[f64]) -> Vec<f64> {
    w.iter().map(|&x| db(sys.freqresp(x).norm())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paper::TABLE3;
    use crate::plant::{Param, UncertaintyBox, grid};

    #[test]
    fn table_3_is_reproduced_with_the_five_main_parameters() {
        let a = UncertaintyBox::paper();
        let plants = grid(&a, &Param::parse_list("ke,Ks,Kp,C,d").unwrap(), 3).unwrap();
        let r = analyze(&plants, &a.nominal(), &Design::paper(), &dense_grid(200));
        for (i, (max, min)) in TABLE3.iter().enumerate() {
            assert!((r.cl_max_db[i] - max).abs() < 0.01, "max at {}: {}", r.frequencies[i], r.cl_max_db[i]);
            assert!((r.cl_min_db[i] - min).abs() < 0.01, "min at {}: {}", r.frequencies[i], r.cl_min_db[i]);
        }
    }

    #[test]
    fn crossing_of_an_integrator_is_at_its_gain() {
        // |k/s| = 1 at w = k; the closed loop k/(s + k) is -3 dB at w = k sqrt(10^0.3 - 1).
        let l = Tf::new(vec![7.0], vec![1.0, 0.0], "integrator").unwrap();
        let w = dense_grid(500);
        assert!((first_crossing(&l, &w, 0.0).unwrap() - 7.0).abs() < 1e-9);
        let t = l.feedback(&Tf::gain(1.0));
        let want = 7.0 * (10f64.powf(0.3) - 1.0).sqrt();
        assert!((first_crossing(&t, &w, -3.0).unwrap() - want).abs() < 1e-9);
        assert_eq!(first_crossing(&Tf::gain(0.5), &w, 0.0), None);
    }

    #[test]
    fn worst_closed_loop_matches_the_transfer_function_sweep() {
        let a = UncertaintyBox::paper();
        let d = Design::paper();
        let p = a.nominal();
        let w = dense_grid(2000);
        let dl = DenseLoop::new(&d.controller, &w);
        let (t2, i) = worst_closed_loop(&p, &dl, 0.0);
        let t = p.tf().series(&d.controller).feedback(&Tf::gain(1.0));
        let mags: Vec<f64> = w.iter().map(|&x| t.freqresp(x).norm()).collect();
        let (j, want) = mags.iter().enumerate().fold((0, 0.0), |acc, (j, &m)| if m > acc.1 { (j, m) } else { acc });
        assert_eq!(i, Some(j));
        assert_eq!(worst_closed_loop(&p, &dl, t2).1, None);
        assert!((t2.sqrt() / want - 1.0).abs() < 1e-12);
    }

    #[test]
    fn an_unstable_loop_is_counted() {
        // Ten times the paper's gain destabilises the nominal loop.
        let a = UncertaintyBox::paper();
        let mut d = Design::paper();
        assert!(a.nominal().tf().feedback_is_stable(&d.controller));
        d.controller.num = d.controller.num.scale(10.0);
        assert!(!a.nominal().tf().feedback_is_stable(&d.controller));
    }

    #[test]
    fn the_routh_stability_test_agrees_with_the_eigenvalue_poles_over_the_grid() {
        // The paper's K, ten times its gain (unstable for some plants) and a third of it, on
        // every third plant of the 3^10 grid: the Routh array against numpy's method (companion
        // eigenvalues).
        let k = Design::paper().controller;
        let plants = grid(&UncertaintyBox::paper(), &Param::ALL, 3).unwrap();
        for gain in [1.0, 10.0, 0.3] {
            let k = Tf { num: k.num.scale(gain), den: k.den.clone() };
            let mut unstable = 0;
            for p in plants.iter().step_by(3) {
                let g = p.tf();
                let poles = g.den.mul(&k.den).add(&g.num.mul(&k.num)).roots().unwrap();
                let by_poles = poles.iter().all(|z| z.re < 0.0);
                assert_eq!(g.feedback_is_stable(&k), by_poles, "gain {gain}, plant {p:?}, poles {poles:?}");
                unstable += usize::from(!by_poles);
            }
            assert_eq!(unstable > 0, gain == 10.0, "gain {gain}: {unstable} unstable");
        }
    }
}
