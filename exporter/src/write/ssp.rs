//! The closed loop as SSP 1.0 systems, `ClosedLoop.ssp` (linear plant) and
//! `ClosedLoopNonlinear.ssp` (nonlinear plant).
//!
//! Each is a zip holding `SystemStructure.ssd` and, under `resources/`, the FMUs of
//! [`export_fmus`] its system runs. The system has three components, `reference` (ForceReference),
//! `controller` (QftController) and `plant` (ActuatorLinear or ActuatorNonlinear), wired
//! `reference.r -> controller.r`, `controller.u -> plant.V`, `plant.F -> controller.y`. Every
//! input and output of an FMU is a connector with its unit; every parameter is bound to the
//! export's value by an inline `ssv:ParameterSet` (the design's coefficients and limits, the
//! plant's parameters, a 1000 N reference step at t = 0). The FMUs' start values carry the same
//! values, so a tool that ignores ParameterBindings (fmpy) runs the same system; one that applies
//! them (libcosim) can be given another design by editing the SSD alone.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use models::fmi2::info::{Causality, ModelInfo, UNITS, Unit};
use models::fmu::FmuModel;
use models::fmu::actuator_linear::ActuatorLinear;
use models::fmu::actuator_nonlinear::ActuatorNonlinear;
use models::fmu::force_reference::ForceReference;
use models::fmu::qft_controller::QftController;
use models::plant::UncertaintyBox;
use models::qft::design::Design;
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use zip::write::SimpleFileOptions;

use super::fmu::export_fmus;
use super::output::{Staged, WriteError, write_error};

const SSD_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

/// Simulated time of the DefaultExperiment, s.
const STOP_TIME: f64 = 3.0;

/// Which plant closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopPlant {
    Linear,
    Nonlinear,
}

impl LoopPlant {
    /// Both closed loops, in the order they are written.
    pub const ALL: [LoopPlant; 2] = [LoopPlant::Linear, LoopPlant::Nonlinear];

    /// The file name of the system.
    pub fn file_name(self) -> &'static str {
        match self {
            LoopPlant::Linear => "ClosedLoop.ssp",
            LoopPlant::Nonlinear => "ClosedLoopNonlinear.ssp",
        }
    }

    fn system_name(self) -> &'static str {
        match self {
            LoopPlant::Linear => "ClosedLoop",
            LoopPlant::Nonlinear => "ClosedLoopNonlinear",
        }
    }

    fn info(self, uncertainty: &UncertaintyBox) -> ModelInfo {
        match self {
            LoopPlant::Linear => ActuatorLinear::info(uncertainty),
            LoopPlant::Nonlinear => ActuatorNonlinear::info(uncertainty),
        }
    }
}

/// Writes `ClosedLoop.ssp` and `ClosedLoopNonlinear.ssp` into `out`, with the FMUs they hold
/// exported for them.
pub fn export_ssp(design: &Design, uncertainty: &UncertaintyBox, out: &Path) -> Result<Vec<PathBuf>, WriteError> {
    let staged = Staged::new(out, "ssp")?;
    let fmus = export_fmus(design, uncertainty, &staged.path().join("fmus"))?;
    publish_systems(design, uncertainty, &fmus, out, staged)
}

/// Writes both systems into `out` around FMUs already exported for this design and plant (the
/// paths [`export_fmus`] returned; `qft all` passes the ones it wrote).
pub fn write_ssps(
    design: &Design,
    uncertainty: &UncertaintyBox,
    fmus: &[PathBuf],
    out: &Path,
) -> Result<Vec<PathBuf>, WriteError> {
    publish_systems(design, uncertainty, fmus, out, Staged::new(out, "ssp")?)
}

/// Writes both archives into `staged` and publishes them into `out` only when both are complete,
/// so a failure leaves no half-written file.
fn publish_systems(
    design: &Design,
    uncertainty: &UncertaintyBox,
    fmus: &[PathBuf],
    out: &Path,
    staged: Staged,
) -> Result<Vec<PathBuf>, WriteError> {
    let plants = LoopPlant::ALL;
    for plant in plants {
        let ssd = system_structure(design, uncertainty, plant);
        // Only the FMUs the system runs: the other plant's stays out.
        let used = components(design, uncertainty, plant).map(|c| format!("{}.fmu", c.info.model_identifier));
        let own: Vec<PathBuf> = fmus
            .iter()
            .filter(|f| f.file_name().is_some_and(|n| used.iter().any(|u| n == u.as_str())))
            .cloned()
            .collect();
        write_archive(&staged.path().join(plant.file_name()), &ssd, &own)
            .map_err(write_error(&out.join(plant.file_name())))?;
    }
    staged.publish(&plants.map(LoopPlant::file_name))?;
    Ok(plants.map(|plant| out.join(plant.file_name())).to_vec())
}

