//! The closed loop as SSP 1.0 systems, `ClosedLoop.ssp` (linear plant) and
//! `ClosedLoopNonlinear.ssp` (nonlinear plant).
//!
//! Each is a zip holding `SystemStructure.ssd`, one parameter set per component under
//! `resources/` (`reference.ssv`, `controller.ssv`, `plant.ssv`) and the FMUs of [`export_fmus`]
//! its system runs. The system has three components, `reference` (ForceReference), `controller`
//! (QftController) and `plant` (ActuatorLinear or ActuatorNonlinear), wired
//! `reference.r -> controller.r`, `controller.u -> plant.V`, `plant.F -> controller.y`. Every
//! input and output of an FMU is a connector with its unit.
//!
//! - Parameters: each component's `ssd:ParameterBinding` references its SSV by `source`; the SSV
//!   (`ssv:ParameterSet` with its `ssv:Units`) binds every parameter of the FMU to the export's
//!   value (the design's coefficients and limits, the plant's parameters, a 1000 N reference step
//!   at t = 0), by the FMU's own variable names. The FMUs' start values carry the same values, so a
//!   tool that ignores ParameterBindings (fmpy) runs the same system; one that applies them
//!   (libcosim, OMSimulator) runs another design when `resources/controller.ssv` is replaced.
//! - Geometry, from the one table [`LAYOUT`] that the report's diagram of the system is drawn
//!   from too: `ssd:ElementGeometry` for the components (left to right: reference, controller,
//!   plant), `ssd:ConnectorGeometry` for every connector (inputs on the left edge, outputs on the
//!   right), and `ssd:ConnectionGeometry` waypoints that route the feedback wire below.
//! - Experiment: `ssd:DefaultExperiment` from 0 to 3 s, and each master's own fixed step of 1 ms:
//!   OMSimulator's `oms:FixedStepMaster` in an `org.openmodelica` annotation of the system and the
//!   Open Simulation Platform's `osp:FixedStepAlgorithm` in a `com.opensimulationplatform`
//!   annotation of the default experiment (see [`system_structure`] for where each tool reads it).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use models::fmi2::info::{Causality, ModelInfo, UNITS, Unit, Variable};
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
use super::svg::{Block, Diagram, Port};

const SSD_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
/// The namespace OMSimulator writes for its annotations (it matches the `oms:` prefix by name).
const OMS_NS: &str = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";
/// The namespace of libcosim's `OSPAnnotations.xsd` (it matches the `osp:` prefix by name).
const OSP_NS: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";

/// Simulated time of the DefaultExperiment, s.
const STOP_TIME: f64 = 3.0;
/// The communication step the masters' annotations ask for, s.
pub const STEP_SIZE: f64 = 1e-3;
/// OMSimulator's tolerances for its fixed-step master (used only by its variable-step parts).
const OMS_TOLERANCE: f64 = 1e-4;

/// A component's box on the system canvas: lower-left `(x1, y1)` and upper-right `(x2, y2)`,
/// x to the right and y up (SSP's `ElementGeometry` convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementPlace {
    pub element: &'static str,
    pub x1: f64,
    pub y1: f64,
    pub x2: f64,
    pub y2: f64,
}

/// A connector's place on its component's box, in fractions of it: (0, 0) the lower-left corner,
/// (1, 1) the upper-right (SSP's `ConnectorGeometry`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConnectorPlace {
    pub element: &'static str,
    pub connector: &'static str,
    pub x: f64,
    pub y: f64,
}

/// A connection from an output to an input, with the waypoints between its ends on the canvas
/// (SSP's `ConnectionGeometry`; none for a straight wire).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wire {
    pub start: (&'static str, &'static str),
    pub end: (&'static str, &'static str),
    pub via: &'static [(f64, f64)],
}

