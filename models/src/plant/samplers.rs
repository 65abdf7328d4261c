//! Plant samplers: every way the project draws plants from the uncertainty box, each returning
//! [`Plant`]s.

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

use super::error::PlantError;
use super::linear::Plant;
use super::params::Param;
use super::uncertainty::UncertaintyBox;

/// The Cartesian plant set: `points` values of each parameter in `vary` (see [`crate::plant::Range::points`]),
/// the others at nominal. `grid(&UncertaintyBox::paper(), &Param::ALL, 3)` is the paper's 3^10 = 59049
/// plants; the first plant has every varied parameter at its first point.
pub fn grid(uncertainty: &UncertaintyBox, vary: &[Param], points: usize) -> Result<Vec<Plant>, PlantError> {
    if points == 0 {
        return Err(PlantError::TooFewPoints { points });
    }
    let mut plants = vec![uncertainty.nominal()];
    let mut seen = Vec::new();
    for &p in vary {
        if seen.contains(&p) {
            continue;
        }
        seen.push(p);
        let values = uncertainty.range(p).points(points);
        plants = plants
            .iter()
            .flat_map(|plant| {
                values.iter().map(move |&v| {
                    let mut q = *plant;
                    q.set(p, v);
                    q
                })
            })
            .collect();
    }
    Ok(plants)
}

/// The `2^10` vertices of the uncertainty box (every parameter at its min or max): bit `j` of
/// the vertex number sets parameter `j` ([`Param::ALL`] order) at its max.
pub fn vertices(uncertainty: &UncertaintyBox) -> Vec<Plant> {
    (0..1usize << Param::ALL.len())
        .map(|i| {
            Plant(std::array::from_fn(|j| {
                let r = uncertainty.range(Param::ALL[j]);
                if i >> j & 1 == 1 { r.max } else { r.min }
            }))
        })
        .collect()
}

/// `n` Latin hypercube samples of the box, from `seed` (the same seed gives the same plants):
/// each parameter's range is cut into `n` equal strata, each stratum holds one sample at a
/// uniformly random point, and the strata are paired at random across parameters.
pub fn latin_hypercube(uncertainty: &UncertaintyBox, n: usize, seed: u64) -> Vec<Plant> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut samples = vec![Plant([0.0; 10]); n];
    for (j, p) in Param::ALL.iter().enumerate() {
        let r = uncertainty.range(*p);
        let mut strata: Vec<usize> = (0..n).collect();
        strata.shuffle(&mut rng);
        for (sample, stratum) in samples.iter_mut().zip(strata) {
            let u: f64 = rng.random();
            sample.0[j] = r.min + (stratum as f64 + u) / n as f64 * (r.max - r.min);
        }
    }
    samples
}

/// Points on the edges of the uncertainty box: along each edge (one parameter over `points`
/// values from min to max, every other parameter at a vertex), the vertices included once.
pub fn edges(uncertainty: &UncertaintyBox, points: usize) -> Vec<Plant> {
    let vertices = vertices(uncertainty);
    let mut plants = vertices.clone();
    for p in Param::ALL {
        let r = uncertainty.range(p);
        let inner = (1..points.saturating_sub(1)).map(|i| r.min + (r.max - r.min) * i as f64 / (points - 1) as f64);
        let inner: Vec<f64> = inner.collect();
        // One edge per vertex with p at its min: the others' corners fix the edge.
        for v in vertices.iter().filter(|v| v.get(p) == r.min && r.max > r.min) {
            plants.extend(inner.iter().map(|&x| {
                let mut q = *v;
                q.set(p, x);
                q
            }));
        }
    }
    plants
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_grid_has_59049_plants() {
        let a = UncertaintyBox::paper();
        assert_eq!(grid(&a, &Param::ALL, 3).unwrap().len(), 59049);
        let five = grid(&a, &Param::parse_list("ke,Ks,Kp,C,d").unwrap(), 3).unwrap();
        assert_eq!(five.len(), 243);
        assert!(five.iter().all(|p| p.get(Param::Ma) == 20.0 && p.get(Param::Tau) == 0.035));
        assert!(matches!(grid(&a, &Param::ALL, 0), Err(PlantError::TooFewPoints { .. })));
    }

    #[test]
    fn latin_hypercube_puts_one_sample_in_each_stratum_of_each_parameter() {
        let a = UncertaintyBox::paper();
        let n = 37;
        let plan = latin_hypercube(&a, n, 7);
        for (j, p) in Param::ALL.iter().enumerate() {
            let r = a.range(*p);
            let mut strata: Vec<usize> =
                plan.iter().map(|s| ((s.0[j] - r.min) / (r.max - r.min) * n as f64) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "{}", p.name());
        }
        assert_eq!(plan, latin_hypercube(&a, n, 7), "the same seed gives the same plan");
        assert_ne!(plan, latin_hypercube(&a, n, 8));
    }

    #[test]
    fn the_vertices_are_the_1024_distinct_corners() {
        let a = UncertaintyBox::paper();
        let v = vertices(&a);
        assert_eq!(v.len(), 1024);
        for (i, s) in v.iter().enumerate() {
            for (j, p) in Param::ALL.iter().enumerate() {
                let r = a.range(*p);
                assert_eq!(s.0[j], if i >> j & 1 == 1 { r.max } else { r.min });
            }
        }
    }
}
