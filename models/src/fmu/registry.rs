//! The registry of the FMUs: one table, [`FMUS`], with per model its identifier, the cdylib that
//! carries it, the resource file it is made from, its documentation and how to build its
//! description and a running instance. The cdylibs' GUID dispatch ([`plant_factory`],
//! [`controller_factory`]), `qft export fmu`, the FMU documentation, `qft all`'s outputs and the
//! tests all iterate over it.
//!
//! Adding a fifth FMU: write its model file (a type implementing [`FmuModel`]), add one line to
//! [`FMUS`], and give it its test (see the README's "Where to change what").

use std::path::Path;

use super::model::{Binary, FmuModel, Source, Sources};
use crate::fmi2::info::ModelInfo;
use crate::fmi2::instance::Model;
use crate::fmu::actuator_linear::ActuatorLinear;
use crate::fmu::actuator_nonlinear::ActuatorNonlinear;
use crate::fmu::force_reference::ForceReference;
use crate::fmu::qft_controller::QftController;

/// One row of the registry: a model with its generic parts made plain.
pub struct Entry {
    pub identifier: &'static str,
    pub binary: Binary,
    /// The file under `resources/` the binary reads.
    pub resource: Option<&'static str>,
    pub summary: &'static str,
    pub equations: &'static str,
    /// The model description for an export.
    pub info: fn(&Sources) -> ModelInfo,
    /// The text of [`Entry::resource`] for an export.
    pub resource_text: fn(&Sources) -> Option<String>,
    /// The description and a fresh instance, from the unpacked FMU's resource folder.
    pub instantiate: fn(Option<&Path>) -> Result<(ModelInfo, Box<dyn Model>), String>,
}

impl Entry {
    const fn of<M: FmuModel>() -> Entry {
        Entry {
            identifier: M::IDENTIFIER,
            binary: M::BINARY,
            resource: M::Source::FILE,
            summary: M::SUMMARY,
            equations: M::EQUATIONS,
            info: |s| M::info(M::Source::of(s)),
            resource_text: |s| M::Source::FILE.map(|_| M::Source::of(s).text()),
            instantiate: |resources| {
                let source = M::Source::load(resources)?;
                Ok((M::info(&source), Box::new(M::new(&source))))
            },
        }
    }
}

/// Every FMU the project ships, in the order `qft export fmu` writes them.
pub const FMUS: [Entry; 4] = [
    Entry::of::<ActuatorLinear>(),
    Entry::of::<ActuatorNonlinear>(),
    Entry::of::<QftController>(),
    Entry::of::<ForceReference>(),
];

/// The registry's entry for `identifier`.
pub fn entry(identifier: &str) -> Option<&'static Entry> {
    FMUS.iter().find(|e| e.identifier == identifier)
}

/// The model of `binary` whose GUID is `guid`, built from the unpacked FMU's resources.
fn instantiate(binary: Binary, guid: &str, resources: Option<&Path>) -> Result<(ModelInfo, Box<dyn Model>), String> {
    let mut tried = Vec::new();
    for entry in FMUS.iter().filter(|e| e.binary == binary) {
        match (entry.instantiate)(resources) {
            Ok((info, model)) if info.guid() == guid => return Ok((info, model)),
            Ok((info, _)) => tried.push(format!("{}'s {}", entry.identifier, info.guid())),
            Err(e) => tried.push(format!("{} ({e})", entry.identifier)),
        }
    }
    Err(format!(
        "GUID {guid} is none of {} for these resources: modelDescription.xml and the binary come from different \
         exports",
        tried.join(", ")
    ))
}

/// The factory of the `fmu-plant` binary (see [`crate::fmi2::abi`]'s `Factory`).
pub fn plant_factory(guid: &str, resources: Option<&Path>) -> Result<(ModelInfo, Box<dyn Model>), String> {
    instantiate(Binary::Plant, guid, resources)
}

/// The factory of the `fmu-controller` binary.
pub fn controller_factory(guid: &str, resources: Option<&Path>) -> Result<(ModelInfo, Box<dyn Model>), String> {
    instantiate(Binary::Controller, guid, resources)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::UncertaintyBox;
    use crate::qft::design::Design;

    fn sources() -> (UncertaintyBox, Design) {
        (UncertaintyBox::paper(), Design::paper())
    }

    #[test]
    fn identifiers_are_the_model_descriptions_and_unique() {
        let (actuator, design) = sources();
        let s = Sources { actuator: &actuator, design: &design };
        for (i, e) in FMUS.iter().enumerate() {
            let info = (e.info)(&s);
            assert_eq!((info.model_identifier, info.model_name), (e.identifier, e.identifier));
            assert!(FMUS[..i].iter().all(|o| o.identifier != e.identifier), "{} twice", e.identifier);
        }
    }

    #[test]
    fn each_binary_instantiates_its_models_by_guid_and_refuses_the_others() {
        let (actuator, design) = sources();
        let s = Sources { actuator: &actuator, design: &design };
        let dir = std::env::temp_dir().join(format!("qft-registry-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for e in &FMUS {
            if let (Some(file), Some(text)) = (e.resource, (e.resource_text)(&s)) {
                std::fs::write(dir.join(file), text).unwrap();
            }
        }
        for e in &FMUS {
            let guid = (e.info)(&s).guid();
            let factory = |binary| match binary {
                Binary::Plant => plant_factory(&guid, Some(&dir)),
                Binary::Controller => controller_factory(&guid, Some(&dir)),
            };
            let other = if e.binary == Binary::Plant { Binary::Controller } else { Binary::Plant };
            let (info, _) = factory(e.binary).unwrap_or_else(|m| panic!("{}: {m}", e.identifier));
            assert_eq!(info.model_identifier, e.identifier);
            let refused = factory(other).err().expect("the other binary refuses the GUID");
            assert!(refused.contains("different exports"), "{refused}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
