//! The specifications a QFT design is made for: design frequencies, tracking bounds `Bu`/`Bl`
//! and the robust stability margin `M` (paper section IV), and optionally the weighted specs
//! ([`Weighted`]): a closed-loop transfer function of every plant held under a weight `|W(jw)|`
//! over a frequency range.

use serde::Serialize;

use crate::lti::poly::Poly;
use crate::lti::tf::{Tf, logspace};
use crate::qft::bounds::{BoundKind, PointSpec};
use crate::qft::templates::Template;

/// The dense frequency grid of the analysis: `n` log-spaced points from 0.01 to 1000 rad/s.
pub fn dense_grid(n: usize) -> Vec<f64> {
    logspace(0.01, 1000.0, n)
}

/// The paper's design frequencies in rad/s (its text's "15" is "1, 5").
pub const PAPER_FREQUENCIES: [f64; 10] = [0.01, 0.05, 0.1, 0.5, 1.0, 5.0, 10.0, 50.0, 70.0, 100.0];

/// The paper's robust stability bound on `|L/(1+L)|` (about 3 dB gain margin).
pub const PAPER_M: f64 = 1.4;

/// [`Specs::feedback_up_to`] of the paper's specs for the paper's actuator (its 3^10 grid at the
/// design frequencies and the engine's guard frequencies), rad/s; its loop crosses over at
/// 17.1 rad/s.
pub const PAPER_FEEDBACK_UP_TO: f64 = 18.937;

/// What [`Specs::feedback_up_to`] = `w` means, beside the paper's actuator: the sentence of the
/// design summary and of a not-found message.
pub fn feedback_asked(w: f64) -> String {
    format!(
        "the plant set's own spread exceeds the tracking tolerance up to {w:.1} rad/s, so the loop must keep gain up \
         to there ({PAPER_FEEDBACK_UP_TO:.1} rad/s for the paper's actuator)"
    )
}

/// What a design must meet.
#[derive(Debug, Clone, PartialEq)]
pub struct Specs {
    /// Design frequencies in rad/s, ascending.
    pub frequencies: Vec<f64>,
    /// Upper tracking bound `Bu(s)`.
    pub upper: Tf,
    /// Lower tracking bound `Bl(s)`.
    pub lower: Tf,
    /// Bound on `|L/(1+L)|` for every plant at every frequency.
    pub m: f64,
    /// The weighted specs, at most one of each kind, in the order of [`Weighted::ALL`].
    pub weighted: Vec<WeightedSpec>,
}

/// The kinds of weighted spec: for every plant, `|X(jw)| <= |W(jw)|` on a frequency range,
/// where `X` is the closed-loop transfer function the kind names. Adding a kind is adding a
/// variant and its row in each method below.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighted {
    /// `|S| = |1/(1+L)|`: the output sensitivity (its peak bounds the gain and phase margins).
    Sensitivity,
    /// `|G S| = |G/(1+L)|`, N/V: how much a valve voltage offset or disturbance moves the force.
    InputDisturbance,
    /// `|K S| = |K/(1+L)|`, V/N: the valve voltage the controller asks per newton of reference
    /// or sensor noise.
    ControlEffort,
}

impl Weighted {
    pub const ALL: [Weighted; 3] = [Weighted::Sensitivity, Weighted::InputDisturbance, Weighted::ControlEffort];

    /// The key in the design JSON's `specs` and in `qft analyze --json`.
    pub fn key(self) -> &'static str {
        match self {
            Weighted::Sensitivity => "sensitivity",
            Weighted::InputDisturbance => "input_disturbance",
            Weighted::ControlEffort => "control_effort",
        }
    }

    /// The closed-loop magnitude the spec bounds, as a reader writes it.
    pub fn symbol(self) -> &'static str {
        match self {
            Weighted::Sensitivity => "|S|",
            Weighted::InputDisturbance => "|G S|",
            Weighted::ControlEffort => "|K S|",
        }
    }

    /// The unit of that magnitude for the force loop.
    pub fn unit(self) -> &'static str {
        match self {
            Weighted::Sensitivity => "",
            Weighted::InputDisturbance => "N/V",
            Weighted::ControlEffort => "V/N",
        }
    }

    /// The bound kind of this spec.
    pub fn bound_kind(self) -> BoundKind {
        match self {
            Weighted::Sensitivity => BoundKind::Sensitivity,
            Weighted::InputDisturbance => BoundKind::InputDisturbance,
            Weighted::ControlEffort => BoundKind::ControlEffort,
        }
    }

    /// The single-frequency spec with the weight's magnitude `limit` there.
    pub fn point_spec(self, limit: f64) -> PointSpec {
        match self {
            Weighted::Sensitivity => PointSpec::Sensitivity { ws: limit },
            Weighted::InputDisturbance => PointSpec::InputDisturbance { wd: limit },
            Weighted::ControlEffort => PointSpec::ControlEffort { wu: limit },
        }
    }
}

/// One weighted spec: `|X(jw)| <= |weight(jw)|` for `from <= w <= to` rad/s.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedSpec {
    pub kind: Weighted,
    pub weight: Tf,
    pub from: f64,
    pub to: f64,
}

impl WeightedSpec {
    /// A constant bound `limit` on every frequency of the dense grid (0.01..1000 rad/s): what
    /// `qft design --ms 2.0` writes.
    pub fn peak(kind: Weighted, limit: f64) -> WeightedSpec {
        WeightedSpec { kind, weight: Tf::gain(limit), from: 0.01, to: 1000.0 }
    }

    /// Whether the spec holds at `w`.
    pub fn holds_at(&self, w: f64) -> bool {
        self.from <= w && w <= self.to
    }

    /// `|W(jw)|`.
    pub fn limit(&self, w: f64) -> f64 {
        self.weight.freqresp(w).norm()
    }