/// How the system is drawn: the boxes, the connectors on them and the wires.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub elements: &'static [ElementPlace],
    /// Every connector of both plants (the linear plant has only V, F and x of the plant's).
    pub connectors: &'static [ConnectorPlace],
    /// The connections of the loop, in the order the SSD lists them.
    pub wires: &'static [Wire],
}

const fn place(element: &'static str, x1: f64, y1: f64, x2: f64, y2: f64) -> ElementPlace {
    ElementPlace { element, x1, y1, x2, y2 }
}

const fn at(element: &'static str, connector: &'static str, x: f64, y: f64) -> ConnectorPlace {
    ConnectorPlace { element, connector, x, y }
}

/// The one geometry of the closed loop: the SSD's ElementGeometry, ConnectorGeometry and
/// ConnectionGeometry are written from it, and the report draws its diagram of the system from it.
/// Left to right: reference, controller, plant; the feedback `plant.F -> controller.y` leaves the
/// plant to the right, runs below the boxes and enters the controller from the left.
pub const LAYOUT: Layout = Layout {
    elements: &[
        place("reference", -110.0, -5.0, -60.0, 25.0),
        place("controller", -30.0, -20.0, 20.0, 20.0),
        place("plant", 50.0, -20.0, 100.0, 20.0),
    ],
    connectors: &[
        at("reference", "r", 1.0, 0.5),
        at("controller", "r", 0.0, 0.75),
        at("controller", "y", 0.0, 0.25),
        at("controller", "u", 1.0, 0.5),
        at("plant", "V", 0.0, 0.5),
        at("plant", "x", 1.0, 0.875),
        at("plant", "xsp", 1.0, 0.75),
        at("plant", "F", 1.0, 0.5),
        at("plant", "F_contact", 1.0, 0.375),
        at("plant", "Pi", 1.0, 0.25),
        at("plant", "Po", 1.0, 0.125),
    ],
    wires: &[
        Wire { start: ("reference", "r"), end: ("controller", "r"), via: &[] },
        Wire { start: ("controller", "u"), end: ("plant", "V"), via: &[] },
        Wire {
            start: ("plant", "F"),
            end: ("controller", "y"),
            via: &[(110.0, 0.0), (110.0, -35.0), (-45.0, -35.0), (-45.0, -10.0)],
        },
    ],
};

impl Layout {
    /// The box of `element`.
    pub fn element(&self, element: &str) -> Option<&ElementPlace> {
        self.elements.iter().find(|e| e.element == element)
    }

    /// The place of `element.connector` on its box.
    pub fn connector(&self, element: &str, connector: &str) -> Option<&ConnectorPlace> {
        self.connectors.iter().find(|c| c.element == element && c.connector == connector)
    }

    /// Where `element.connector` is on the canvas.
    pub fn point(&self, element: &str, connector: &str) -> Option<(f64, f64)> {
        let e = self.element(element)?;
        let c = self.connector(element, connector)?;
        Some((e.x1 + c.x * (e.x2 - e.x1), e.y1 + c.y * (e.y2 - e.y1)))
    }

    /// The polyline of `wire` on the canvas: its start connector, the waypoints, its end connector.
    pub fn route(&self, wire: &Wire) -> Option<Vec<(f64, f64)>> {
        let start = self.point(wire.start.0, wire.start.1)?;
        let end = self.point(wire.end.0, wire.end.1)?;
        Some(std::iter::once(start).chain(wire.via.iter().copied()).chain(std::iter::once(end)).collect())
    }
}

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
        let components = components(design, uncertainty, plant);
        let sets: Vec<(String, String)> =
            components.iter().filter_map(|c| Some((parameter_source(c)?, parameter_set(c, plant)?))).collect();
        // Only the FMUs the system runs: the other plant's stays out.
        let used = components.map(|c| format!("{}.fmu", c.info.model_identifier));
        let own: Vec<PathBuf> = fmus
            .iter()
            .filter(|f| f.file_name().is_some_and(|n| used.iter().any(|u| n == u.as_str())))
            .cloned()
            .collect();
        write_archive(&staged.path().join(plant.file_name()), &ssd, &sets, &own)
            .map_err(write_error(&out.join(plant.file_name())))?;
    }
    staged.publish(&plants.map(LoopPlant::file_name))?;
    Ok(plants.map(|plant| out.join(plant.file_name())).to_vec())
}

