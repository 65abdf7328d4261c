//! A minimal FMI 2.0 co-simulation host over the C ABI: what a tool does with an FMU.
//!
//! [`unpack`] the archive, [`Fmu::load`] the unpacked folder (it reads the GUID, the model
//! identifier and the variables from `modelDescription.xml`, `dlopen`s
//! `binaries/linux64/<modelIdentifier>.so` and looks up every FMI 2.0 co-simulation function,
//! [`Api`]), then [`Fmu::instantiate`] with the GUID and the resource location
//! `file://<unpacked>/resources`. No part of it comes from the FMUs' own crates, so `qft
//! campaign` and the end-to-end tests (memory, valgrind, threads, the C ABI fuzz suite, the
//! benchmark) drive the exported binaries exactly as fmpy or any other importer would.
//!
//! ```no_run
//! use exporter::host::{Fmu, unpack};
//! let dir = unpack("out/ActuatorLinear.fmu".as_ref(), "/tmp/ActuatorLinear".as_ref())?;
//! let fmu = Fmu::load(&dir)?;
//! let (v, f) = (fmu.vr("V")?, fmu.vr("F")?);
//! let mut plant = fmu.instantiate("plant", false)?;
//! plant.initialize(0.0, Some(1.0))?;
//! plant.set(&[v], &[0.5])?;
//! plant.step(0.0, 1e-3)?;
//! println!("F = {} N", plant.get(f)?);
//! # Ok::<(), exporter::host::HostError>(())
//! ```
//!
//! Every call that does not return fmi2OK is a [`HostError`] naming the FMU, the call, the
//! status and what the instance logged.

use std::collections::HashMap;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub type Component = *mut c_void;
pub type FmuState = *mut c_void;
pub type Status = c_int;
pub type Vr = u32;

pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;
pub const FATAL: Status = 4;
const CO_SIMULATION: c_int = 1;

/// Why an FMU could not be loaded or a call on it failed.
#[derive(thiserror::Error)]
pub enum HostError {
    /// The archive cannot be opened or unpacked.
    #[error("cannot unpack {path}: {message}")]
    Unpack { path: String, message: String },
    /// `modelDescription.xml` is missing, malformed or lacks an attribute the host needs.
    #[error("{path}: {message}")]
    ModelDescription { path: String, message: String },
    /// The binary cannot be loaded or lacks an FMI function.
    #[error("{path}: {message}")]
    Binary { path: String, message: String },
    /// The FMU has no variable of that name.
    #[error("{model}: no variable `{name}`")]
    NoVariable { model: String, name: String },
    /// `fmi2Instantiate` returned null.
    #[error("{model}: fmi2Instantiate(\"{name}\", guid {guid}) returned null; log:\n{log}")]
    Instantiate { model: String, name: String, guid: String, log: String },
    /// A call returned a status other than fmi2OK.
    #[error("{model}: {call} returned status {status}; log:\n{log}")]
    Call { model: String, call: String, status: Status, log: String },
}

/// `Debug` prints the message, so that a test's `unwrap` shows the FMU's log as it is.
impl std::fmt::Debug for HostError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(self, f)
    }
}

/// `fmi2CallbackLogger` is variadic in C. Stable Rust cannot define a variadic function, so the
/// logger takes the format and its first argument as fixed parameters, which is how the x86-64
/// System V convention passes them; it prints the argument only for the format "%s" (what these
/// FMUs send), else the format itself.
type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, *const c_char);

#[repr(C)]
struct CallbackFunctions {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

/// What one instance logged; its address is the instance's `componentEnvironment`.
#[derive(Default)]
struct Sink {
    lines: Mutex<Vec<String>>,
}

/// The `fmi2CallbackFunctions` of one instance (a logger into a buffer of lines, `calloc` and
/// `free`), with what the logger collected. [`Fmu::instantiate`] makes one for each instance; a
/// caller that calls `fmi2Instantiate` itself (through [`Api`]) can give it one too.
pub struct Callbacks {
    functions: Box<CallbackFunctions>,
    sink: Box<Sink>,
}

impl Default for Callbacks {
    fn default() -> Callbacks {
        Callbacks::new()
    }
}

impl Callbacks {
    pub fn new() -> Callbacks {
        let sink = Box::new(Sink::default());
        let functions = Box::new(CallbackFunctions {
            logger: Some(log_to_sink),
            allocate_memory: Some(libc::calloc),
            free_memory: Some(libc::free),
            step_finished: None,
            component_environment: &*sink as *const Sink as *mut c_void,
        });
        Callbacks { functions, sink }
    }