    /// The frequencies the spec is checked at: those of `dense` and of `design` in its range, and
    /// the range's ends (so that no range is checked nowhere), ascending, each once.
    pub fn frequencies(&self, dense: &[f64], design: &[f64]) -> Vec<f64> {
        let ends = [self.from, self.to];
        let mut w: Vec<f64> = dense.iter().chain(design).chain(&ends).copied().filter(|&w| self.holds_at(w)).collect();
        w.sort_by(f64::total_cmp);
        w.dedup();
        w
    }
}

impl Specs {
    /// The paper's specs: `Bu(s) = (s/2.8+1)/((s/4+1)(s/7+1)(s/8+1))`,
    /// `Bl(s) = 1/((s/4.8+1)(s/80+1)(s^2/50 + 9.6 s/50 + 1))`, M = 1.4.
    pub fn paper() -> Specs {
        let lag = |w: f64| Tf { num: Poly::constant(1.0), den: Poly::new(vec![1.0 / w, 1.0]) };
        let upper = Tf { num: Poly::new(vec![1.0 / 2.8, 1.0]), den: lag(4.0).series(&lag(7.0)).series(&lag(8.0)).den };
        let resonance = Poly::new(vec![1.0 / 50.0, 9.6 / 50.0, 1.0]);
        let lower = Tf { num: Poly::constant(1.0), den: lag(4.8).series(&lag(80.0)).den.mul(&resonance) };
        Specs { frequencies: PAPER_FREQUENCIES.to_vec(), upper, lower, m: PAPER_M, weighted: Vec::new() }
    }

    /// The weighted spec of `kind`, if given.
    pub fn weighted(&self, kind: Weighted) -> Option<&WeightedSpec> {
        self.weighted.iter().find(|s| s.kind == kind)
    }

    /// These specs with `spec` in place of any of its kind.
    pub fn with(mut self, spec: WeightedSpec) -> Specs {
        self.weighted.retain(|s| s.kind != spec.kind);
        self.weighted.push(spec);
        self.weighted.sort_by_key(|s| Weighted::ALL.iter().position(|&k| k == s.kind));
        self
    }

    /// One line per spec, as a reader of the exported files wants them.
    pub fn describe(&self) -> Vec<String> {
        let freqs: Vec<String> = self.frequencies.iter().map(f64::to_string).collect();
        let mut out = vec![
            format!(
                "robust tracking: for every plant, |F T| between |Bl| and |Bu| at {} rad/s; Bu(s) = {}, Bl(s) = {}",
                freqs.join(", "),
                tf_text(&self.upper),
                tf_text(&self.lower)
            ),
            format!("robust stability: |L/(1+L)| <= {} for every plant at every frequency", self.m),
        ];
        out.extend(self.weighted.iter().map(|w| {
            format!(
                "{} for every plant on {}..{} rad/s; W(s) = {}",
                w.kind.bound_kind(),
                w.from,
                w.to,
                tf_text(&w.weight)
            )
        }));
        out
    }

    /// `|Bu| dB - |Bl| dB` at each design frequency: the spread the plant set may have.
    pub fn allowed_db(&self) -> Vec<f64> {
        self.frequencies.iter().map(|&w| self.allowed_db_at(w)).collect()
    }

    /// `|Bu| dB - |Bl| dB` at `w` rad/s.
    pub fn allowed_db_at(&self, w: f64) -> f64 {
        self.upper.mag_db(w) - self.lower.mag_db(w)
    }

    /// The frequency up to which the tracking spec asks for feedback: the highest frequency of
    /// `templates`, up to the highest design frequency, where the plant set's own gain spread
    /// exceeds the allowed tracking spread. A loop of vanishing gain has `|T| = |L|`, whose
    /// spread is the plant's, so below that frequency the loop must keep gain. It tells how hard
    /// a box is before any search: [`PAPER_FEEDBACK_UP_TO`] for the paper's actuator, 27.9 rad/s
    /// for `worn-valve`; of the zoo, the boxes the engine designs ask for at most 34 rad/s and
    /// 12 of the 13 it does not, 45 to 100 (README). `None` where the plant's spread is within
    /// the tolerance at every frequency.
    pub fn feedback_up_to<'t>(&self, templates: impl IntoIterator<Item = &'t Template>) -> Option<f64> {
        let top = self.frequencies[self.frequencies.len() - 1];
        templates
            .into_iter()
            .filter(|t| t.w <= top)
            .filter(|t| {
                let (_, (lowest, highest)) = t.extents();
                highest - lowest > self.allowed_db_at(t.w)
            })
            .map(|t| t.w)
            .max_by(f64::total_cmp)
    }
}

/// `[num] / [den]`, descending powers of `s`.
fn tf_text(t: &Tf) -> String {
    let list = |p: &Poly| p.coeffs().iter().map(f64::to_string).collect::<Vec<_>>().join(", ");
    format!("[{}] / [{}]", list(&t.num), list(&t.den))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::tf::db;
    use crate::paper::TABLE2;

    #[test]
    fn tracking_bounds_reproduce_table_2() {
        let s = Specs::paper();
        for (&w, (bu, bl)) in s.frequencies.iter().zip(TABLE2) {
            // The table rounds to 4 decimals: agreement to half a unit in the last place.
            assert!((s.upper.mag_db(w) - bu).abs() <= 0.5e-4 + 1e-12, "Bu at {w}: {}", s.upper.mag_db(w));
            assert!((s.lower.mag_db(w) - bl).abs() <= 0.5e-4 + 1e-12, "Bl at {w}: {}", s.lower.mag_db(w));
        }
        assert!((db(s.upper.dcgain()) - 0.0).abs() < 1e-12);
    }
}
