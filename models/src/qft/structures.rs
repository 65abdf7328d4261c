//! The library of controller structures the engine searches, simplest first.
//!
//! A structure is data: a name and a list of [`crate::qft::factors`]. Its controller is
//! `K(s) = k * prod factor_i(s)` with one loop gain `k` (V/N) and the factors' variables
//! (frequencies, dampings) as the shape. Every structure starts with the integrator, so every
//! controller has integral action, and none has more zeros than poles, so every controller is
//! proper. Adding a structure is adding one entry to [`LIBRARY`].
//!
//! The cost of a controller is its cost of feedback ([`cost_of_feedback`]): the largest gain
//! from sensor noise to the valve where the loop no longer suppresses it, above the nominal
//! crossover. For the paper's PDD2 that is its high-frequency gain.

use num_complex::Complex64;

use crate::lti::tf::{Tf, logspace};
use crate::qft::factors::{Factor, Integrator, LeadLag, LowPass, Notch, RealPole, Variable, ZeroPair};

/// A controller structure: a named list of factors.
#[derive(Debug)]
pub struct Structure {
    /// The name the command line takes (`--structure`).
    pub name: &'static str,
    /// One line for the help and the reports.
    pub summary: &'static str,
    pub factors: &'static [&'static dyn Factor],
}

/// The structures, simplest first: the order `--structure auto` tries them in.
pub static LIBRARY: [Structure; 6] = [
    Structure { name: "integrator", summary: "k/s: integrator and gain", factors: &[&Integrator] },
    Structure {
        name: "pdd2",
        summary: "k (s^2/wn^2 + 2 zeta s/wn + 1) / (s (s/p + 1)): PID numerator with its filter pole",
        factors: &[&Integrator, &ZeroPair, &RealPole],
    },
    Structure {
        name: "pdd2-lead-lag",
        summary: "pdd2 times one lead/lag (s/z + 1)/(s/p + 1), p/z within 1/30..30: the paper's structure",
        factors: &[&Integrator, &ZeroPair, &RealPole, &LeadLag],
    },
    Structure {
        name: "pdd2-2-lead-lags",
        summary: "pdd2 times two lead/lags",
        factors: &[&Integrator, &ZeroPair, &RealPole, &LeadLag, &LeadLag],
    },
    Structure {
        name: "pdd2-lead-lag-low-pass",
        summary: "pdd2 times a lead/lag and a complex-pole low-pass (second-order roll-off)",
        factors: &[&Integrator, &ZeroPair, &RealPole, &LeadLag, &LowPass],
    },
    Structure {
        name: "pdd2-lead-lag-notch",
        summary: "pdd2 times a lead/lag and a notch (complex zero pair over a complex pole pair)",
        factors: &[&Integrator, &ZeroPair, &RealPole, &LeadLag, &Notch],
    },
];

impl Structure {
    /// The library entry called `name`.
    pub fn by_name(name: &str) -> Option<&'static Structure> {
        LIBRARY.iter().find(|s| s.name == name)
    }

    /// The search variables of every factor, in order.
    pub fn variables(&self) -> impl Iterator<Item = &'static Variable> + '_ {
        self.factors.iter().flat_map(|f| f.variables())
    }

    /// The number of search variables.
    pub fn dimension(&self) -> usize {
        self.variables().count()
    }

    /// The variable values (rad/s, dampings) at the unit point `u` of the search box.
    pub fn values(&self, u: &[f64], frequencies: (f64, f64)) -> Vec<f64> {
        self.variables().zip(u).map(|(v, &u)| v.value(u, frequencies)).collect()
    }

    /// The unit point of the variable values `x` (the inverse of [`Structure::values`]).
    pub fn unit(&self, x: &[f64], frequencies: (f64, f64)) -> Vec<f64> {
        self.variables().zip(x).map(|(v, &x)| v.unit(x, frequencies)).collect()
    }

    /// Where the search starts ([`Factor::start`] of every factor).
    pub fn start(&self, frequencies: (f64, f64)) -> Vec<f64> {
        self.factors.iter().flat_map(|f| f.start(frequencies)).collect()
    }

    /// Each factor with its share of the values `x`.
    pub fn split<'x>(&self, x: &'x [f64]) -> Vec<(&'static dyn Factor, &'x [f64])> {
        let mut rest = x;
        self.factors
            .iter()
            .map(|&f| {
                let (mine, tail) = rest.split_at(f.variables().len());
                rest = tail;
                (f, mine)
            })
            .collect()
    }

    /// Where the search of this structure starts from the values `x` of `other`'s best candidate,
    /// when `other`'s factors begin this structure's list: those values, then the start of the
    /// factors this structure adds. `None` otherwise, and where `x` is not as long as `other`'s
    /// variables (values of some other structure).
    pub fn extend(&self, other: &Structure, x: &[f64], frequencies: (f64, f64)) -> Option<Vec<f64>> {
        let names = |s: &Structure| s.factors.iter().map(|f| f.name()).collect::<Vec<_>>();
        let (mine, theirs) = (names(self), names(other));
        if x.len() != other.dimension() || theirs.len() > mine.len() || mine[..theirs.len()] != theirs[..] {
            return None;
        }
        Some(x.iter().copied().chain(self.factors[theirs.len()..].iter().flat_map(|f| f.start(frequencies))).collect())
    }

    /// The controller of unit gain for the values `x`: the product of the factors.
    pub fn shape(&self, x: &[f64]) -> Tf {
        self.split(x).into_iter().fold(Tf::gain(1.0), |k, (f, xf)| k.series(&f.tf(xf)))
    }

    /// The controller's order (its number of poles).
    pub fn order(&self) -> usize {
        self.shape(&self.start((1.0, 10.0))).den.degree()
    }
}

