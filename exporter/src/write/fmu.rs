//! The FMUs of a design (every one of the registry, `models::fmu::FMUS`), as zip files with `modelDescription.xml`, the binary under
//! `binaries/linux64/<modelIdentifier>.so`, `documentation/index.html` and the resource the
//! binary reads (`plant.toml` or `design.json`).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use models::fmu::{Binary, Entry, FMUS, Sources};
use models::plant::UncertaintyBox;
use models::qft::design::Design;
use zip::write::SimpleFileOptions;

use super::fmudoc::index_html;
use super::modeldesc::model_description;
use super::output::{WriteError, write_atomic, write_error};

/// Writes every FMU of the registry ([`FMUS`]: the two actuators, the controller and the reference
/// source of the closed-loop systems) into `out`, in the registry's order.
pub fn export_fmus(design: &Design, uncertainty: &UncertaintyBox, out: &Path) -> Result<Vec<PathBuf>, WriteError> {
    std::fs::create_dir_all(out).map_err(write_error(out))?;
    // Every binary first, so that a failed build leaves no FMU written.
    let libraries: Vec<(Binary, PathBuf)> =
        Binary::ALL.iter().map(|&b| binary(b).map(|so| (b, so))).collect::<Result<_, _>>()?;
    let sources = Sources { uncertainty, design };
    FMUS.iter()
        .map(|entry| {
            let (_, so) = libraries.iter().find(|(b, _)| *b == entry.binary).ok_or_else(|| {
                WriteError::Binaries(format!(
                    "{}: its binary {:?} is not among those built",
                    entry.identifier, entry.binary
                ))
            })?;
            write_fmu(entry, &sources, so, out)
        })
        .collect()
}

/// One FMU, with the resource its binary reads, written atomically ([`write_atomic`]).
fn write_fmu(entry: &Entry, sources: &Sources, so: &Path, out: &Path) -> Result<PathBuf, WriteError> {
    let info = (entry.info)(sources);
    let path = out.join(format!("{}.fmu", info.model_identifier));
    let binary = std::fs::read(so).map_err(write_error(so))?;
    let (xml, doc) = (model_description(&info), index_html(&info, entry.equations, &sources.design.specs.describe()));
    let resource = entry.resource.zip((entry.resource_text)(sources));
    write_atomic(&path, |file| {
        let mut zip = zip::ZipWriter::new(file);
        let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        let mut entries: Vec<(String, &[u8])> = vec![
            ("modelDescription.xml".into(), xml.as_bytes()),
            (format!("binaries/linux64/{}.so", info.model_identifier), &binary),
            ("documentation/index.html".into(), doc.as_bytes()),
        ];
        entries.extend(resource.as_ref().map(|(name, text)| (format!("resources/{name}"), text.as_bytes())));
        for (name, bytes) in entries {
            zip.start_file(name, opts.unix_permissions(0o644))?;
            zip.write_all(bytes)?;
        }
        zip.finish()?;
        Ok(())
    })?;
    Ok(path)
}

/// The release shared library of `binary`: built with cargo when this program runs from its
/// workspace (so the FMU never carries a stale binary), else taken from beside the program.
fn binary(binary: Binary) -> Result<PathBuf, WriteError> {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (crate_name, file_name) = (binary.package(), binary.file_name());
    if workspace.join("Cargo.toml").exists() {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--release", "-q", "-p", crate_name])
            .current_dir(&workspace)
            .status()
            .map_err(|e| WriteError::Binaries(format!("cannot run cargo to build {crate_name}: {e}")))?;
        if !status.success() {
            return Err(WriteError::Binaries(format!("`cargo build --release -p {crate_name}` failed")));
        }
        let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| workspace.join("target"), PathBuf::from);
        return Ok(target.join("release").join(&file_name));
    }
    let beside = std::env::current_exe().ok().and_then(|e| e.parent().map(|d| d.join(&file_name)));
    match beside {
        Some(p) if p.exists() => Ok(p),
        _ => Err(WriteError::Binaries(format!(
            "{file_name} is not beside the qft program; build it with `cargo build --release -p {crate_name}`"
        ))),
    }
}