    /// The same callbacks with a null `logger`.
    pub fn without_logger() -> Callbacks {
        let mut callbacks = Callbacks::new();
        callbacks.functions.logger = None;
        callbacks
    }

    /// The `const fmi2CallbackFunctions*` to pass to `fmi2Instantiate`: valid as long as `self`
    /// lives (and it must outlive the instance).
    pub fn as_ptr(&self) -> *const c_void {
        &*self.functions as *const CallbackFunctions as *const c_void
    }

    /// What the logger has received so far, one line a message.
    pub fn log(&self) -> String {
        self.sink.lines.lock().unwrap_or_else(|e| e.into_inner()).join("\n")
    }
}

unsafe extern "C" fn log_to_sink(
    env: *mut c_void,
    name: *const c_char,
    status: Status,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() { String::new() } else { unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned() }
    };
    let format = text(format);
    let message = if format == "%s" { text(arg) } else { format };
    let line = format!("[{}] status {status} {}: {message}", text(name), text(category));
    if env.is_null() {
        eprintln!("{line}");
    } else {
        let sink = unsafe { &*(env as *const Sink) };
        sink.lines.lock().unwrap_or_else(|e| e.into_inner()).push(line);
    }
}

/// `fmi2Boolean`: 0 false, anything else true.
pub type Boolean = c_int;
/// `fmi2StatusKind`: `fmi2DoStepStatus` 0, `fmi2PendingStatus` 1, `fmi2LastSuccessfulTime` 2,
/// `fmi2Terminated` 3.
pub type StatusKind = c_int;

/// Every FMI 2.0 co-simulation function of one binary (all of `fmi2Functions.h` but the
/// model-exchange ones), looked up by name, with the C signatures of `fmi2FunctionTypes.h`.
/// The wrappers of [`Instance`] call them; a caller that needs to pass what they never would
/// (null pointers, foreign handles, calls in the wrong state) calls them directly.
#[derive(Clone, Copy)]
pub struct Api {
    pub get_types_platform: unsafe extern "C" fn() -> *const c_char,
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging: unsafe extern "C" fn(Component, Boolean, usize, *const *const c_char) -> Status,
    pub instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_void,
        Boolean,
        Boolean,
    ) -> Component,
    pub free_instance: unsafe extern "C" fn(Component),
    pub setup_experiment: unsafe extern "C" fn(Component, Boolean, f64, f64, Boolean, f64) -> Status,
    pub enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    pub exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    pub terminate: unsafe extern "C" fn(Component) -> Status,
    pub reset: unsafe extern "C" fn(Component) -> Status,
    pub get_real: unsafe extern "C" fn(Component, *const Vr, usize, *mut f64) -> Status,
    pub get_integer: unsafe extern "C" fn(Component, *const Vr, usize, *mut c_int) -> Status,
    pub get_boolean: unsafe extern "C" fn(Component, *const Vr, usize, *mut Boolean) -> Status,
    pub get_string: unsafe extern "C" fn(Component, *const Vr, usize, *mut *const c_char) -> Status,
    pub set_real: unsafe extern "C" fn(Component, *const Vr, usize, *const f64) -> Status,
    pub set_integer: unsafe extern "C" fn(Component, *const Vr, usize, *const c_int) -> Status,
    pub set_boolean: unsafe extern "C" fn(Component, *const Vr, usize, *const Boolean) -> Status,
    pub set_string: unsafe extern "C" fn(Component, *const Vr, usize, *const *const c_char) -> Status,
    pub get_fmu_state: unsafe extern "C" fn(Component, *mut FmuState) -> Status,
    pub set_fmu_state: unsafe extern "C" fn(Component, FmuState) -> Status,
    pub free_fmu_state: unsafe extern "C" fn(Component, *mut FmuState) -> Status,
    pub serialized_fmu_state_size: unsafe extern "C" fn(Component, FmuState, *mut usize) -> Status,
    pub serialize_fmu_state: unsafe extern "C" fn(Component, FmuState, *mut u8, usize) -> Status,
    pub deserialize_fmu_state: unsafe extern "C" fn(Component, *const u8, usize, *mut FmuState) -> Status,
    /// (unknown value references, n, known value references, n, seed, sensitivity).
    pub get_directional_derivative:
        unsafe extern "C" fn(Component, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> Status,
    /// (value references, n, orders, values).
    pub set_real_input_derivatives:
        unsafe extern "C" fn(Component, *const Vr, usize, *const c_int, *const f64) -> Status,
    /// (value references, n, orders, values).
    pub get_real_output_derivatives:
        unsafe extern "C" fn(Component, *const Vr, usize, *const c_int, *mut f64) -> Status,
    /// (current communication point, step size, noSetFMUStatePriorToCurrentPoint).
    pub do_step: unsafe extern "C" fn(Component, f64, f64, Boolean) -> Status,
    pub cancel_step: unsafe extern "C" fn(Component) -> Status,
    pub get_status: unsafe extern "C" fn(Component, StatusKind, *mut Status) -> Status,
    pub get_real_status: unsafe extern "C" fn(Component, StatusKind, *mut f64) -> Status,
    pub get_integer_status: unsafe extern "C" fn(Component, StatusKind, *mut c_int) -> Status,
    pub get_boolean_status: unsafe extern "C" fn(Component, StatusKind, *mut Boolean) -> Status,
    pub get_string_status: unsafe extern "C" fn(Component, StatusKind, *mut *const c_char) -> Status,
}