/// Frequencies of the cost (and of the search's phase-crossover scan).
pub const GRID: usize = 500;

/// [`GRID`] log-spaced frequencies over `frequencies` widened by three decades below (where a
/// plant with a pole at the origin and the controller's integrator may still cross -180 degrees)
/// and one above.
pub fn grid(frequencies: (f64, f64)) -> Vec<f64> {
    logspace(frequencies.0 / 1000.0, frequencies.1 * 10.0, GRID)
}

/// The cost of feedback of a proper controller `k` on the nominal plant `g0` (V/N for a force
/// loop): the peak of `|K(jw)|` from the nominal loop's crossover (the first frequency where
/// `|G0 K| <= 1`) on, the limit at infinite frequency included. Above the crossover `S` is
/// about 1, so sensor noise reaches the valve through `K` itself; below it `|K S|` is about
/// `1/|G0|`, whatever `K`. For a controller whose gain rises to a plateau (PDD2, the paper's)
/// this is its gain at infinite frequency; for one that rolls off it is the peak before the
/// roll-off, however far `|K|` falls after. Searched on the [`grid`] of `frequencies`.
pub fn cost_of_feedback(k: &Tf, g0: &Tf, frequencies: (f64, f64)) -> f64 {
    let w = grid(frequencies);
    let on_grid = |t: &Tf| w.iter().map(|&w| t.freqresp(w)).collect::<Vec<_>>();
    peak_above_crossover(k, 1.0, &on_grid(k), &on_grid(g0))
}