/// The zip: `SystemStructure.ssd` first, then the parameter sets (`(path in the zip, text)`), then
/// `resources/<name>.fmu` for each FMU.
fn write_archive(path: &Path, ssd: &str, sets: &[(String, String)], fmus: &[PathBuf]) -> std::io::Result<()> {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path)?);
    let deflated = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file("SystemStructure.ssd", deflated.unix_permissions(0o644))?;
    zip.write_all(ssd.as_bytes())?;
    for (name, text) in sets {
        zip.start_file(name.as_str(), deflated.unix_permissions(0o644))?;
        zip.write_all(text.as_bytes())?;
    }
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

/// Numbers separated by spaces (an `xs:list` of doubles).
fn nums(xs: impl Iterator<Item = f64>) -> String {
    xs.map(num).collect::<Vec<_>>().join(" ")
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

/// A writer of an indented XML document, its declaration written.
fn document() -> W {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).expect("writing to memory");
    w
}

fn text(w: W) -> String {
    String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8")
}

fn generator() -> String {
    format!("hydraulic-qft {}", env!("CARGO_PKG_VERSION"))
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

impl Component {
    /// The FMU's inputs and outputs: the component's connectors.
    fn connectors(&self) -> impl Iterator<Item = &Variable> {
        self.info.variables.iter().filter(|v| matches!(v.causality, Causality::Input | Causality::Output))
    }

    fn parameters(&self) -> Vec<&Variable> {
        self.info.variables.iter().filter(|v| v.causality == Causality::Parameter).collect()
    }

    fn place(&self) -> &'static ElementPlace {
        LAYOUT.element(self.name).unwrap_or_else(|| panic!("LAYOUT places no element {}", self.name))
    }

    fn connector_place(&self, connector: &str) -> &'static ConnectorPlace {
        LAYOUT
            .connector(self.name, connector)
            .unwrap_or_else(|| panic!("LAYOUT places no connector {}.{connector}", self.name))
    }
}