/// Unpacks the FMU archive `fmu` into `dest` (created; emptied first) and returns `dest`.
pub fn unpack(fmu: &Path, dest: &Path) -> Result<PathBuf, HostError> {
    let fail =
        |e: &dyn std::fmt::Display| HostError::Unpack { path: fmu.display().to_string(), message: e.to_string() };
    let _ = std::fs::remove_dir_all(dest);
    std::fs::create_dir_all(dest).map_err(|e| fail(&format!("cannot create {}: {e}", dest.display())))?;
    let file = std::fs::File::open(fmu).map_err(|e| fail(&e))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| fail(&format!("not a zip archive: {e}")))?;
    archive.extract(dest).map_err(|e| fail(&e))?;
    Ok(dest.to_path_buf())
}

/// `file://` URI of an absolute path, with every byte outside the unreserved set and `/` escaped.
pub fn file_uri(path: &Path) -> String {
    let mut uri = String::from("file://");
    for &b in path.as_os_str().as_encoded_bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// One `ScalarVariable` of `modelDescription.xml`.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub name: String,
    pub vr: Vr,
    /// `causality`: `parameter`, `calculatedParameter`, `input`, `output`, `local` (the
    /// standard's default when the attribute is absent) or `independent`.
    pub causality: String,
    /// `variability`: `constant`, `fixed`, `tunable`, `discrete` or `continuous` (the default).
    pub variability: String,
    /// The attributes of its `Real` element; `None` for a variable of another type.
    pub real: Option<Real>,
}

/// What the host keeps of a `Real` type element.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Real {
    pub start: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// What the host needs from `modelDescription.xml`.
struct Description {
    guid: String,
    model_identifier: String,
    /// In document order.
    variables: Vec<Variable>,
}

/// Reads the GUID, the co-simulation model identifier and every variable: name, value reference,
/// causality, variability and, for a Real, start, min and max.
fn read_description(xml: &str) -> Result<Description, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let (mut guid, mut model_identifier, mut variables) = (None, None, Vec::<Variable>::new());
    // Inside a `<ScalarVariable>` (not an empty one): its type element belongs to the last variable.
    let mut in_variable = false;
    loop {
        let (e, empty) = match reader.read_event().map_err(|e| format!("malformed XML: {e}"))? {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(e) if e.name().as_ref() == "ScalarVariable" => {
                in_variable = false;
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let attribute = |name: &str| -> Result<Option<String>, String> {
            match e.try_get_attribute(name).map_err(|err| format!("malformed attribute: {err}"))? {
                Some(a) => Ok(Some(
                    a.normalized_value(quick_xml::XmlVersion::Implicit1_0)
                        .map_err(|err| format!("{name}: {err}"))?
                        .into_owned(),
                )),
                None => Ok(None),
            }
        };
        match e.name().as_ref() {
            "fmiModelDescription" => guid = attribute("guid")?,
            "CoSimulation" => model_identifier = attribute("modelIdentifier")?,
            "ScalarVariable" => {
                let name = attribute("name")?.ok_or("a ScalarVariable without a name")?;
                let vr = attribute("valueReference")?
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| format!("variable `{name}`: no valid valueReference"))?;
                let causality = attribute("causality")?.unwrap_or_else(|| "local".into());
                let variability = attribute("variability")?.unwrap_or_else(|| "continuous".into());
                variables.push(Variable { name, vr, causality, variability, real: None });
                in_variable = !empty;
            }
            "Real" if in_variable => {
                let variable = variables.last_mut().expect("in a variable");
                let number = |key: &str| -> Result<Option<f64>, String> {
                    attribute(key)?
                        .map(|v| {
                            v.trim()
                                .parse()
                                .map_err(|_| format!("variable `{}`: {key} `{v}` is not a number", variable.name))
                        })
                        .transpose()
                };
                let real = Real { start: number("start")?, min: number("min")?, max: number("max")? };
                variable.real = Some(real);
            }
            _ => {}
        }
    }
    Ok(Description {
        guid: guid.ok_or("fmiModelDescription has no guid")?,
        model_identifier: model_identifier.ok_or("no CoSimulation element with a modelIdentifier")?,
        variables,
    })
}

