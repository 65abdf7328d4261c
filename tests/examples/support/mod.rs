//! A minimal FMI 2.0 co-simulation host over the C ABI, shared by `tests/tests/fmu_memory.rs`,
//! `tests/benches/fmi_step.rs` and the example `fmu_cycles` (they include this file with
//! `#[path]`; it is not an example of its own).
//!
//! It does what a tool does with an FMU: unpack it, read the GUID and the value references from
//! `modelDescription.xml`, `dlopen` `binaries/linux64/<modelIdentifier>.so` (with `libloading`),
//! look the functions up by name, and instantiate with the GUID and the resource location
//! `file://<unpacked>/resources`. No part of it comes from the FMU's own crates.

#![allow(dead_code)]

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

unsafe extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

/// What one instance logged; its address is the instance's `componentEnvironment`.
#[derive(Default)]
struct Sink {
    lines: Mutex<Vec<String>>,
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
        sink.lines.lock().unwrap().push(line);
    }
}

/// The FMI 2.0 co-simulation functions of one binary, looked up by name.
#[derive(Clone, Copy)]
pub struct Api {
    pub instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_void,
        c_int,
        c_int,
    ) -> Component,
    pub free_instance: unsafe extern "C" fn(Component),
    pub setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    pub enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    pub exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    pub terminate: unsafe extern "C" fn(Component) -> Status,
    pub reset: unsafe extern "C" fn(Component) -> Status,
    pub get_real: unsafe extern "C" fn(Component, *const Vr, usize, *mut f64) -> Status,
    pub set_real: unsafe extern "C" fn(Component, *const Vr, usize, *const f64) -> Status,
    pub do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
    pub get_fmu_state: unsafe extern "C" fn(Component, *mut FmuState) -> Status,
    pub set_fmu_state: unsafe extern "C" fn(Component, FmuState) -> Status,
    pub free_fmu_state: unsafe extern "C" fn(Component, *mut FmuState) -> Status,
    pub serialized_fmu_state_size: unsafe extern "C" fn(Component, FmuState, *mut usize) -> Status,
    pub serialize_fmu_state: unsafe extern "C" fn(Component, FmuState, *mut u8, usize) -> Status,
    pub deserialize_fmu_state: unsafe extern "C" fn(Component, *const u8, usize, *mut FmuState) -> Status,
}

/// Unpacks the FMU archive `fmu` into `dest` (created; emptied first).
pub fn unpack(fmu: &Path, dest: &Path) -> PathBuf {
    let _ = std::fs::remove_dir_all(dest);
    std::fs::create_dir_all(dest).unwrap_or_else(|e| panic!("cannot create {}: {e}", dest.display()));
    let file = std::fs::File::open(fmu).unwrap_or_else(|e| panic!("cannot open {}: {e}", fmu.display()));
    let mut archive =
        zip::ZipArchive::new(file).unwrap_or_else(|e| panic!("{} is not a zip archive: {e}", fmu.display()));
    archive.extract(dest).unwrap_or_else(|e| panic!("cannot unpack {}: {e}", fmu.display()));
    dest.to_path_buf()
}

/// The value of attribute `name` in the start tag `tag` (`<X a="1" b="2"`), XML entities decoded.
fn attribute(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let end = start + tag[start..].find('"')?;
    let raw = &tag[start..end];
    Some(
        raw.replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&apos;", "'")
            .replace("&amp;", "&"),
    )
}

/// The start tags `<element ...>` in `xml`.
fn start_tags<'a>(xml: &'a str, element: &str) -> Vec<&'a str> {
    let open = format!("<{element} ");
    let mut tags = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find(&open) {
        let end = rest[i..].find('>').map_or(rest.len(), |e| i + e);
        tags.push(&rest[i..end]);
        rest = &rest[end..];
    }
    tags
}