/// Where the component's parameter set lies in the archive (and the binding's `source`), if it
/// has parameters.
fn parameter_source(c: &Component) -> Option<String> {
    (!c.parameters().is_empty()).then(|| format!("resources/{}.ssv", c.name))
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

/// The component's SSV: an `ssv:ParameterSet` binding every parameter of its FMU to its value in
/// the export, by the FMU's variable name, with the units it uses. `None` without parameters.
/// Every set of a system has the system's name: SSP engines that apply parameter sets by name,
/// one name at a time, then apply all of them together.
fn parameter_set(c: &Component, plant: LoopPlant) -> Option<String> {
    let parameters = c.parameters();
    if parameters.is_empty() {
        return None;
    }
    let mut w = document();
    let name = plant.system_name();
    let description = format!("parameters of {} ({}.fmu) in {}", c.name, c.info.model_identifier, plant.file_name());
    open(
        &mut w,
        "ssv:ParameterSet",
        &[
            ("xmlns:ssv", SSV_NS),
            ("xmlns:ssc", SSC_NS),
            ("version", "1.0"),
            ("name", name),
            ("description", &description),
            ("generationTool", &generator()),
        ],
    );
    open(&mut w, "ssv:Parameters", &[]);
    for v in &parameters {
        open(&mut w, "ssv:Parameter", &[("name", &v.name), ("description", &v.description)]);
        let value = num(v.start.expect("parameters have start values"));
        match v.unit {
            Some(unit) => empty(&mut w, "ssv:Real", &[("value", &value), ("unit", unit)]),
            None => empty(&mut w, "ssv:Real", &[("value", &value)]),
        }
        close(&mut w, "ssv:Parameter");
    }
    close(&mut w, "ssv:Parameters");
    let used: Vec<&str> = parameters.iter().filter_map(|v| v.unit).collect();
    units(&mut w, "ssv:Units", &used);
    close(&mut w, "ssv:ParameterSet");
    Some(text(w))
}

/// The component element: connectors for every input and output with their place on the box,
/// the box, and the binding of its parameter set.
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
    for v in c.connectors() {
        open(w, "ssd:Connector", &[("name", &v.name), ("kind", v.causality.as_str()), ("description", &v.description)]);
        match v.unit {
            Some(unit) => empty(w, "ssc:Real", &[("unit", unit)]),
            None => empty(w, "ssc:Real", &[]),
        }
        let p = c.connector_place(&v.name);
        empty(w, "ssd:ConnectorGeometry", &[("x", &num(p.x)), ("y", &num(p.y))]);
        close(w, "ssd:Connector");
    }
    close(w, "ssd:Connectors");
    let e = c.place();
    let corners = [e.x1, e.y1, e.x2, e.y2].map(num);
    empty(
        w,
        "ssd:ElementGeometry",
        &[("x1", &corners[0]), ("y1", &corners[1]), ("x2", &corners[2]), ("y2", &corners[3])],
    );
    if let Some(ssv) = parameter_source(c) {
        open(w, "ssd:ParameterBindings", &[]);
        empty(w, "ssd:ParameterBinding", &[("type", "application/x-ssp-parameter-set"), ("source", &ssv)]);
        close(w, "ssd:ParameterBindings");
    }
    close(w, "ssd:Component");
}

/// The connections of [`LAYOUT`], with the waypoints of those that bend.
fn connections(w: &mut W) {
    open(w, "ssd:Connections", &[]);
    for wire in LAYOUT.wires {
        let ((from, out), (to, input)) = (wire.start, wire.end);
        let attrs = [("startElement", from), ("startConnector", out), ("endElement", to), ("endConnector", input)];
        if wire.via.is_empty() {
            empty(w, "ssd:Connection", &attrs);
        } else {
            open(w, "ssd:Connection", &attrs);
            let xs = nums(wire.via.iter().map(|p| p.0));
            let ys = nums(wire.via.iter().map(|p| p.1));
            empty(w, "ssd:ConnectionGeometry", &[("pointsX", &xs), ("pointsY", &ys)]);
            close(w, "ssd:Connection");
        }
    }
    close(w, "ssd:Connections");
}

/// `ssd:Annotations` holding one `ssc:Annotation` of `kind`, its content written by `content`.
fn annotation(w: &mut W, kind: &str, content: impl FnOnce(&mut W)) {
    open(w, "ssd:Annotations", &[]);
    open(w, "ssc:Annotation", &[("type", kind)]);
    content(w);
    close(w, "ssc:Annotation");
    close(w, "ssd:Annotations");
}

