//! The design engine fuzzed through its whole run: random plant boxes (the zoo's, and degenerate
//! ones: a parameter of zero width, a range over decades, no leakage), random specs (design
//! frequencies, `M`, a sensitivity peak) and random options (structure, seed, grid, prefilter
//! order, reserve, a small work budget) end in a design that meets its specs or a classified
//! [`QftDesignError`], never a panic, and within the time limit.
//!
//! Each case designs on a 2-point grid (1024 plants) with a budget of at most 6000 evaluations,
//! so that the property runs in CI; `ENGINE_FUZZ_CASES=n` runs more.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use models::plant::zoo::zoo;
use models::plant::{Param, Range, UncertaintyBox};
use models::qft::engine::{Choice, Options, design};
use models::qft::specs::{Specs, Weighted, WeightedSpec};
use models::qft::structures::LIBRARY;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// Seconds a case may take: the options' time limit, plus the setup before the search and the
/// last check after it.
const TIME_LIMIT: f64 = 20.0;

/// A box of the zoo, or one made degenerate in one parameter.
fn plant_box() -> impl Strategy<Value = UncertaintyBox> {
    (0usize..40, 0usize..10, 0u8..4).prop_map(|(i, p, how)| {
        let b = zoo(40, 11)[i].uncertainty.clone();
        let p = Param::ALL[p];
        let r = b.range(p);
        let changed = match how {
            // Zero width: one value only.
            0 => Range { min: r.nominal, max: r.nominal, ..r },
            // Two decades either side.
            1 => Range { min: r.nominal / 100.0, max: r.nominal * 100.0, ..r },
            // The nominal at an end of its range.
            2 => Range { nominal: r.max, ..r },
            _ => return b,
        };
        let mut ranges = Param::ALL.map(|q| b.range(q));
        ranges[p.index()] = changed;
        UncertaintyBox::from_ranges(ranges).expect("a physical box")
    })
}

fn specs() -> impl Strategy<Value = Specs> {
    let frequencies = proptest::collection::btree_set(-30i32..=30, 2..8)
        .prop_map(|set| set.into_iter().map(|e| 10f64.powf(e as f64 / 10.0)).collect::<Vec<f64>>());
    (frequencies, 0.8f64..3.0, proptest::option::of(1.1f64..3.0)).prop_map(|(frequencies, m, ms)| {
        let specs = Specs { frequencies, m, ..Specs::paper() };
        match ms {
            Some(ms) => specs.with(WeightedSpec::peak(Weighted::Sensitivity, ms)),
            None => specs,
        }
    })
}

fn options() -> impl Strategy<Value = Options> {
    (0..=LIBRARY.len(), any::<u64>(), 1usize..=8, 0.05f64..0.9, 2000usize..6000).prop_map(
        |(structure, seed, prefilter_order, reserve, budget)| Options {
            points: 2,
            structure: if structure == LIBRARY.len() { Choice::Auto } else { Choice::One(&LIBRARY[structure]) },
            seed,
            prefilter_order,
            reserve,
            budget,
            time_limit: TIME_LIMIT,
            ..Options::default()
        },
    )
}

#[test]
fn random_boxes_specs_and_options_end_in_a_verified_design_or_a_classified_error() {
    let cases = std::env::var("ENGINE_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(24);
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[0x51; 32]);
    let mut runner = TestRunner::new_with_rng(Config { cases, failure_persistence: None, ..Config::default() }, rng);
    let result = runner.run(&(plant_box(), specs(), options()), |(uncertainty, specs, options)| {
        let start = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| design(&uncertainty, &specs, &options)))
            .map_err(|_| TestCaseError::fail("the engine panicked"))?;
        let seconds = start.elapsed().as_secs_f64();
        prop_assert!(seconds < 2.0 * TIME_LIMIT, "{seconds:.1} s: past the time limit of {TIME_LIMIT} s");
        match outcome {
            Ok(o) => {
                let a = &o.analysis;
                prop_assert!(a.tracking_met && a.within_bounds && a.m_bound_met && a.unstable_plants == 0, "{a:?}");
                prop_assert!(a.weighted.iter().all(|w| w.met), "{a:?}");
            }
            Err(e) => {
                let message = e.to_string();
                prop_assert!(!message.is_empty() && !message.contains('\n'), "{message:?}");
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}