/// An unpacked FMU with its binary loaded. It is `Sync`, so instances may live on many threads at
/// once (each instance on one thread); that is sound only for FMUs that allow it (FMI 2.0:
/// `canBeInstantiatedOnlyOncePerProcess` false and no global state), as this project's FMUs do.
/// The host does not read that flag.
pub struct Fmu {
    pub model_identifier: String,
    pub guid: String,
    pub dir: PathBuf,
    /// `file://<dir>/resources`.
    pub resources: String,
    /// In the order of `modelDescription.xml`.
    variables: Vec<Variable>,
    /// The index in `variables` of each name.
    by_name: HashMap<String, usize>,
    pub api: Api,
    // Dropped last: the function pointers in `api` point into it.
    _library: libloading::Library,
}

impl Fmu {
    /// Loads the FMU unpacked in `dir`.
    pub fn load(dir: &Path) -> Result<Fmu, HostError> {
        let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
        let xml_path = dir.join("modelDescription.xml");
        let path = xml_path.display().to_string();
        let xml = std::fs::read_to_string(&xml_path)
            .map_err(|e| HostError::ModelDescription { path: path.clone(), message: e.to_string() })?;
        let d = read_description(&xml).map_err(|message| HostError::ModelDescription { path, message })?;
        let so = dir.join("binaries/linux64").join(format!("{}.so", d.model_identifier));
        let binary = |message: String| HostError::Binary { path: so.display().to_string(), message };
        // SAFETY: loading the FMU's binary runs no initialisers of ours; it is a plain cdylib.
        let library = unsafe { libloading::Library::new(&so) }.map_err(|e| binary(format!("dlopen: {e}")))?;
        macro_rules! symbol {
            ($name:literal) => {
                // SAFETY: the FMI 2.0 standard fixes the signature of each function.
                *unsafe { library.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| binary(format!("no symbol {}: {e}", $name)))?
            };
        }
        let api = Api {
            get_types_platform: symbol!("fmi2GetTypesPlatform"),
            get_version: symbol!("fmi2GetVersion"),
            set_debug_logging: symbol!("fmi2SetDebugLogging"),
            instantiate: symbol!("fmi2Instantiate"),
            free_instance: symbol!("fmi2FreeInstance"),
            setup_experiment: symbol!("fmi2SetupExperiment"),
            enter_initialization_mode: symbol!("fmi2EnterInitializationMode"),
            exit_initialization_mode: symbol!("fmi2ExitInitializationMode"),
            terminate: symbol!("fmi2Terminate"),
            reset: symbol!("fmi2Reset"),
            get_real: symbol!("fmi2GetReal"),
            get_integer: symbol!("fmi2GetInteger"),
            get_boolean: symbol!("fmi2GetBoolean"),
            get_string: symbol!("fmi2GetString"),
            set_real: symbol!("fmi2SetReal"),
            set_integer: symbol!("fmi2SetInteger"),
            set_boolean: symbol!("fmi2SetBoolean"),
            set_string: symbol!("fmi2SetString"),
            get_fmu_state: symbol!("fmi2GetFMUstate"),
            set_fmu_state: symbol!("fmi2SetFMUstate"),
            free_fmu_state: symbol!("fmi2FreeFMUstate"),
            serialized_fmu_state_size: symbol!("fmi2SerializedFMUstateSize"),
            serialize_fmu_state: symbol!("fmi2SerializeFMUstate"),
            deserialize_fmu_state: symbol!("fmi2DeSerializeFMUstate"),
            get_directional_derivative: symbol!("fmi2GetDirectionalDerivative"),
            set_real_input_derivatives: symbol!("fmi2SetRealInputDerivatives"),
            get_real_output_derivatives: symbol!("fmi2GetRealOutputDerivatives"),
            do_step: symbol!("fmi2DoStep"),
            cancel_step: symbol!("fmi2CancelStep"),
            get_status: symbol!("fmi2GetStatus"),
            get_real_status: symbol!("fmi2GetRealStatus"),
            get_integer_status: symbol!("fmi2GetIntegerStatus"),
            get_boolean_status: symbol!("fmi2GetBooleanStatus"),
            get_string_status: symbol!("fmi2GetStringStatus"),
        };
        let resources = file_uri(&dir.join("resources"));
        // A name declared twice: the last declaration counts.
        let by_name = d.variables.iter().enumerate().map(|(i, v)| (v.name.clone(), i)).collect();
        Ok(Fmu {
            model_identifier: d.model_identifier,
            guid: d.guid,
            dir,
            resources,
            variables: d.variables,
            by_name,
            api,
            _library: library,
        })
    }

