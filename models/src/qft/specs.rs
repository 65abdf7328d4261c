//! The specifications a QFT design is made for: design frequencies, tracking bounds `Bu`/`Bl`
//! and the robust stability margin `M` (paper section IV).

use crate::lti::poly::Poly;
use crate::lti::tf::Tf;

/// The paper's design frequencies in rad/s (its text's "15" is "1, 5").
pub const PAPER_FREQUENCIES: [f64; 10] = [0.01, 0.05, 0.1, 0.5, 1.0, 5.0, 10.0, 50.0, 70.0, 100.0];

/// The paper's robust stability bound on `|L/(1+L)|` (about 3 dB gain margin).
pub const PAPER_M: f64 = 1.4;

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
}

impl Specs {
    /// The paper's specs: `Bu(s) = (s/2.8+1)/((s/4+1)(s/7+1)(s/8+1))`,
    /// `Bl(s) = 1/((s/4.8+1)(s/80+1)(s^2/50 + 9.6 s/50 + 1))`, M = 1.4.
    pub fn paper() -> Specs {
        let lag = |w: f64| Tf { num: Poly::constant(1.0), den: Poly::new(vec![1.0 / w, 1.0]) };
        let upper = Tf { num: Poly::new(vec![1.0 / 2.8, 1.0]), den: lag(4.0).series(&lag(7.0)).series(&lag(8.0)).den };
        let resonance = Poly::new(vec![1.0 / 50.0, 9.6 / 50.0, 1.0]);
        let lower = Tf { num: Poly::constant(1.0), den: lag(4.8).series(&lag(80.0)).den.mul(&resonance) };
        Specs { frequencies: PAPER_FREQUENCIES.to_vec(), upper, lower, m: PAPER_M }
    }

    /// `|Bu| dB - |Bl| dB` at each design frequency: the spread the plant set may have.
    pub fn allowed_db(&self) -> Vec<f64> {
        self.frequencies.iter().map(|&w| self.upper.mag_db(w) - self.lower.mag_db(w)).collect()
    }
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
