//! Benchmark of the QFT design engine (`qft design` defaults) on the paper's actuator and on
//! every benchmark plant in `plants/`: the full 3^10 = 59049-plant grid, 2000 dense frequencies.
//! Prints one row per plant for the best of three runs: the structure found, its order and cost,
//! the work spent, the time of each stage and the wall time of the whole design. Targets: the
//! paper's actuator under 3 s, every other plant under 20 s.
//!
//! Run: `cargo bench -p models --bench design` (`-- NAME` for the plants whose file name
//! contains NAME).

use std::path::Path;
use std::time::Instant;

use models::plant::UncertaintyBox;
use models::qft::engine::{Options, Outcome, design};
use models::qft::specs::Specs;

fn main() {
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-')).unwrap_or_default();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../plants");
    let mut plants = vec![("default (paper)".to_string(), UncertaintyBox::paper(), 3.0)];
    let mut files: Vec<_> = std::fs::read_dir(&dir).expect("plants/").map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in files.into_iter().filter(|f| f.extension().is_some_and(|e| e == "toml")) {
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        plants.push((name, UncertaintyBox::from_file(&f).expect("a benchmark plant file"), 20.0));
    }
    println!("qft design: 59049 plants, 2000 dense frequencies, {} threads, best of 3", rayon::current_num_threads());
    println!(
        "| plant | structure | order | cost V/N | reserve | evaluations | templates | bounds | shaping | prefilter | verify | wall s | target |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, uncertainty, target) in plants.iter().filter(|p| p.0.contains(&filter)) {
        let runs: Vec<(Result<Outcome, String>, f64)> = (0..3)
            .map(|_| {
                let start = Instant::now();
                let r = design(uncertainty, &Specs::paper(), &Options::default()).map_err(|e| e.to_string());
                (r, start.elapsed().as_secs_f64())
            })
            .collect();
        let best = runs.iter().filter_map(|(r, t)| r.as_ref().ok().map(|o| (o, *t))).min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((o, wall)) = best else {
            println!("| {name} | no design: {} |", runs[0].0.as_ref().unwrap_err());
            continue;
        };
        let t = &o.timings;
        println!(
            "| {name} | {} | {} | {:.3e} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | < {target} s: {} |",
            o.structure.name,
            o.structure.order(),
            o.cost,
            o.reserve,
            o.evaluations,
            t.templates,
            t.bounds,
            t.shaping,
            t.prefilter,
            t.verify,
            wall,
            if wall < *target { "met" } else { "NOT MET" }
        );
    }
}