    /// Every variable, in the order of `modelDescription.xml`.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The variable `name`.
    pub fn variable(&self, name: &str) -> Result<&Variable, HostError> {
        self.by_name
            .get(name)
            .map(|&i| &self.variables[i])
            .ok_or_else(|| HostError::NoVariable { model: self.model_identifier.clone(), name: name.into() })
    }

    /// The value reference of the variable `name`.
    pub fn vr(&self, name: &str) -> Result<Vr, HostError> {
        self.variable(name).map(|v| v.vr)
    }

    /// Whether the FMU has a variable called `name`.
    pub fn has(&self, name: &str) -> bool {
        self.by_name.contains_key(name)
    }

    /// `fmi2Instantiate` (co-simulation, not visible) with this FMU's GUID and resources.
    pub fn instantiate(&self, name: &str, logging_on: bool) -> Result<Instance<'_>, HostError> {
        self.instantiate_with(name, &self.guid, logging_on)
    }

    /// `fmi2Instantiate` with the given GUID.
    pub fn instantiate_with(&self, name: &str, guid: &str, logging_on: bool) -> Result<Instance<'_>, HostError> {
        let callbacks = Callbacks::new();
        let c = |s: &str| CString::new(s.replace('\0', " ")).expect("no interior NUL left");
        let (c_name, c_guid, c_resources) = (c(name), c(guid), c(&self.resources));
        // SAFETY: valid strings and callbacks that outlive the instance (owned by it).
        let component = unsafe {
            (self.api.instantiate)(
                c_name.as_ptr(),
                CO_SIMULATION,
                c_guid.as_ptr(),
                c_resources.as_ptr(),
                callbacks.as_ptr(),
                0,
                logging_on as c_int,
            )
        };
        if component.is_null() {
            return Err(HostError::Instantiate {
                model: self.model_identifier.clone(),
                name: name.into(),
                guid: guid.into(),
                log: callbacks.log(),
            });
        }
        Ok(Instance { fmu: self, component, callbacks })
    }
}

/// An FMU state an instance saved (`fmi2GetFMUstate` or `fmi2DeSerializeFMUstate`). Only the
/// host makes one, so the pointer inside is always one the FMU handed out; give it back with
/// [`Instance::free_state`] (a state never freed stays allocated until the instance is freed).
pub struct State(FmuState);

impl State {
    /// The handle itself, for a call the wrappers do not make; the state stays owned by `self`.
    pub fn as_ptr(&self) -> FmuState {
        self.0
    }
}

/// One live FMU instance; freed (`fmi2FreeInstance`) on drop.
pub struct Instance<'a> {
    // Private: `Drop` hands them to fmi2FreeInstance, so safe code must not swap them.
    fmu: &'a Fmu,
    component: Component,
    callbacks: Callbacks,
}