/// `file://` URI of an absolute path, with every byte outside the unreserved set and `/` escaped.
pub fn file_uri(path: &Path) -> String {
    let mut uri = String::from("file://");
    for &b in path.to_str().expect("UTF-8 path").as_bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// An unpacked FMU with its binary loaded.
pub struct Fmu {
    pub model_identifier: String,
    pub guid: String,
    pub dir: PathBuf,
    /// `file://<dir>/resources`.
    pub resources: String,
    vrs: HashMap<String, Vr>,
    pub api: Api,
    // Dropped last: the function pointers in `api` point into it.
    _library: libloading::Library,
}

impl Fmu {
    /// Loads the FMU unpacked in `dir`.
    pub fn load(dir: &Path) -> Fmu {
        let dir = std::path::absolute(dir).expect("absolute path");
        let xml_path = dir.join("modelDescription.xml");
        let xml =
            std::fs::read_to_string(&xml_path).unwrap_or_else(|e| panic!("cannot read {}: {e}", xml_path.display()));
        let root = start_tags(&xml, "fmiModelDescription");
        let guid = root.first().and_then(|t| attribute(t, "guid")).expect("fmiModelDescription has a guid");
        let cs = start_tags(&xml, "CoSimulation");
        let model_identifier =
            cs.first().and_then(|t| attribute(t, "modelIdentifier")).expect("a CoSimulation modelIdentifier");
        let vrs = start_tags(&xml, "ScalarVariable")
            .iter()
            .map(|t| {
                let name = attribute(t, "name").expect("a variable name");
                let vr = attribute(t, "valueReference").and_then(|v| v.parse().ok()).expect("a value reference");
                (name, vr)
            })
            .collect();
        let so = dir.join("binaries/linux64").join(format!("{model_identifier}.so"));
        // SAFETY: loading the FMU's binary runs no initialisers of ours; it is a plain cdylib.
        let library =
            unsafe { libloading::Library::new(&so) }.unwrap_or_else(|e| panic!("dlopen {}: {e}", so.display()));
        macro_rules! symbol {
            ($name:literal) => {
                // SAFETY: the FMI 2.0 standard fixes the signature of each function.
                *unsafe { library.get(concat!($name, "\0").as_bytes()) }
                    .unwrap_or_else(|e| panic!("{}: no symbol {}: {e}", so.display(), $name))
            };
        }
        let api = Api {
            instantiate: symbol!("fmi2Instantiate"),
            free_instance: symbol!("fmi2FreeInstance"),
            setup_experiment: symbol!("fmi2SetupExperiment"),
            enter_initialization_mode: symbol!("fmi2EnterInitializationMode"),
            exit_initialization_mode: symbol!("fmi2ExitInitializationMode"),
            terminate: symbol!("fmi2Terminate"),
            reset: symbol!("fmi2Reset"),
            get_real: symbol!("fmi2GetReal"),
            set_real: symbol!("fmi2SetReal"),
            do_step: symbol!("fmi2DoStep"),
            get_fmu_state: symbol!("fmi2GetFMUstate"),
            set_fmu_state: symbol!("fmi2SetFMUstate"),
            free_fmu_state: symbol!("fmi2FreeFMUstate"),
            serialized_fmu_state_size: symbol!("fmi2SerializedFMUstateSize"),
            serialize_fmu_state: symbol!("fmi2SerializeFMUstate"),
            deserialize_fmu_state: symbol!("fmi2DeSerializeFMUstate"),
        };
        let resources = file_uri(&dir.join("resources"));
        Fmu { model_identifier, guid, dir, resources, vrs, api, _library: library }
    }

    /// The value reference of the variable `name`.
    pub fn vr(&self, name: &str) -> Vr {
        *self.vrs.get(name).unwrap_or_else(|| panic!("{}: no variable `{name}`", self.model_identifier))
    }

    /// Whether the FMU has a variable called `name`.
    pub fn has(&self, name: &str) -> bool {
        self.vrs.contains_key(name)
    }

    /// `fmi2Instantiate` (co-simulation, not visible) with this FMU's GUID and resources.
    pub fn instantiate(&self, name: &str, logging_on: bool) -> Result<Instance<'_>, String> {
        self.instantiate_with(name, &self.guid, logging_on)
    }

    /// `fmi2Instantiate` with the given GUID.
    pub fn instantiate_with(&self, name: &str, guid: &str, logging_on: bool) -> Result<Instance<'_>, String> {
        let sink = Box::new(Sink::default());
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(log_to_sink),
            allocate_memory: Some(calloc),
            free_memory: Some(free),
            step_finished: None,
            component_environment: &*sink as *const Sink as *mut c_void,
        });
        let (c_name, c_guid, c_resources) =
            (CString::new(name).unwrap(), CString::new(guid).unwrap(), CString::new(self.resources.as_str()).unwrap());
        // SAFETY: valid strings and callbacks that outlive the instance (owned by it).
        let component = unsafe {
            (self.api.instantiate)(
                c_name.as_ptr(),
                CO_SIMULATION,
                c_guid.as_ptr(),
                c_resources.as_ptr(),
                &*callbacks as *const CallbackFunctions as *const c_void,
                0,
                logging_on as c_int,
            )
        };
        if component.is_null() {
            let lines = sink.lines.lock().unwrap().join("\n");
            return Err(format!(
                "{}: fmi2Instantiate(\"{name}\", guid {guid}) returned null; log:\n{lines}",
                self.model_identifier
            ));
        }
        Ok(Instance { fmu: self, component, _callbacks: callbacks, sink })
    }
}

/// One live FMU instance; freed (`fmi2FreeInstance`) on drop.
pub struct Instance<'a> {
    pub fmu: &'a Fmu,
    pub component: Component,
    _callbacks: Box<CallbackFunctions>,
    sink: Box<Sink>,
}

