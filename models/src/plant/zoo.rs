//! A zoo of actuator plant boxes: a seeded generator of physically consistent uncertainty boxes,
//! small to large actuators, tight to wide spreads, for judging the design engine on plants its
//! developers never saw (`bench/zoo.py`, the engine fuzz).
//!
//! ## How a box is drawn
//! Two numbers place a box, each spread evenly over the zoo (a Latin hypercube of the two, so
//! that any `n` boxes cover both ranges from end to end):
//! - the **size** `s`, a length scale log-uniform over [`SIZE`] (0.5 to 2 times the paper's
//!   actuator): areas scale as `s^2`, volumes (the compliance `C = V0/beta`) and the moving mass
//!   as `s^3`, the valve's flow gain and leakage as `s^2` (a valve sized to its piston), the
//!   environment stiffness as `s`, the valve lag as `sqrt(s)` (a larger valve is slower);
//! - the **spread** `w`, log-uniform over [`SPREAD`] (0.3 to 2 times the paper's): each
//!   parameter's relative distance from its nominal to its `min` and to its `max` is the paper's
//!   (Table 1) times `w`.
//!
//! Around those, each nominal gets its own factor (a 0.5 to 2 spread of designs at one size; the
//! rod side's area is 50 to 95 % of the blind side's; the damping is a damping ratio of 0.1 to
//! 0.5 of the piston on the environment, `d = 2 zeta sqrt(ke ma)`), and each range end its own
//! factor of 0.6 to 1.4 on the scaled distance. A `min` never goes below 10 % of its nominal,
//! except the leakage `Kp`, whose `min` may be 0 as the paper's is. Every box is read back
//! through [`UncertaintyBox::from_ranges`], the plant file's own checks.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::params::{Param, Range};
use super::uncertainty::UncertaintyBox;

/// The range of the size (length scale relative to the paper's actuator).
pub const SIZE: (f64, f64) = (0.5, 2.0);

/// The range of the spread (relative to the paper's Table 1).
pub const SPREAD: (f64, f64) = (0.3, 2.0);

/// One box of the zoo, with the two numbers that placed it.
#[derive(Debug, Clone)]
pub struct ZooBox {
    /// `zoo-<seed>-<index>`: the name of its plant file.
    pub name: String,
    pub size: f64,
    pub spread: f64,
    pub uncertainty: UncertaintyBox,
}

/// `n` boxes from `seed`: the same seed and `n` give the same boxes.
pub fn zoo(n: usize, seed: u64) -> Vec<ZooBox> {
    let mut rng = StdRng::seed_from_u64(seed);
    let strata = |rng: &mut StdRng| {
        let mut cells: Vec<f64> = (0..n).map(|i| (i as f64 + rng.random::<f64>()) / n as f64).collect();
        for i in (1..n).rev() {
            cells.swap(i, rng.random_range(0..=i));
        }
        cells
    };
    let (sizes, spreads) = (strata(&mut rng), strata(&mut rng));
    (0..n)
        .map(|i| {
            let (size, spread) = (log_between(SIZE, sizes[i]), log_between(SPREAD, spreads[i]));
            let uncertainty = draw(size, spread, &mut rng);
            ZooBox { name: format!("zoo-{seed}-{i:03}"), size, spread, uncertainty }
        })
        .collect()
}

/// The value a fraction `u` of the way from `range.0` to `range.1`, on a log scale.
fn log_between(range: (f64, f64), u: f64) -> f64 {
    range.0 * (range.1 / range.0).powf(u)
}

/// One box of size `s` and spread `w`.
fn draw(s: f64, w: f64, rng: &mut StdRng) -> UncertaintyBox {
    let mut factor = |lo: f64, hi: f64| log_between((lo, hi), rng.random::<f64>());
    let paper = UncertaintyBox::paper();
    let nominal = |p: Param| paper.range(p).nominal;
    let ke = nominal(Param::Ke) * s * factor(0.5, 2.0);
    let ma = nominal(Param::Ma) * s.powi(3) * factor(0.5, 2.0);
    let ai = nominal(Param::Ai) * s * s * factor(0.8, 1.25);
    let nominals = [
        ke,
        nominal(Param::Ks) * s * s * factor(0.5, 2.0),
        nominal(Param::Kp) * s * s * factor(0.3, 3.0),
        nominal(Param::C) * s.powi(3) * factor(0.5, 2.0),
        2.0 * factor(0.1, 0.5) * (ke * ma).sqrt(),
        ma,
        ai,
        ai * factor(0.5, 0.95),
        nominal(Param::Ksp) * factor(0.5, 2.0),
        nominal(Param::Tau) * s.sqrt() * factor(0.6, 1.5),
    ];
    let ranges = Param::ALL.map(|p| {
        let (x, r) = (nominals[p.index()], paper.range(p));
        let below = (1.0 - r.min / r.nominal) * w * factor(0.6, 1.4);
        let above = (r.max / r.nominal - 1.0) * w * factor(0.6, 1.4);
        let floor = if p == Param::Kp { 0.0 } else { 0.1 };
        Range { nominal: x, min: x * (1.0 - below).max(floor), max: x * (1.0 + above) }
    });
    UncertaintyBox::from_ranges(ranges).expect("a zoo box is physical by construction")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zoo_spans_both_ranges_and_is_the_same_for_the_same_seed() {
        let boxes = zoo(50, 7);
        let (sizes, spreads): (Vec<f64>, Vec<f64>) = boxes.iter().map(|b| (b.size, b.spread)).unzip();
        // One box in each fiftieth of each (log) range.
        for values in [(&sizes, SIZE), (&spreads, SPREAD)] {
            let mut cells: Vec<usize> = values
                .0
                .iter()
                .map(|&v| ((v / values.1.0).ln() / (values.1.1 / values.1.0).ln() * 50.0) as usize)
                .collect();
            cells.sort();
            assert_eq!(cells, (0..50).collect::<Vec<_>>());
        }
        let again = zoo(50, 7);
        assert!(boxes.iter().zip(&again).all(|(a, b)| a.uncertainty == b.uncertainty && a.name == b.name));
        assert_ne!(zoo(50, 8)[0].uncertainty, boxes[0].uncertainty);
    }

    #[test]
    fn a_zoo_box_scales_as_its_size_and_reads_back_from_its_plant_file() {
        for b in zoo(20, 1) {
            let text = b.uncertainty.to_toml();
            assert_eq!(UncertaintyBox::from_toml_str(&text).unwrap(), b.uncertainty, "{}", b.name);
            let r = |p: Param| b.uncertainty.range(p);
            let paper = UncertaintyBox::paper();
            // The mass within its factor 0.5..2 of the paper's scaled by size^3.
            let ratio = r(Param::Ma).nominal / (paper.range(Param::Ma).nominal * b.size.powi(3));
            assert!((0.5..=2.0).contains(&ratio), "{}: {ratio}", b.name);
            assert!(r(Param::Ao).nominal < r(Param::Ai).nominal, "{}", b.name);
            // The spread of ke: the paper's +-1/3 times the spread and a factor of 0.6..1.4.
            let above = r(Param::Ke).max / r(Param::Ke).nominal - 1.0;
            assert!((0.6 / 3.0 * b.spread - 1e-12..=1.4 / 3.0 * b.spread + 1e-12).contains(&above), "{}", b.name);
        }
    }
}