/// The zip: `SystemStructure.ssd` first, then `resources/<name>.fmu` for each FMU.
fn write_archive(path: &Path, ssd: &str, fmus: &[PathBuf]) -> std::io::Result<()> {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path)?);
    let deflated = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file("SystemStructure.ssd", deflated.unix_permissions(0o644))?;
    zip.write_all(ssd.as_bytes())?;
    // The FMUs are zips already: stored, not compressed again.
    let stored = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for fmu in fmus {
        let name = fmu.file_name().and_then(|n| n.to_str()).expect("FMU file names are ASCII");
        zip.start_file(format!("resources/{name}"), stored.unix_permissions(0o644))?;
        zip.write_all(&std::fs::read(fmu)?)?;
    }
    zip.finish()?;
    Ok(())
}

/// Shortest text that reads back as the same f64.
fn num(x: f64) -> String {
    format!("{x:?}")
}

type W = Writer<Vec<u8>>;

fn start<'a>(name: &'a str, attrs: &[(&str, &str)]) -> BytesStart<'a> {
    let mut e = BytesStart::new(name);
    for &(k, v) in attrs {
        e.push_attribute((k, v));
    }
    e
}

fn empty(w: &mut W, name: &str, attrs: &[(&str, &str)]) {
    w.write_event(Event::Empty(start(name, attrs))).expect("writing to memory");
}

fn open(w: &mut W, name: &str, attrs: &[(&str, &str)]) {
    w.write_event(Event::Start(start(name, attrs))).expect("writing to memory");
}

fn close(w: &mut W, name: &str) {
    w.write_event(Event::End(BytesEnd::new(name))).expect("writing to memory");
}

/// The three components of the system with `plant`.
fn components(design: &Design, uncertainty: &UncertaintyBox, plant: LoopPlant) -> [Component; 3] {
    [
        Component { name: "reference", info: ForceReference::info(&()) },
        Component { name: "controller", info: QftController::info(design) },
        Component { name: "plant", info: plant.info(uncertainty) },
    ]
}

/// One component of the system: its name in the SSD and the FMU it runs.
struct Component {
    name: &'static str,
    info: ModelInfo,
}

/// `<ssc:Units>` or `<ssv:Units>` (`element`) with every unit in `used`, in [`UNITS`] order.
fn units(w: &mut W, element: &str, used: &[&str]) {
    let list: Vec<&Unit> = UNITS.iter().filter(|u| used.contains(&u.name)).collect();
    if list.is_empty() {
        return;
    }
    open(w, element, &[]);
    for u in list {
        open(w, "ssc:Unit", &[("name", u.name)]);
        let exps = [("kg", u.kg), ("m", u.m), ("s", u.s), ("A", u.a)].map(|(k, e)| (k, e.to_string()));
        let attrs: Vec<(&str, &str)> = exps.iter().filter(|(_, e)| e != "0").map(|(k, e)| (*k, e.as_str())).collect();
        empty(w, "ssc:BaseUnit", &attrs);
        close(w, "ssc:Unit");
    }
    close(w, element);
}

/// The component element: connectors for every input and output, and one inline parameter set
/// binding every parameter to its value in the export.
fn component(w: &mut W, c: &Component) {
    let source = format!("resources/{}.fmu", c.info.model_identifier);
    open(
        w,
        "ssd:Component",
        &[
            ("name", c.name),
            ("type", "application/x-fmu-sharedlibrary"),
            ("source", &source),
            ("implementation", "CoSimulation"),
            ("description", &c.info.description),
        ],
    );
    open(w, "ssd:Connectors", &[]);
    for v in c.info.variables.iter().filter(|v| matches!(v.causality, Causality::Input | Causality::Output)) {
        open(w, "ssd:Connector", &[("name", &v.name), ("kind", v.causality.as_str()), ("description", &v.description)]);
        match v.unit {
            Some(unit) => empty(w, "ssc:Real", &[("unit", unit)]),
            None => empty(w, "ssc:Real", &[]),
        }
        close(w, "ssd:Connector");
    }
    close(w, "ssd:Connectors");
    let parameters: Vec<_> = c.info.variables.iter().filter(|v| v.causality == Causality::Parameter).collect();
    if !parameters.is_empty() {
        open(w, "ssd:ParameterBindings", &[]);
        open(w, "ssd:ParameterBinding", &[("type", "application/x-ssp-parameter-set")]);
        open(w, "ssd:ParameterValues", &[]);
        let set_name = format!("{}-parameters", c.name);
        open(w, "ssv:ParameterSet", &[("version", "1.0"), ("name", &set_name)]);
        open(w, "ssv:Parameters", &[]);
        for v in &parameters {
            open(w, "ssv:Parameter", &[("name", &v.name), ("description", &v.description)]);
            let value = num(v.start.expect("parameters have start values"));
            match v.unit {
                Some(unit) => empty(w, "ssv:Real", &[("value", &value), ("unit", unit)]),
                None => empty(w, "ssv:Real", &[("value", &value)]),
            }
            close(w, "ssv:Parameter");
        }
        close(w, "ssv:Parameters");
        let used: Vec<&str> = parameters.iter().filter_map(|v| v.unit).collect();
        units(w, "ssv:Units", &used);
        close(w, "ssv:ParameterSet");
        close(w, "ssd:ParameterValues");
        close(w, "ssd:ParameterBinding");
        close(w, "ssd:ParameterBindings");
    }
    close(w, "ssd:Component");
}