impl Instance<'_> {
    /// What the instance has logged so far.
    pub fn log(&self) -> String {
        self.sink.lines.lock().unwrap().join("\n")
    }

    /// `Ok` for fmi2OK, else a message naming the call, its status and the log.
    pub fn check(&self, call: &str, status: Status) -> Result<(), String> {
        if status == OK {
            return Ok(());
        }
        Err(format!("{}: {call} returned status {status}; log:\n{}", self.fmu.model_identifier, self.log()))
    }

    /// Like [`Instance::check`], panicking on anything but fmi2OK.
    pub fn expect(&self, call: &str, status: Status) {
        if let Err(e) = self.check(call, status) {
            panic!("{e}");
        }
    }

    /// `fmi2SetupExperiment` (no tolerance), `fmi2EnterInitializationMode`, then `fmi2ExitInitializationMode`.
    pub fn initialize(&mut self, start: f64, stop: Option<f64>) {
        let api = self.fmu.api;
        let status = unsafe {
            (api.setup_experiment)(self.component, 0, 0.0, start, stop.is_some() as c_int, stop.unwrap_or(0.0))
        };
        if status != OK {
            self.expect(&format!("fmi2SetupExperiment(start {start}, stop {stop:?})"), status);
        }
        self.expect("fmi2EnterInitializationMode", unsafe { (api.enter_initialization_mode)(self.component) });
        self.expect("fmi2ExitInitializationMode", unsafe { (api.exit_initialization_mode)(self.component) });
    }

    pub fn set(&mut self, vrs: &[Vr], values: &[f64]) {
        assert_eq!(vrs.len(), values.len());
        let status = unsafe { (self.fmu.api.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        // The message is formatted only on failure: formatting costs more than the call.
        if status != OK {
            self.expect(&format!("fmi2SetReal({vrs:?}, {values:?})"), status);
        }
    }

    pub fn get(&mut self, vr: Vr) -> f64 {
        let mut v = 0.0;
        let status = unsafe { (self.fmu.api.get_real)(self.component, &vr, 1, &mut v) };
        // The message is formatted only on failure: formatting costs more than the call.
        if status != OK {
            self.expect(&format!("fmi2GetReal({vr})"), status);
        }
        v
    }

    pub fn step(&mut self, t: f64, h: f64) {
        let status = unsafe { (self.fmu.api.do_step)(self.component, t, h, 1) };
        // The message is formatted only on failure: formatting costs more than the call.
        if status != OK {
            self.expect(&format!("fmi2DoStep({t}, {h})"), status);
        }
    }

    pub fn terminate(&mut self) {
        self.expect("fmi2Terminate", unsafe { (self.fmu.api.terminate)(self.component) });
    }

    pub fn get_state(&mut self) -> FmuState {
        let mut state: FmuState = std::ptr::null_mut();
        self.expect("fmi2GetFMUstate", unsafe { (self.fmu.api.get_fmu_state)(self.component, &mut state) });
        assert!(!state.is_null(), "fmi2GetFMUstate returned fmi2OK and a null state");
        state
    }

    pub fn set_state(&mut self, state: FmuState) {
        self.expect("fmi2SetFMUstate", unsafe { (self.fmu.api.set_fmu_state)(self.component, state) });
    }

    pub fn free_state(&mut self, mut state: FmuState) {
        self.expect("fmi2FreeFMUstate", unsafe { (self.fmu.api.free_fmu_state)(self.component, &mut state) });
    }

    pub fn serialize(&mut self, state: FmuState) -> Vec<u8> {
        let api = self.fmu.api;
        let mut size = 0;
        self.expect("fmi2SerializedFMUstateSize", unsafe {
            (api.serialized_fmu_state_size)(self.component, state, &mut size)
        });
        let mut bytes = vec![0u8; size];
        self.expect("fmi2SerializeFMUstate", unsafe {
            (api.serialize_fmu_state)(self.component, state, bytes.as_mut_ptr(), size)
        });
        bytes
    }

    pub fn deserialize(&mut self, bytes: &[u8]) -> FmuState {
        let mut state: FmuState = std::ptr::null_mut();
        let status =
            unsafe { (self.fmu.api.deserialize_fmu_state)(self.component, bytes.as_ptr(), bytes.len(), &mut state) };
        self.expect("fmi2DeSerializeFMUstate", status);
        state
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: a live instance of this binary, freed once.
        unsafe { (self.fmu.api.free_instance)(self.component) };
    }
}

/// Resident set size of this process in bytes, from `/proc/self/statm`.
pub fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).and_then(|p| p.parse().ok()).expect("statm: resident pages");
    pages * page_size()
}

fn page_size() -> u64 {
    unsafe extern "C" {
        fn sysconf(name: c_int) -> std::ffi::c_long;
    }
    const SC_PAGESIZE: c_int = 30; // Linux
    // SAFETY: sysconf has no preconditions.
    let size = unsafe { sysconf(SC_PAGESIZE) };
    if size > 0 { size as u64 } else { 4096 }
}