/// `SystemStructure.ssd` of the closed loop with `plant`.
///
/// The step-size annotations, as each master reads them (element and attribute names are
/// matched literally, prefixes included, and neither tool tolerates much else):
/// - OMSimulator 3.0.0 (`src/OMSimulatorLib/Model.cpp`, `Model::getSystemType` and
///   `getSystemTypeHelper`) decides the system's type from the first `ssc:Annotation` of the
///   `ssd:System`'s `ssd:Annotations` whose `type` is `org.openmodelica`: its
///   `oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster` with a non-empty `description`
///   makes it a weakly coupled (co-simulation) system; without it the import fails. Then
///   `SystemWC::importFromSSD_SimulationInformation` (`SystemWC.cpp`) reads `stepSize`,
///   `absoluteTolerance` and `relativeTolerance` from it and the solver from `description`
///   (`oms-ma`, its fixed-step master). Its component import (`ComponentFMUCS::NewComponent`)
///   rejects any child of `ssd:Component` other than Connectors, ElementGeometry and
///   ParameterBindings, and `System::importFromSnapshot` any unknown child of `ssd:System` (so no
///   `ssd:SystemGeometry` here). Its command line (`oms_RunFile` in `OMSimulator.cpp`) sets the
///   start and stop time of an imported SSP from its own flags (0 to 1 s unless `--stopTime` is
///   given) over the DefaultExperiment it has read.
/// - libcosim (`src/cosim/ssp/ssp_parser.cpp`, the `ssp_parser` constructor) reads
///   `ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation[@type="com.opensimulationplatform"]/
///   osp:Algorithm/osp:FixedStepAlgorithm@baseStepSize` (libcosim's `OSPAnnotations.xsd`) and runs
///   its fixed-step algorithm at it unless the caller gives a step size. It iterates every child of
///   `osp:Algorithm` as an algorithm, so that element carries no attribute (the `osp` namespace is
///   declared on the root).
pub fn system_structure(design: &Design, uncertainty: &UncertaintyBox, plant: LoopPlant) -> String {
    let components = components(design, uncertainty, plant);
    let mut w = document();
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
            ("xmlns:oms", OMS_NS),
            ("xmlns:osp", OSP_NS),
            ("version", "1.0"),
            ("name", plant.system_name()),
            ("description", description),
            ("generationTool", &generator()),
        ],
    );
    open(&mut w, "ssd:System", &[("name", plant.system_name()), ("description", description)]);
    open(&mut w, "ssd:Elements", &[]);
    for c in &components {
        component(&mut w, c);
    }
    close(&mut w, "ssd:Elements");
    connections(&mut w);
    let step = num(STEP_SIZE);
    let tolerance = num(OMS_TOLERANCE);
    annotation(&mut w, "org.openmodelica", |w| {
        open(w, "oms:Annotations", &[]);
        open(w, "oms:SimulationInformation", &[]);
        empty(
            w,
            "oms:FixedStepMaster",
            &[
                ("description", "oms-ma"),
                ("stepSize", &step),
                ("absoluteTolerance", &tolerance),
                ("relativeTolerance", &tolerance),
            ],
        );
        close(w, "oms:SimulationInformation");
        close(w, "oms:Annotations");
    });
    close(&mut w, "ssd:System");
    let used: Vec<&str> = components.iter().flat_map(|c| c.info.variables.iter().filter_map(|v| v.unit)).collect();
    units(&mut w, "ssd:Units", &used);
    open(&mut w, "ssd:DefaultExperiment", &[("startTime", "0.0"), ("stopTime", &num(STOP_TIME))]);
    annotation(&mut w, "com.opensimulationplatform", |w| {
        open(w, "osp:Algorithm", &[]);
        empty(w, "osp:FixedStepAlgorithm", &[("baseStepSize", &step)]);
        close(w, "osp:Algorithm");
    });
    close(&mut w, "ssd:DefaultExperiment");
    close(&mut w, "ssd:SystemStructureDescription");
    text(w)
}