/// `SystemStructure.ssd` of the closed loop with `plant`.
pub fn system_structure(design: &Design, uncertainty: &UncertaintyBox, plant: LoopPlant) -> String {
    let components = components(design, uncertainty, plant);
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).expect("writing to memory");
    let generator = format!("hydraulic-qft {}", env!("CARGO_PKG_VERSION"));
    let description = match plant {
        LoopPlant::Linear => {
            "QFT force control loop: reference step -> prefilter and controller -> linearised actuator G(s)"
        }
        LoopPlant::Nonlinear => {
            "QFT force control loop: reference step -> prefilter and controller -> nonlinear actuator"
        }
    };
    open(
        &mut w,
        "ssd:SystemStructureDescription",
        &[
            ("xmlns:ssd", SSD_NS),
            ("xmlns:ssc", SSC_NS),
            ("xmlns:ssv", SSV_NS),
            ("version", "1.0"),
            ("name", plant.system_name()),
            ("description", description),
            ("generationTool", &generator),
        ],
    );
    open(&mut w, "ssd:System", &[("name", plant.system_name()), ("description", description)]);
    open(&mut w, "ssd:Elements", &[]);
    for c in &components {
        component(&mut w, c);
    }
    close(&mut w, "ssd:Elements");
    open(&mut w, "ssd:Connections", &[]);
    for (from, out, to, input) in
        [("reference", "r", "controller", "r"), ("controller", "u", "plant", "V"), ("plant", "F", "controller", "y")]
    {
        empty(
            &mut w,
            "ssd:Connection",
            &[("startElement", from), ("startConnector", out), ("endElement", to), ("endConnector", input)],
        );
    }
    close(&mut w, "ssd:Connections");
    close(&mut w, "ssd:System");
    let used: Vec<&str> = components.iter().flat_map(|c| c.info.variables.iter().filter_map(|v| v.unit)).collect();
    units(&mut w, "ssd:Units", &used);
    empty(&mut w, "ssd:DefaultExperiment", &[("startTime", "0.0"), ("stopTime", &num(STOP_TIME))]);
    close(&mut w, "ssd:SystemStructureDescription");
    String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ssd_wires_the_loop_and_binds_the_design() {
        let d = Design::paper();
        let ssd = system_structure(&d, &UncertaintyBox::paper(), LoopPlant::Linear);
        for c in [
            r#"startElement="reference" startConnector="r" endElement="controller" endConnector="r""#,
            r#"startElement="controller" startConnector="u" endElement="plant" endConnector="V""#,
            r#"startElement="plant" startConnector="F" endElement="controller" endConnector="y""#,
            r#"source="resources/ActuatorLinear.fmu""#,
            r#"<ssv:Parameter name="step_height" description="height of the step">"#,
            r#"<ssv:Real value="1000.0" unit="N"/>"#,
            r#"<ssd:DefaultExperiment startTime="0.0" stopTime="3.0"/>"#,
        ] {
            assert!(ssd.contains(c), "{c} missing from\n{ssd}");
        }
        let k1 = num(d.controller.num.coeffs()[0]);
        assert!(ssd.contains(r#"<ssv:Parameter name="K_num[1]""#) && ssd.contains(&k1));
        let nonlinear = system_structure(&d, &UncertaintyBox::paper(), LoopPlant::Nonlinear);
        assert!(nonlinear.contains(r#"source="resources/ActuatorNonlinear.fmu""#));
        assert!(nonlinear.contains(r#"<ssv:Parameter name="beta""#));
    }

    #[test]
    fn elements_come_in_schema_order() {
        let ssd = system_structure(&Design::paper(), &UncertaintyBox::paper(), LoopPlant::Linear);
        let order = [
            "<ssd:System ",
            "<ssd:Elements>",
            "<ssd:Connections>",
            "</ssd:System>",
            "<ssd:Units>",
            "<ssd:DefaultExperiment",
        ];
        let at: Vec<usize> = order.iter().map(|e| ssd.find(e).unwrap_or_else(|| panic!("{e} missing"))).collect();
        assert!(at.windows(2).all(|p| p[0] < p[1]), "{at:?}");
    }
}
