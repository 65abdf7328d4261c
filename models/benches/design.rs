//! Benchmark of the QFT design engine (`qft design` defaults): the paper's actuator over the full
//! 3^10 = 59049-plant grid, 2000 dense frequencies. Prints the time of each stage (templates,
//! bounds, shaping, prefilter, verify) for the best of three runs. Target: under 5 s in all.
//!
//! Run: `cargo bench -p models --bench design`

use models::plant::UncertaintyBox;
use models::qft::engine::{Options, Timings, design};
use models::qft::specs::Specs;

fn main() {
    let (uncertainty, specs, options) = (UncertaintyBox::paper(), Specs::paper(), Options::default());
    let runs: Vec<Timings> = (0..3)
        .map(|_| design(&uncertainty, &specs, &options).expect("the paper's actuator has a design").timings)
        .collect();
    let best = runs.iter().min_by(|a, b| a.total().total_cmp(&b.total())).expect("three runs");
    println!("qft design: 59049 plants, 2000 dense frequencies, {} threads", rayon::current_num_threads());
    println!("| stage     | seconds |");
    println!("|-----------|---------|");
    for (stage, t) in [
        ("templates", best.templates),
        ("bounds", best.bounds),
        ("shaping", best.shaping),
        ("prefilter", best.prefilter),
        ("verify", best.verify),
        ("total", best.total()),
    ] {
        println!("| {stage:<9} | {t:7.3} |");
    }
    println!("target: under 5 s: {}", if best.total() < 5.0 { "met" } else { "NOT MET" });
}
