//! `qft plant --template`: the default plant file (the paper's actuator), commented, to start a
//! plant of one's own from; `qft plant --zoo N --seed S --out DIR`: `N` plant files of the zoo
//! ([`models::plant::zoo`]), actuators the engine was not tuned on; `qft plant --scale S
//! [--plant FILE]`: a box with every range scaled by `S` about its nominal
//! ([`UncertaintyBox::scaled`]), to see what the box's corners cost a design.

use super::Exit;
use std::io::Write as _;
use std::path::PathBuf;

use models::plant::{Param, UncertaintyBox};

use super::CommandError;
use super::inputs::{InputError, uncertainty};
use crate::write::output::write_atomic;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Write the default plant file, with a comment on each parameter.
    #[arg(long, required_unless_present_any = ["zoo", "scale"], conflicts_with_all = ["zoo", "scale"])]
    template: bool,
    /// Write N plant files of the zoo (small to large actuators, tight to wide spreads) into
    /// the folder --out, with zoo.json listing each file's size and spread.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1000), requires = "out")]
    zoo: Option<u16>,
    /// Seed of the zoo: the same seed and N give the same plant files.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "zoo")]
    seed: u64,
    /// Write the box of --plant (default: the paper's) with every range scaled by S about its
    /// nominal: 0.9 moves each min and max to 90 % of its distance from the nominal.
    #[arg(long, value_name = "S", conflicts_with = "zoo", allow_negative_numbers = true)]
    scale: Option<f64>,
    /// The plant file --scale starts from; default: the paper's actuator (Table 1).
    #[arg(long, value_name = "FILE.toml", requires = "scale")]
    plant: Option<PathBuf>,
    /// Where to write: the plant file (default: standard output), or the zoo's folder.
    #[arg(long, value_name = "FILE.toml|DIR")]
    out: Option<PathBuf>,
}

/// What the file is and how it is read, above the parameters.
const HEADER: &str = "\
# hydraulic-qft plant file: the uncertainty box of the hydraulic force actuator (the paper's
# Table 1). One table per parameter, all ten present, SI units: `unit` must be the one shown.
# `nominal` is the design plant; `min` and `max` bound the plant set the design must hold for
# (the grid takes min, nominal and max of each parameter: 3^10 plants). Use it with
# `qft design --plant FILE`, `qft analyze --plant FILE` or `qft all --plant FILE`.

";

/// The plant file of `uncertainty`, with the header saying how it is read.
pub fn plant_file(uncertainty: &UncertaintyBox) -> String {
    format!("{HEADER}{}", uncertainty.to_toml())
}

/// The ranges of `uncertainty` as JSON, `{name: {nominal, min, max, unit}}` (the Python
/// package's `Plant.parameters`, `qft serve`'s session).
pub fn ranges_json(uncertainty: &UncertaintyBox) -> serde_json::Value {
    let ranges = Param::ALL.iter().map(|&p| {
        let r = uncertainty.range(p);
        (p.name().to_string(), serde_json::json!({"nominal": r.nominal, "min": r.min, "max": r.max, "unit": p.unit()}))
    });
    serde_json::Value::Object(ranges.collect())
}

pub fn run(args: &Args) -> Result<Exit, CommandError> {
    if let (Some(n), Some(dir)) = (args.zoo, &args.out) {
        return write_zoo(n as usize, args.seed, dir);
    }
    let text = match args.scale {
        Some(scale) => {
            let from = args.plant.as_ref().map_or("the paper's actuator".into(), |p| p.display().to_string());
            let scaled = uncertainty(args.plant.as_deref())?.scaled(scale).map_err(|e| InputError::PlantFile {
                path: format!("{from} scaled by {scale}"),
                source: Box::new(e),
            })?;
            format!(
                "# qft plant --scale {scale}: {from} with every range scaled by {scale} about its nominal\n{}",
                plant_file(&scaled)
            )
        }
        None => plant_file(&UncertaintyBox::paper()),
    };
    match &args.out {
        Some(path) => write_atomic(path, |w| w.write_all(text.as_bytes()))?,
        None => print!("{text}"),
    }
    Ok(Exit::Success)
}

/// The zoo's plant files and `zoo.json` (`[{file, size, spread}]`) into `dir`.
fn write_zoo(n: usize, seed: u64, dir: &std::path::Path) -> Result<Exit, CommandError> {
    std::fs::create_dir_all(dir).map_err(crate::write::output::write_error(dir))?;
    let boxes = models::plant::zoo::zoo(n, seed);
    let header = format!("# qft plant --zoo {n} --seed {seed}: a box of the zoo (models::plant::zoo)\n");
    let mut list = Vec::new();
    for b in &boxes {
        let file = format!("{}.toml", b.name);
        let text = format!("{header}# size {:.4}, spread {:.4}\n{}", b.size, b.spread, plant_file(&b.uncertainty));
        write_atomic(&dir.join(&file), |w| w.write_all(text.as_bytes()))?;
        list.push(serde_json::json!({"file": file, "size": b.size, "spread": b.spread}));
    }
    let json = serde_json::to_string_pretty(&list).expect("the zoo's list serialises");
    write_atomic(&dir.join("zoo.json"), |w| writeln!(w, "{json}"))?;
    eprintln!("qft: {n} plant files of the zoo (seed {seed}) in {}", dir.display());
    Ok(Exit::Success)
}
