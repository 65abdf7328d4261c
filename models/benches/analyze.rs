//! Benchmark of the robust analysis (`qft analyze` defaults): the paper's 3^10 = 59049 plants,
//! 2000 dense frequencies. Prints a table: all cores, one core, and, when a Python with numpy is
//! found (`QFT_PYTHON`, else `.venv/bin/python`), the same analysis written as vectorised numpy
//! (`bench/analyze_numpy.py`) and the speed ratio. Target: under 1 s on 2 cores, >= 30x numpy.
//!
//! Run: `cargo bench -p models --bench analyze`

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use models::plant::{Param, UncertaintyBox, grid};
use models::qft::analysis::{analyze, dense_grid};
use models::qft::design::Design;

/// Best wall time of `runs` calls, in seconds, after one warm-up call.
fn best_of(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn numpy_seconds(root: &Path) -> Option<f64> {
    let python = std::env::var("QFT_PYTHON").unwrap_or_else(|_| root.join(".venv/bin/python").display().to_string());
    let out = Command::new(python).arg(root.join("bench/analyze_numpy.py")).output().ok()?;
    if !out.status.success() {
        eprintln!("numpy benchmark failed: {}", String::from_utf8_lossy(&out.stderr));
        return None;
    }
    let v: serde_json::Value = serde_json::from_slice(out.stdout.trim_ascii()).ok()?;
    v["numpy_seconds"].as_f64()
}

fn main() {
    let a = UncertaintyBox::paper();
    let plants = grid(&a, &Param::ALL, 3).expect("paper grid");
    let design = Design::paper();
    let dense = dense_grid(2000);
    let run = || {
        std::hint::black_box(analyze(&plants, &a.nominal(), &design, &dense));
    };
    let all = best_of(5, run);
    let one_pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let one = one_pool.install(|| best_of(3, run));
    let cores = rayon::current_num_threads();
    println!("qft analyze: {} plants x {} dense frequencies", plants.len(), dense.len());
    println!("| implementation            | seconds | vs numpy |");
    println!("|---------------------------|---------|----------|");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let numpy = numpy_seconds(&root);
    let ratio = |t: f64| numpy.map_or("-".to_string(), |n| format!("{:.0}x", n / t));
    println!("| rust, {cores} threads (rayon)    | {all:7.3} | {:>8} |", ratio(all));
    println!("| rust, 1 thread            | {one:7.3} | {:>8} |", ratio(one));
    match numpy {
        Some(n) => println!("| numpy, vectorised         | {n:7.3} |       1x |"),
        None => println!("| numpy                     | not run: no Python with numpy (set QFT_PYTHON) |"),
    }
    println!("target: rust under 1 s on 2 cores: {}", if all < 1.0 { "met" } else { "NOT MET" });
    if let Some(n) = numpy {
        println!("target: at least 30x numpy: {}", if n / all >= 30.0 { "met" } else { "NOT MET" });
    }
}