impl<'a> Instance<'a> {
    /// The FMU this instance belongs to.
    pub fn fmu(&self) -> &'a Fmu {
        self.fmu
    }

    /// The instance's handle, for calling [`Api`] functions the methods do not cover.
    pub fn component(&self) -> Component {
        self.component
    }

    /// What the instance has logged so far.
    pub fn log(&self) -> String {
        self.callbacks.log()
    }

    /// `Ok` for fmi2OK, else [`HostError::Call`] naming the call (formatted only then: formatting
    /// costs more than the call), its status and the log.
    #[inline]
    pub fn check(&self, status: Status, call: impl FnOnce() -> String) -> Result<(), HostError> {
        if status == OK { Ok(()) } else { Err(self.failed(status, call())) }
    }

    #[cold]
    #[inline(never)]
    fn failed(&self, status: Status, call: String) -> HostError {
        HostError::Call { model: self.fmu.model_identifier.clone(), call, status, log: self.log() }
    }

    /// `fmi2SetupExperiment` (no tolerance), `fmi2EnterInitializationMode`, then `fmi2ExitInitializationMode`.
    pub fn initialize(&mut self, start: f64, stop: Option<f64>) -> Result<(), HostError> {
        self.setup(start, stop)?;
        self.enter_initialization()?;
        self.exit_initialization()
    }

    /// `fmi2SetupExperiment` (no tolerance).
    pub fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), HostError> {
        let (has_stop, stop_time) = (stop.is_some() as c_int, stop.unwrap_or(0.0));
        let status = unsafe { (self.fmu.api.setup_experiment)(self.component, 0, 0.0, start, has_stop, stop_time) };
        self.check(status, || format!("fmi2SetupExperiment(start {start}, stop {stop:?})"))
    }

    pub fn enter_initialization(&mut self) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.enter_initialization_mode)(self.component) };
        self.check(status, || "fmi2EnterInitializationMode".into())
    }

    pub fn exit_initialization(&mut self) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.exit_initialization_mode)(self.component) };
        self.check(status, || "fmi2ExitInitializationMode".into())
    }

    /// `fmi2SetReal`. Panics if `vrs` and `values` differ in length.
    #[inline]
    pub fn set(&mut self, vrs: &[Vr], values: &[f64]) -> Result<(), HostError> {
        assert_eq!(vrs.len(), values.len(), "fmi2SetReal: as many values as value references");
        let status = unsafe { (self.fmu.api.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        self.check(status, || format!("fmi2SetReal({vrs:?}, {values:?})"))
    }

    /// `fmi2GetReal` of one variable.
    #[inline]
    pub fn get(&mut self, vr: Vr) -> Result<f64, HostError> {
        let mut v = 0.0;
        let status = unsafe { (self.fmu.api.get_real)(self.component, &vr, 1, &mut v) };
        self.check(status, || format!("fmi2GetReal({vr})"))?;
        Ok(v)
    }

    /// `fmi2DoStep` from `t` by `h` (noSetFMUStatePriorToCurrentPoint true).
    #[inline]
    pub fn step(&mut self, t: f64, h: f64) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.do_step)(self.component, t, h, 1) };
        self.check(status, || format!("fmi2DoStep({t}, {h})"))
    }

    pub fn terminate(&mut self) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.terminate)(self.component) };
        self.check(status, || "fmi2Terminate".into())
    }

    pub fn reset(&mut self) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.reset)(self.component) };
        self.check(status, || "fmi2Reset".into())
    }

    /// The state a call that makes one (`call`) returned with `status`: an error unless fmi2OK
    /// with a non-null handle.
    fn new_state(&self, status: Status, state: FmuState, call: &str) -> Result<State, HostError> {
        self.check(status, || call.into())?;
        if state.is_null() {
            return Err(HostError::Call {
                model: self.fmu.model_identifier.clone(),
                call: format!("{call} (fmi2OK with a null state)"),
                status,
                log: self.log(),
            });
        }
        Ok(State(state))
    }

    /// `fmi2GetFMUstate`: a new saved state, to give back to [`Instance::free_state`].
    pub fn get_state(&mut self) -> Result<State, HostError> {
        let mut state: FmuState = std::ptr::null_mut();
        let status = unsafe { (self.fmu.api.get_fmu_state)(self.component, &mut state) };
        self.new_state(status, state, "fmi2GetFMUstate")
    }

    pub fn set_state(&mut self, state: &State) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.set_fmu_state)(self.component, state.0) };
        self.check(status, || "fmi2SetFMUstate".into())
    }

    pub fn free_state(&mut self, mut state: State) -> Result<(), HostError> {
        let status = unsafe { (self.fmu.api.free_fmu_state)(self.component, &mut state.0) };
        self.check(status, || "fmi2FreeFMUstate".into())
    }

    pub fn serialize(&mut self, state: &State) -> Result<Vec<u8>, HostError> {
        let api = self.fmu.api;
        let mut size = 0;
        let status = unsafe { (api.serialized_fmu_state_size)(self.component, state.0, &mut size) };
        self.check(status, || "fmi2SerializedFMUstateSize".into())?;
        let mut bytes = vec![0u8; size];
        let status = unsafe { (api.serialize_fmu_state)(self.component, state.0, bytes.as_mut_ptr(), size) };
        self.check(status, || "fmi2SerializeFMUstate".into())?;
        Ok(bytes)
    }

    /// `fmi2DeSerializeFMUstate`: a new saved state, to give back to [`Instance::free_state`].
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<State, HostError> {
        let mut state: FmuState = std::ptr::null_mut();
        let status =
            unsafe { (self.fmu.api.deserialize_fmu_state)(self.component, bytes.as_ptr(), bytes.len(), &mut state) };
        self.new_state(status, state, "fmi2DeSerializeFMUstate")
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: a live instance of this binary, freed once.
        unsafe { (self.fmu.api.free_instance)(self.component) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_description_gives_guid_identifier_and_value_references() {
        let xml = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{a&amp;b}">
  <CoSimulation modelIdentifier="Plant"/>
  <ModelVariables>
    <ScalarVariable name="V" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="F" valueReference="7" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;
        let d = read_description(xml).unwrap();
        assert_eq!((d.guid.as_str(), d.model_identifier.as_str()), ("{a&b}", "Plant"));
        let vrs: Vec<(&str, Vr)> = d.variables.iter().map(|v| (v.name.as_str(), v.vr)).collect();
        assert_eq!(vrs, [("V", 0), ("F", 7)]);
    }

    #[test]
    fn the_description_gives_causality_variability_and_real_attributes_in_order() {
        let xml = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g">
  <CoSimulation modelIdentifier="M"/>
  <TypeDefinitions><SimpleType name="T"><Real min="-5" max="5"/></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="V" valueReference="0" causality="input" variability="continuous">
      <Real unit="V" start="0.25" min="-10.0" max="1e1"/>
    </ScalarVariable>
    <ScalarVariable name="Ts" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real min="0.0" start="0.0"/></ScalarVariable>
    <ScalarVariable name="F" valueReference="2" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="n" valueReference="3"><Integer start="4"/></ScalarVariable>
    <ScalarVariable name="bad" valueReference="4"/>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="3"/></Outputs></ModelStructure>
</fmiModelDescription>"#;
        let d = read_description(xml).unwrap();
        let var = |name: &str, vr, causality: &str, variability: &str, real| Variable {
            name: name.into(),
            vr,
            causality: causality.into(),
            variability: variability.into(),
            real,
        };
        let real = |start, min, max| Some(Real { start, min, max });
        assert_eq!(
            d.variables,
            [
                var("V", 0, "input", "continuous", real(Some(0.25), Some(-10.0), Some(10.0))),
                var("Ts", 1, "parameter", "fixed", real(Some(0.0), Some(0.0), None)),
                // The standard's defaults for what is not given.
                var("F", 2, "output", "continuous", real(None, None, None)),
                var("n", 3, "local", "continuous", None),
                var("bad", 4, "local", "continuous", None),
            ]
        );
        let e = read_description(&xml.replace(r#"start="0.25""#, r#"start="x""#)).err().unwrap();
        assert!(e.contains("`V`") && e.contains("start `x`"), "{e}");
    }

    #[test]
    fn a_description_without_what_the_host_needs_is_named() {
        let e = read_description(r#"<fmiModelDescription guid="g"></fmiModelDescription>"#).err().unwrap();
        assert!(e.contains("CoSimulation"), "{e}");
        let e = read_description(r#"<fmiModelDescription guid="g"><CoSimulation modelIdentifier="M"/><ScalarVariable name="x" valueReference="-1"/></fmiModelDescription>"#).err().unwrap();
        assert!(e.contains("`x`") && e.contains("valueReference"), "{e}");
    }

    #[test]
    fn a_missing_archive_is_named() {
        let e = unpack(Path::new("/nonexistent/X.fmu"), &std::env::temp_dir().join("qft-host-none")).err().unwrap();
        assert!(e.to_string().contains("/nonexistent/X.fmu"), "{e}");
    }
}