/// The system with `plant` as a block diagram drawn from [`LAYOUT`]: each component's box with
/// its name and FMU, a dot for each connector, the wires.
pub fn system_diagram(design: &Design, uncertainty: &UncertaintyBox, plant: LoopPlant) -> Diagram {
    let components = components(design, uncertainty, plant);
    let blocks = components
        .iter()
        .map(|c| {
            let e = c.place();
            Block {
                corners: ((e.x1, e.y1), (e.x2, e.y2)),
                name: c.name.to_string(),
                detail: format!("{}.fmu", c.info.model_identifier),
            }
        })
        .collect();
    let ports = components
        .iter()
        .flat_map(|c| {
            c.connectors().map(move |v| Port {
                at: LAYOUT.point(c.name, &v.name).expect("every connector is placed"),
                label: v.name.clone(),
                input: v.causality == Causality::Input,
            })
        })
        .collect();
    let wires = LAYOUT.wires.iter().map(|wire| LAYOUT.route(wire).expect("the wires join placed connectors")).collect();
    Diagram {
        title: format!("{} (SSP 1.0): {}", plant.file_name(), components.map(|c| c.name).join(", ")),
        blocks,
        ports,
        wires,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set_of(plant: LoopPlant, component: &str) -> String {
        let d = Design::paper();
        let components = components(&d, &UncertaintyBox::paper(), plant);
        let c = components.iter().find(|c| c.name == component).expect("a component of the loop");
        parameter_set(c, plant).expect("the component has parameters")
    }

    #[test]
    fn the_ssd_wires_the_loop_and_binds_the_parameter_sets() {
        let d = Design::paper();
        let ssd = system_structure(&d, &UncertaintyBox::paper(), LoopPlant::Linear);
        for c in [
            r#"startElement="reference" startConnector="r" endElement="controller" endConnector="r""#,
            r#"startElement="controller" startConnector="u" endElement="plant" endConnector="V""#,
            r#"startElement="plant" startConnector="F" endElement="controller" endConnector="y""#,
            r#"source="resources/ActuatorLinear.fmu""#,
            r#"<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/reference.ssv"/>"#,
            r#"<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/controller.ssv"/>"#,
            r#"<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/plant.ssv"/>"#,
            r#"<ssd:DefaultExperiment startTime="0.0" stopTime="3.0">"#,
        ] {
            assert!(ssd.contains(c), "{c} missing from\n{ssd}");
        }
        assert!(!ssd.contains("<ssd:ParameterValues") && !ssd.contains("<ssv:Parameter "), "inline values:\n{ssd}");
        let reference = set_of(LoopPlant::Linear, "reference");
        assert!(reference.contains(r#"<ssv:Parameter name="step_height" description="height of the step">"#));
        assert!(reference.contains(r#"<ssv:Real value="1000.0" unit="N"/>"#));
        let controller = set_of(LoopPlant::Linear, "controller");
        let k1 = num(d.controller.num.coeffs()[0]);
        assert!(controller.contains(r#"<ssv:Parameter name="K_num[1]""#) && controller.contains(&k1));
        assert!(controller.contains(r#"<ssc:Unit name="V">"#), "the set declares its units:\n{controller}");
        let nonlinear = system_structure(&d, &UncertaintyBox::paper(), LoopPlant::Nonlinear);
        assert!(nonlinear.contains(r#"source="resources/ActuatorNonlinear.fmu""#));
        assert!(set_of(LoopPlant::Nonlinear, "plant").contains(r#"<ssv:Parameter name="beta""#));
    }

    #[test]
    fn elements_come_in_schema_order() {
        let ssd = system_structure(&Design::paper(), &UncertaintyBox::paper(), LoopPlant::Linear);
        let order = [
            "<ssd:System ",
            "<ssd:Elements>",
            "<ssc:Real unit=\"N\"/>",
            "<ssd:ConnectorGeometry",
            "<ssd:ElementGeometry",
            "<ssd:ParameterBindings>",
            "<ssd:Connections>",
            "<ssd:ConnectionGeometry",
            "<ssc:Annotation type=\"org.openmodelica\">",
            "</ssd:System>",
            "<ssd:Units>",
            "<ssd:DefaultExperiment",
            "<ssc:Annotation type=\"com.opensimulationplatform\">",
        ];
        let at: Vec<usize> = order.iter().map(|e| ssd.find(e).unwrap_or_else(|| panic!("{e} missing"))).collect();
        assert!(at.windows(2).all(|p| p[0] < p[1]), "{at:?}");
        let set = set_of(LoopPlant::Linear, "controller");
        let order = ["<ssv:ParameterSet ", "<ssv:Parameters>", "</ssv:Parameters>", "<ssv:Units>"];
        let at: Vec<usize> = order.iter().map(|e| set.find(e).unwrap_or_else(|| panic!("{e} missing"))).collect();
        assert!(at.windows(2).all(|p| p[0] < p[1]), "{at:?}");
    }

    #[test]
    fn the_masters_step_size_annotations_say_one_millisecond() {
        let ssd = system_structure(&Design::paper(), &UncertaintyBox::paper(), LoopPlant::Nonlinear);
        assert!(ssd.contains(
            r#"<oms:FixedStepMaster description="oms-ma" stepSize="0.001" absoluteTolerance="0.0001" relativeTolerance="0.0001"/>"#
        ));
        assert!(ssd.contains("<osp:Algorithm>") && ssd.contains(r#"<osp:FixedStepAlgorithm baseStepSize="0.001"/>"#));
        assert!(ssd.contains(&format!(r#"xmlns:oms="{OMS_NS}""#)) && ssd.contains(&format!(r#"xmlns:osp="{OSP_NS}""#)));
    }

    #[test]
    fn the_layout_places_every_component_and_connector_of_both_loops() {
        let d = Design::paper();
        for plant in LoopPlant::ALL {
            let components = components(&d, &UncertaintyBox::paper(), plant);
            for c in &components {
                let e = c.place();
                assert!(e.x1 < e.x2 && e.y1 < e.y2, "{e:?}");
                for v in c.connectors() {
                    let p = c.connector_place(&v.name);
                    // Inputs on the left edge, outputs on the right.
                    let edge = if v.causality == Causality::Input { 0.0 } else { 1.0 };
                    assert!(p.x == edge && (0.0..=1.0).contains(&p.y), "{p:?}");
                }
            }
            let ssd = system_structure(&d, &UncertaintyBox::paper(), plant);
            let n = components.iter().map(|c| c.connectors().count()).sum::<usize>();
            assert_eq!(ssd.matches("<ssd:ConnectorGeometry").count(), n);
            assert_eq!(ssd.matches("<ssd:ElementGeometry").count(), 3);
        }
        // Left to right, and each wire from an output to an input of the loop.
        let x: Vec<f64> = LAYOUT.elements.iter().map(|e| e.x1).collect();
        assert!(x.windows(2).all(|p| p[0] < p[1]), "{x:?}");
        for wire in LAYOUT.wires {
            let route = LAYOUT.route(wire).expect("placed ends");
            assert_eq!(LAYOUT.connector(wire.start.0, wire.start.1).map(|c| c.x), Some(1.0));
            assert_eq!(LAYOUT.connector(wire.end.0, wire.end.1).map(|c| c.x), Some(0.0));
            // Every segment is horizontal or vertical.
            assert!(route.windows(2).all(|s| s[0].0 == s[1].0 || s[0].1 == s[1].1), "{route:?}");
        }
        let ssd = system_structure(&d, &UncertaintyBox::paper(), LoopPlant::Linear);
        assert!(ssd.contains(r#"<ssd:ElementGeometry x1="-30.0" y1="-20.0" x2="20.0" y2="20.0"/>"#), "{ssd}");
        assert!(ssd.contains(
            r#"<ssd:ConnectionGeometry pointsX="110.0 110.0 -45.0 -45.0" pointsY="0.0 -35.0 -35.0 -10.0"/>"#
        ));
    }

    #[test]
    fn the_diagram_draws_the_layout() {
        let diagram = system_diagram(&Design::paper(), &UncertaintyBox::paper(), LoopPlant::Linear);
        let names: Vec<&str> = diagram.blocks.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["reference", "controller", "plant"]);
        assert_eq!(diagram.blocks[2].detail, "ActuatorLinear.fmu");
        // r; r, y, u; V, F, x.
        assert_eq!(diagram.ports.len(), 7);
        assert_eq!(diagram.wires.len(), 3);
        assert_eq!(diagram.wires[2].first(), Some(&(100.0, 0.0)));
        assert_eq!(diagram.wires[2].last(), Some(&(-30.0, -10.0)));
    }
}
