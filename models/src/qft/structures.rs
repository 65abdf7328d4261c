//! The library of controller structures the engine searches, simplest first.
//!
//! A structure is data: a name and a list of [`crate::qft::factors`]. Its controller is
//! `K(s) = k * prod factor_i(s)` with one loop gain `k` (V/N) and the factors' variables
//! (frequencies, dampings) as the shape. Every structure starts with the integrator, so every
//! controller has integral action, and none has more zeros than poles, so every controller is
//! proper. Adding a structure is adding one entry to [`LIBRARY`].
//!
//! The cost of a controller is its high-frequency gain ([`high_frequency_gain`]): what sensor
//! noise sees on its way to the valve, the cost of feedback in QFT.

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

/// The high-frequency gain of a proper controller `k` (V/N for a force loop): the peak of
/// `|K(jw)|` above the frequency where `|K|` stops falling, the limit at infinite frequency
/// included.
/// For a controller whose gain rises to a plateau (PDD2, the paper's) this is its gain at
/// infinite frequency; for one that rolls off it is the peak before the roll-off. Searched on
/// the [`grid`] of `frequencies`.
pub fn high_frequency_gain(k: &Tf, frequencies: (f64, f64)) -> f64 {
    let w = grid(frequencies);
    let mag: Vec<f64> = w.iter().map(|&w| k.freqresp(w).norm()).collect();
    peak_after_fall(k, &mag)
}

/// The peak of `mag` (`|K|` on ascending frequencies) from where it first stops falling (the
/// end of the integrator's fall) on, and of `|K|` at infinite frequency.
pub fn peak_after_fall(k: &Tf, mag: &[f64]) -> f64 {
    let turn = mag.windows(2).position(|m| m[1] > m[0]).unwrap_or(mag.len().saturating_sub(1));
    let limit = if k.num.degree() == k.den.degree() { (k.num.leading() / k.den.leading()).abs() } else { 0.0 };
    mag[turn..].iter().copied().fold(limit, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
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
    fn the_papers_high_frequency_gain_is_3_11e_3_v_per_n() {
        // 4.9778e-5 * 130 * 0.0623 / 0.1295: the leading coefficients' ratio.
        let k = Design::paper().controller;
        let want = 4.9778e-5 * 130.0 * 0.0623 / 0.1295;
        assert!((high_frequency_gain(&k, (0.01, 1e3)) / want - 1.0).abs() < 1e-12);
        assert!((want - 3.113e-3).abs() < 1e-6);
    }

    #[test]
    fn a_rolled_off_controller_costs_its_peak_not_zero() {
        // 100/s (s^2/100 + 2 s/10 + 1) / (s^2/1e6 + 1.4 s/1000 + 1): |K| falls to its least near
        // 10 rad/s, rises as w up to the roll-off near 1000 rad/s, then falls as 1/w.
        let k = Tf::gain(100.0)
            .series(&Integrator.tf(&[]))
            .series(&ZeroPair.tf(&[10.0, 1.0]))
            .series(&LowPass.tf(&[1000.0, 0.7]));
        let fine = logspace(10.0, 1e5, 100_000).into_iter().map(|w| k.freqresp(w).norm()).fold(0.0, f64::max);
        let peak = high_frequency_gain(&k, (0.01, 1e4));
        assert!((peak / fine - 1.0).abs() < 1e-3 && peak > 500.0, "{peak} {fine}");
        let s = Structure::by_name("pdd2-lead-lag-low-pass").unwrap();
        assert_eq!(s.dimension(), 2 + 1 + 2 + 2);
    }
}