/// [`cost_of_feedback`] of the controller `gain * shape`, from `shape` and `G0` on the [`grid`]
/// (`shape_on_grid`, `g0_on_grid`); the last grid frequency if the loop never crosses over.
pub fn peak_above_crossover(shape: &Tf, gain: f64, shape_on_grid: &[Complex64], g0_on_grid: &[Complex64]) -> f64 {
    let crossover = shape_on_grid
        .iter()
        .zip(g0_on_grid)
        .position(|(s, g)| gain * (s * g).norm() <= 1.0)
        .unwrap_or(shape_on_grid.len().saturating_sub(1));
    let limit =
        if shape.num.degree() == shape.den.degree() { (shape.num.leading() / shape.den.leading()).abs() } else { 0.0 };
    gain * shape_on_grid[crossover..].iter().map(|s| s.norm()).fold(limit, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::poly::Poly;
    use crate::qft::design::Design;

    #[test]
    fn every_structure_is_proper_with_integral_action_and_a_unique_name() {
        for (i, s) in LIBRARY.iter().enumerate() {
            let k = s.shape(&s.start((0.01, 1e4)));
            assert!(k.num.degree() <= k.den.degree(), "{}", s.name);
            assert_eq!(*k.den.coeffs().last().unwrap(), 0.0, "{}: no integrator", s.name);
            assert_eq!(k.num.eval_real(0.0), 1.0, "{}: the factors have unit DC gain", s.name);
            assert!(LIBRARY[..i].iter().all(|o| o.name != s.name));
            assert_eq!(Structure::by_name(s.name).unwrap().name, s.name);
        }
        let orders: Vec<usize> = LIBRARY.iter().map(Structure::order).collect();
        assert_eq!(orders, [1, 2, 3, 4, 5, 5]);
    }

    #[test]
    fn a_structure_extends_only_the_values_of_a_structure_it_begins_with() {
        let range = (0.01, 1000.0);
        let by = |name| Structure::by_name(name).unwrap();
        let (lead_lag, notch, low_pass) =
            (by("pdd2-lead-lag"), by("pdd2-lead-lag-notch"), by("pdd2-lead-lag-low-pass"));
        let x = lead_lag.start(range);
        let extended = notch.extend(lead_lag, &x, range).unwrap();
        assert_eq!(extended.len(), notch.dimension());
        assert_eq!(&extended[..x.len()], &x[..]);
        // The low-pass is not the notch's start; and values of another structure (the low-pass
        // design's 7 given as the notch's 8) are refused, not cut into the factors.
        assert_eq!(notch.extend(low_pass, &low_pass.start(range), range), None);
        assert_eq!(notch.extend(notch, &low_pass.start(range), range), None);
    }

    #[test]
    fn the_paper_structure_at_its_start_is_the_papers_controller_up_to_gain() {
        let s = Structure::by_name("pdd2-lead-lag").unwrap();
        let shape = s.shape(&s.start((0.01, 1e4)));
        let paper = Design::paper().controller;
        let k = paper.num.eval_real(0.0) / shape.num.eval_real(0.0);
        for w in [0.1, 3.0, 30.0, 300.0] {
            let ratio = paper.freqresp(w) / (shape.freqresp(w) * k);
            assert!((ratio.norm() - 1.0).abs() < 1e-9 && ratio.arg().abs() < 1e-9, "{w}: {ratio}");
        }
    }

    #[test]
    fn the_papers_cost_of_feedback_is_its_high_frequency_gain_3_11e_3_v_per_n() {
        // 4.9778e-5 * 130 * 0.0623 / 0.1295: the leading coefficients' ratio; past the nominal
        // loop's crossover (17 rad/s) the paper's |K| rises towards it.
        let k = Design::paper().controller;
        let g0 = crate::plant::UncertaintyBox::paper().nominal().tf();
        let want = 4.9778e-5 * 130.0 * 0.0623 / 0.1295;
        assert!((cost_of_feedback(&k, &g0, (0.01, 1e3)) / want - 1.0).abs() < 1e-12);
        assert!((want - 3.113e-3).abs() < 1e-6);
    }

    #[test]
    fn a_rolled_off_controller_costs_its_peak_not_zero() {
        // 100/s (s^2/100 + 2 s/10 + 1) / (s^2/1e6 + 1.4 s/1000 + 1): |K| falls to its least near
        // 10 rad/s, rises as w up to the roll-off near 1000 rad/s, then falls as 1/w. With
        // |G0| = 0.01 the loop crosses over near 1 rad/s, below all of that.
        let k = Tf::gain(100.0)
            .series(&Integrator.tf(&[]))
            .series(&ZeroPair.tf(&[10.0, 1.0]))
            .series(&LowPass.tf(&[1000.0, 0.7]));
        let fine = logspace(10.0, 1e5, 100_000).into_iter().map(|w| k.freqresp(w).norm()).fold(0.0, f64::max);
        let peak = cost_of_feedback(&k, &Tf::gain(0.01), (0.01, 1e4));
        assert!((peak / fine - 1.0).abs() < 1e-3 && peak > 500.0, "{peak} {fine}");
        let s = Structure::by_name("pdd2-lead-lag-low-pass").unwrap();
        assert_eq!(s.dimension(), 2 + 1 + 2 + 2);
    }

    #[test]
    fn a_controller_whose_gain_only_falls_costs_its_gain_at_the_crossover() {
        // (s + 1)/s / (s^2/1e4 + 1.4 s/100 + 1): |K| falls as 1/w, levels off at 1 from 1 rad/s
        // and rolls off from 100 rad/s, never rising. With |G0| = 0.5 the loop crosses over where
        // |K| = 2 (0.58 rad/s): what sensor noise sees from there on. (Taken where |K| first rises,
        // the cost was |K| at the top of the grid, 1e-6: a roll-off hid the plateau.)
        let k =
            Tf { num: Poly::new(vec![1.0, 1.0]), den: Poly::new(vec![1.0, 0.0]) }.series(&LowPass.tf(&[100.0, 0.7]));
        let cost = cost_of_feedback(&k, &Tf::gain(0.5), (0.01, 1e4));
        // The first grid point with |G0 K| <= 1, a grid step (3.3 %) past |K| = 2 at most.
        assert!(cost <= 2.0 && cost > 2.0 / 1.04, "{cost}");
    }
}
