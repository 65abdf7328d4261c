//! Fuzzing of the two file readers: the plant TOML (`UncertaintyBox::from_toml_str`) and the design JSON
//! (`Design::from_json`), and of the design engine's options (`engine::Options`: each option out of its
//! range is a `BadOption` naming it, refused before any work).
//!
//! Inputs: (a) arbitrary Unicode strings, byte soups (read lossily as UTF-8), soups of the
//! characters each syntax is made of, and the valid file cut or spliced with random text at a
//! random place; (b) structured mutations of the valid files (`UncertaintyBox::paper().to_toml()` and
//! `Design::paper().to_json()`, rebuilt here line by line so that the place of each mutation is
//! known): a key or table deleted, duplicated or renamed, an unknown key added, a value replaced by
//! a token (NaN, inf, 1e400, 1e-400, integers beyond 64 bits, strings, arrays, tables, booleans,
//! dates, nothing), min and max swapped, the nominal moved out of its range, the unit changed,
//! lines deleted, duplicated or swapped; for the design also degenerate transfer functions (empty
//! or all-zero arrays, leading zeros, numerators of higher degree than denominators, unstable
//! denominators) and frequencies that are empty, unsorted, repeated, zero or negative; the
//! fuzzed design carries one weighted spec of each kind, so their weights (improper too) and ranges
//! (`from` not positive, `to` not above `from`) are mutated as well.
//!
//! Properties: no input panics (each call runs under `catch_unwind`; a panic fails the case with
//! the input printed); every error is one line naming the parameter and field (plant), the JSON
//! path (design) or, for a syntax error, the line and column, and carries values consistent with
//! the fault (`MinAboveMax` has min > max, ...); where the mutation determines the error, it is
//! that error (a deleted `min` of `d` is `MissingField { d, min }`, a duplicated key is a syntax
//! error on the duplicate's line, a replaced JSON value gives an error about that path, ...);
//! only the documented form is read (a value replaced by a token is accepted only if the token is
//! a value of the same kind: a number for a number, a string equal to the unit for a unit, an
//! object with the same keys for an object); whatever is accepted is valid (finite numbers,
//! positive or non-negative as the physics asks, min <= nominal <= max; non-zero polynomials, a
//! proper controller and prefilter, ascending frequencies within `FREQUENCY_RANGE`, non-zero
//! coefficients within `COEFFICIENT_RANGE`, a finite response on the check grid, a positive M)
//! and written back (`to_toml`, `to_json`) reads again as the same value. Extreme values (0,
//! subnormals, `f64::MAX`, 1e400) in every numeric field come from the token and coefficient
//! strategies; `tests/python/test_command_fuzz.py` runs such files through the commands.
//!
//! Every property runs from a fixed seed ([`SEED`]) with a fixed number of cases, given with each
//! test (140 000 in all: 20 000 texts and 10 000 splices for each reader, 30 000 mutations of
//! each file, 20 000 degenerate designs); the whole file takes about 4 s with `cargo test --release
//! -p models --test readers_fuzz` on 2 cores. More cases: `PROPTEST_CASES=100000` (the count for
//! every property, about 10 s); another seed: `READERS_FUZZ_SEED=7`. No regression files are
//! written; a failure prints the shrunk input and what was wrong.

use std::panic::{AssertUnwindSafe, catch_unwind};

use models::lti::LtiError;
use models::lti::tf::Tf;
use models::plant::PlantError;
use models::plant::{Param, UncertaintyBox};
use models::qft::design::{COEFFICIENT_RANGE, Design, FREQUENCY_RANGE};
use models::qft::engine::{Options, design};
use models::qft::specs::{Specs, Weighted, WeightedSpec};
use models::qft::{DesignError, QftDesignError};
use num_complex::Complex64;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// The seed of every property (spread over the 32 bytes the ChaCha generator takes);
/// `READERS_FUZZ_SEED=n` replaces it.
const SEED: u64 = 0x5146_545f_6675_7a7a;

/// A runner with the fixed seed, `cases` cases unless `PROPTEST_CASES` says otherwise, and no
/// failure file.
fn runner(cases: u32) -> TestRunner {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(cases);
    let seed = std::env::var("READERS_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(SEED);
    let mut bytes = [0u8; 32];
    for (i, chunk) in bytes.chunks_mut(8).enumerate() {
        chunk.copy_from_slice(&(seed ^ (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)).to_le_bytes());
    }
    let config = Config { cases, failure_persistence: None, max_shrink_iters: 2000, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes))
}

/// Runs `property` on `cases` inputs of `strategy`; panics with proptest's report (the shrunk
/// input and the reason) on the first failure.
fn fuzz<S: Strategy>(cases: u32, strategy: S, property: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    if let Err(e) = runner(cases).run(&strategy, property) {
        panic!("{e}");
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(non-string panic)".into())
}

// ---------------------------------------------------------------------------------------------
// Plant files

/// Reads a plant file under `catch_unwind` and checks the properties every input must have;
/// returns the result for the mutation-specific checks.
fn check_plant(text: &str) -> Result<Result<UncertaintyBox, PlantError>, TestCaseError> {
    check_reader("plant", text, UncertaintyBox::from_toml_str, check_accepted_plant, check_plant_error)
}

/// Reads `text` with `read` under `catch_unwind` (a panic fails the case, naming the `what`
/// input), then checks the value with `accepted` or the error with `refused`.
fn check_reader<T, E>(
    what: &str,
    text: &str,
    read: impl Fn(&str) -> Result<T, E>,
    accepted: impl Fn(&str, &T) -> Result<(), TestCaseError>,
    refused: impl Fn(&str, &E) -> Result<(), TestCaseError>,
) -> Result<Result<T, E>, TestCaseError> {
    let result = catch_unwind(AssertUnwindSafe(|| read(text)))
        .map_err(|p| TestCaseError::fail(format!("panic `{}` on {what} input {text:?}", panic_message(&*p))))?;
    match &result {
        Ok(value) => accepted(text, value)?,
        Err(e) => refused(text, e)?,
    }
    Ok(result)
}

fn check_accepted_plant(text: &str, a: &UncertaintyBox) -> Result<(), TestCaseError> {
    for p in Param::ALL {
        let r = a.range(p);
        for (field, v) in [("nominal", r.nominal), ("min", r.min), ("max", r.max)] {
            prop_assert!(p.check(field, v).is_ok(), "accepted {}.{field} = {v} from {text:?}", p.name());
        }
        prop_assert!(r.min <= r.nominal && r.nominal <= r.max, "accepted {} {r:?} from {text:?}", p.name());
    }
    let again = UncertaintyBox::from_toml_str(&a.to_toml());
    prop_assert_eq!(again.as_ref(), Ok(a), "to_toml of the accepted {:?} does not read back", text);
    Ok(())
}

/// A name from a file as messages show it: control characters escaped, so a message is one line.
fn escaped(name: &str) -> String {
    name.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect()
}

const FIELDS: [&str; 4] = ["nominal", "min", "max", "unit"];

fn is_param(name: &str) -> bool {
    Param::from_name(name).is_ok()
}

fn check_plant_error(text: &str, e: &PlantError) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(!msg.contains('\n') && !msg.is_empty(), "not one line: {msg:?} for {text:?}");
    let named = |param: &str| msg.contains(&format!("`{param}`")) && is_param(param);
    let field_named = |field: &str| msg.contains(&format!("`{field}`")) && FIELDS.contains(&field);
    match e {
        PlantError::Syntax { line, column, message } => {
            prop_assert!(msg.contains(&format!("line {line}, column {column}")), "{msg}");
            prop_assert!(!message.is_empty(), "{msg}");
            prop_assert!(*line >= 1 && *column >= 1 && *line <= text.split('\n').count(), "{msg} for {text:?}");
        }
        PlantError::UnknownParameter { name, .. } => {
            prop_assert!(!is_param(name) && msg.contains(&format!("`{}`", escaped(name))), "{msg}");
        }
        PlantError::UnknownKey { param, key } => {
            let key_named = msg.contains(&format!("`{}`", escaped(key)));
            prop_assert!(named(param) && !FIELDS.contains(&key.as_str()) && key_named, "{msg}");
        }
        PlantError::MissingParameter { param } | PlantError::NotATable { param, .. } => {
            prop_assert!(named(param), "{msg}");
        }
        PlantError::MissingField { param, field }
        | PlantError::WrongType { param, field, .. }
        | PlantError::BadNumber { param, field, .. } => {
            prop_assert!(named(param) && field_named(field), "{msg}");
        }
        PlantError::NotFinite { param, field, value } => {
            prop_assert!(named(param) && field_named(field) && !value.is_finite(), "{msg}");
        }
        PlantError::Unphysical { param, field, value, .. } => {
            let unphysical = Param::from_name(param).is_ok_and(|p| p.check(field, *value).is_err());
            prop_assert!(named(param) && field_named(field) && unphysical, "{msg}");
        }
        PlantError::WrongUnit { param, found, expected } => {
            let si = Param::from_name(param).is_ok_and(|p| p.unit() == expected);
            let shown = msg.contains(&format!("`{}`", escaped(found)));
            prop_assert!(named(param) && found != expected && si && shown, "{msg}");
        }
        PlantError::MinAboveMax { param, min, max } => {
            prop_assert!(named(param) && min > max && msg.contains("min") && msg.contains("max"), "{msg}");
        }
        PlantError::NominalOutOfRange { param, nominal, min, max } => {
            prop_assert!(named(param) && !(min..=max).contains(&nominal) && msg.contains("nominal"), "{msg}");
        }
        PlantError::Io { .. }
        | PlantError::UnknownVaried { .. }
        | PlantError::TooFewPoints { .. }
        | PlantError::BadScale { .. } => {
            prop_assert!(false, "{e:?} cannot come from a text: {msg}");
        }
    }
    Ok(())
}

/// The paper's plant file as a list of tables, each a list of `key = value` texts, rendered
/// exactly as `UncertaintyBox::to_toml` writes it.
#[derive(Debug, Clone)]
struct PlantDoc {
    tables: Vec<(String, Vec<(String, String)>)>,
    comments: Vec<String>,
}

impl PlantDoc {
    fn paper() -> PlantDoc {
        let a = UncertaintyBox::paper();
        let tables = Param::ALL
            .iter()
            .map(|&p| {
                let r = a.range(p);
                let entries = vec![
                    ("nominal".to_string(), format!("{:e}", r.nominal)),
                    ("min".to_string(), format!("{:e}", r.min)),
                    ("max".to_string(), format!("{:e}", r.max)),
                    ("unit".to_string(), format!("\"{}\"", p.unit())),
                ];
                (p.name().to_string(), entries)
            })
            .collect();
        PlantDoc { tables, comments: Param::ALL.iter().map(|p| p.description().to_string()).collect() }
    }

    fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (i, (name, entries)) in self.tables.iter().enumerate() {
            out.push(format!("# {}", self.comments.get(i).map_or("", |s| s.as_str())));
            out.push(format!("[{name}]"));
            out.extend(entries.iter().map(|(k, v)| format!("{k} = {v}")));
            out.push(String::new());
        }
        out
    }

    fn render(&self) -> String {
        self.lines().iter().map(|l| format!("{l}\n")).collect()
    }

    /// 1-based line of the `n`-th line equal to `line`.
    fn line_of(&self, line: &str, n: usize) -> usize {
        self.lines().iter().enumerate().filter(|(_, l)| *l == line).nth(n).map(|(i, _)| i + 1).unwrap()
    }
}

/// Values a TOML field may be replaced by.
const TOML_TOKENS: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "NaN",
    "Infinity",
    "-1",
    "0",
    "-0.0",
    "+0.0",
    "1",
    "1e400",
    "-1e400",
    "1e-400",
    "4.9e-324",
    "1.7976931348623157e308",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "-9223372036854775809",
    "99999999999999999999",
    "0x7fffffffffffffff",
    "0xffffffffffffffff",
    "0o777",
    "0b101",
    "1_000",
    "1__0",
    "01",
    "1.",
    ".5",
    "1e",
    "\"75e3\"",
    "'N/m'",
    "\"\"",
    "\"\"\"N/m\"\"\"",
    "\"unterminated",
    "[]",
    "[1, 2]",
    "[[1], \"a\"]",
    "{}",
    "{ nominal = 1 }",
    "true",
    "false",
    "1979-05-27",
    "07:32:00",
    "1979-05-27T07:32:00Z",
    "",
    "=",
    "[",
    "# comment",
];

/// The units of Table 1's parameters as plant files of 0.1.0 wrote them, in `Param::ALL`'s order:
/// still accepted beside the Modelica spelling.
const LEGACY_UNITS: [&str; 10] = ["N/m", "m^2/s", "m^3/(Pa s)", "m^3/Pa", "N s/m", "kg", "m^2", "m^2", "m/V", "s"];

/// Units a plant file may give instead of the SI one.
const UNITS: &[&str] = &[
    "N/m",
    "m2/s",
    "m3/(Pa.s)",
    "m3/Pa",
    "N.s/m",
    "m^3/(Pa s)",
    "N s/m",
    "kg",
    "m2",
    "m/V",
    "s",
    "kN/m",
    "",
    " N/m",
    "N/m ",
    "n/m",
    "µm",
    "m³/Pa",
    "ms",
    "\\u0041",
];

/// Names that are neither a parameter nor a field.
const STRANGERS: &[&str] = &[
    "kv",
    "Ke",
    "KE",
    "mass",
    "nominal2",
    "Min",
    "MAX",
    "units",
    "x",
    "\"quoted key\"",
    "\"new\\nline\"",
    "a.b",
    "''",
];

/// The key a name of [`STRANGERS`] is in TOML: a quoted key unquoted (`\n` is a newline), the first
/// part of a dotted key (the rest are tables inside it).
fn toml_key(name: &str) -> String {
    if let Some(quoted) = name.strip_prefix('"') {
        quoted.trim_end_matches('"').replace("\\n", "\n")
    } else if let Some(literal) = name.strip_prefix('\'') {
        literal.trim_end_matches('\'').to_string()
    } else {
        name.split('.').next().unwrap().to_string()
    }
}

#[derive(Debug, Clone)]
enum PlantMutation {
    Replace { table: usize, key: usize, token: &'static str },
    DeleteKey { table: usize, key: usize },
    DuplicateKey { table: usize, key: usize },
    RenameKey { table: usize, key: usize, to: &'static str },
    DeleteTable { table: usize },
    DuplicateTable { table: usize },
    RenameTable { table: usize, to: &'static str },
    SwapMinMax { table: usize },
    NominalOutside { table: usize, above: bool },
    Unit { table: usize, unit: &'static str },
    DeleteLine { line: Index },
    DuplicateLine { line: Index },
    SwapLines { a: Index, b: Index },
}

fn plant_mutation() -> impl Strategy<Value = PlantMutation> {
    use PlantMutation::*;
    let t = 0..10usize;
    let k = 0..4usize;
    prop_oneof![
        4 => (t.clone(), k.clone(), prop::sample::select(TOML_TOKENS))
            .prop_map(|(table, key, token)| Replace { table, key, token }),
        1 => (t.clone(), k.clone()).prop_map(|(table, key)| DeleteKey { table, key }),
        1 => (t.clone(), k.clone()).prop_map(|(table, key)| DuplicateKey { table, key }),
        1 => (t.clone(), k, prop::sample::select(STRANGERS)).prop_map(|(table, key, to)| RenameKey { table, key, to }),
        1 => t.clone().prop_map(|table| DeleteTable { table }),
        1 => t.clone().prop_map(|table| DuplicateTable { table }),
        1 => (t.clone(), prop::sample::select(STRANGERS)).prop_map(|(table, to)| RenameTable { table, to }),
        1 => t.clone().prop_map(|table| SwapMinMax { table }),
        1 => (t.clone(), any::<bool>()).prop_map(|(table, above)| NominalOutside { table, above }),
        1 => (t, prop::sample::select(UNITS)).prop_map(|(table, unit)| Unit { table, unit }),
        1 => any::<Index>().prop_map(|line| DeleteLine { line }),
        1 => any::<Index>().prop_map(|line| DuplicateLine { line }),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| SwapLines { a, b }),
    ]
}

/// What the reader must answer to a mutated plant file.
#[derive(Debug)]
enum PlantExpect {
    /// Exactly this error.
    Error(PlantError),
    /// A syntax error on this line.
    SyntaxAt(usize),
    /// Accepted, or an error naming this parameter (and this field, if the error names one), or a
    /// syntax error.
    About { param: String, field: String },
    /// Only the general properties.
    Anything,
}

fn mutate_plant(m: &PlantMutation) -> (String, PlantExpect) {
    use PlantMutation::*;
    let paper = UncertaintyBox::paper();
    let mut doc = PlantDoc::paper();
    let name = |t: usize| Param::ALL[t].name().to_string();
    let expect = match *m {
        Replace { table, key, token } => {
            doc.tables[table].1[key].1 = token.to_string();
            PlantExpect::About { param: name(table), field: FIELDS[key].into() }
        }
        DeleteKey { table, key } => {
            doc.tables[table].1.remove(key);
            PlantExpect::Error(PlantError::MissingField { param: name(table), field: FIELDS[key].into() })
        }
        DuplicateKey { table, key } => {
            let entry = doc.tables[table].1[key].clone();
            doc.tables[table].1.push((entry.0.clone(), "1".into()));
            return (doc.render(), PlantExpect::SyntaxAt(doc.line_of(&format!("{} = 1", entry.0), 0)));
        }
        RenameKey { table, key, to } => {
            doc.tables[table].1[key].0 = to.to_string();
            // A dotted key is a nested table: the unknown key is its first part.
            PlantExpect::Error(PlantError::UnknownKey { param: name(table), key: toml_key(to) })
        }
        DeleteTable { table } => {
            doc.tables.remove(table);
            doc.comments.remove(table);
            PlantExpect::Error(PlantError::MissingParameter { param: name(table) })
        }
        DuplicateTable { table } => {
            let copy = doc.tables[table].clone();
            doc.tables.push(copy);
            return (doc.render(), PlantExpect::SyntaxAt(doc.line_of(&format!("[{}]", name(table)), 1)));
        }
        RenameTable { table, to } => {
            doc.tables[table].0 = to.to_string();
            PlantExpect::Error(PlantError::UnknownParameter { name: toml_key(to), allowed: Param::names() })
        }
        SwapMinMax { table } => {
            let r = paper.range(Param::ALL[table]);
            doc.tables[table].1.swap(1, 2);
            doc.tables[table].1[1].0 = "min".into();
            doc.tables[table].1[2].0 = "max".into();
            PlantExpect::Error(PlantError::MinAboveMax { param: name(table), min: r.max, max: r.min })
        }
        NominalOutside { table, above } => {
            let r = paper.range(Param::ALL[table]);
            let nominal = if above { r.max + (r.max - r.min) } else { r.min - (r.max - r.min) };
            doc.tables[table].1[0].1 = format!("{nominal:e}");
            if above || nominal > 0.0 {
                PlantExpect::Error(PlantError::NominalOutOfRange {
                    param: name(table),
                    nominal,
                    min: r.min,
                    max: r.max,
                })
            } else {
                PlantExpect::About { param: name(table), field: "nominal".into() }
            }
        }
        Unit { table, unit } => {
            doc.tables[table].1[3].1 = format!("\"{unit}\"");
            let p = Param::ALL[table];
            // `\u0041` is TOML's escape for `A`.
            let found = unit.replace("\\u0041", "A");
            if found == p.unit() || found == LEGACY_UNITS[table] {
                PlantExpect::Anything
            } else {
                PlantExpect::Error(PlantError::WrongUnit { param: name(table), found, expected: p.unit().into() })
            }
        }
        DeleteLine { line } => {
            let mut lines = doc.lines();
            lines.remove(line.index(lines.len()));
            return (lines.iter().map(|l| format!("{l}\n")).collect(), PlantExpect::Anything);
        }
        DuplicateLine { line } => {
            let mut lines = doc.lines();
            let i = line.index(lines.len());
            lines.insert(i, lines[i].clone());
            return (lines.iter().map(|l| format!("{l}\n")).collect(), PlantExpect::Anything);
        }
        SwapLines { a, b } => {
            let mut lines = doc.lines();
            let n = lines.len();
            lines.swap(a.index(n), b.index(n));
            return (lines.iter().map(|l| format!("{l}\n")).collect(), PlantExpect::Anything);
        }
    };
    (doc.render(), expect)
}

#[test]
fn the_plant_model_of_the_fuzzer_is_the_paper_file() {
    assert_eq!(PlantDoc::paper().render(), UncertaintyBox::paper().to_toml());
    assert_eq!(UncertaintyBox::from_toml_str(&PlantDoc::paper().render()).unwrap(), UncertaintyBox::paper());
}

/// Arbitrary text: Unicode strings, lossy byte soups, and soups of a reader's alphabet (`soup`,
/// a regex).
fn arbitrary_text(soup: &'static str) -> impl Strategy<Value = String> {
    prop_oneof![
        any::<String>(),
        prop::collection::vec(any::<u8>(), 0..400).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        soup,
    ]
}

/// (a) Arbitrary text: Unicode strings, lossy byte soups, TOML-alphabet soups.
#[test]
fn plant_reader_survives_arbitrary_text() {
    fuzz(20_000, arbitrary_text("[\\[\\]a-zA-Z0-9_=\"'.,{}# \n\t+\\-:]{0,300}"), |text| check_plant(&text).map(|_| ()));
}

/// (a) The valid file cut short, or with random text spliced in at a random place.
#[test]
fn plant_reader_survives_spliced_files() {
    let strategy = (any::<Index>(), any::<Index>(), "[\\[\\]a-z0-9_=\"'.,{}# \n+\\-]{0,12}");
    fuzz(10_000, strategy, |(at, cut, insert)| {
        let text = UncertaintyBox::paper().to_toml();
        let at = floor_char_boundary(&text, at.index(text.len() + 1));
        let truncated = &text[..floor_char_boundary(&text, cut.index(text.len() + 1))];
        let _ = check_plant(truncated)?;
        let _ = check_plant(&format!("{}{insert}{}", &text[..at], &text[at..]))?;
        Ok(())
    });
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// (b) Structured mutations of the paper's plant file, each with the error it must give.
#[test]
fn plant_reader_names_the_mutated_field() {
    fuzz(30_000, plant_mutation(), |m| {
        let (text, expect) = mutate_plant(&m);
        let result = check_plant(&text)?;
        match (&expect, &result) {
            (PlantExpect::Error(want), Err(got)) => prop_assert_eq!(got, want, "{:?} on {:?}", m, text),
            (PlantExpect::Error(want), Ok(_)) => prop_assert!(false, "accepted; {want:?} expected for {m:?}"),
            (PlantExpect::SyntaxAt(line), Err(PlantError::Syntax { line: got, .. })) => {
                prop_assert_eq!(got, line, "{:?}: {}", m, result.as_ref().unwrap_err())
            }
            (PlantExpect::SyntaxAt(_), _) => prop_assert!(false, "{m:?}: syntax error expected, got {result:?}"),
            (PlantExpect::About { param, field }, Err(e)) => {
                let ok = match e {
                    PlantError::Syntax { .. } => true,
                    PlantError::MissingField { param: p, field: f }
                    | PlantError::WrongType { param: p, field: f, .. }
                    | PlantError::BadNumber { param: p, field: f, .. }
                    | PlantError::NotFinite { param: p, field: f, .. }
                    | PlantError::Unphysical { param: p, field: f, .. } => p == param && f == field,
                    PlantError::WrongUnit { param: p, .. } => p == param && field == "unit",
                    PlantError::MinAboveMax { param: p, .. } | PlantError::NominalOutOfRange { param: p, .. } => {
                        p == param && field != "unit"
                    }
                    _ => false,
                };
                prop_assert!(ok, "{m:?}: the error should name `{param}` and `{field}`: {e}");
            }
            (PlantExpect::About { .. }, Ok(_)) => {
                // Accepted: the token is a number for nominal, min or max, the unit for unit.
                if let PlantMutation::Replace { table, key, token } = m.clone() {
                    let value =
                        toml::from_str::<toml::Table>(&format!("x = {token}")).ok().and_then(|t| t.get("x").cloned());
                    let fits = match value {
                        Some(toml::Value::Float(_) | toml::Value::Integer(_)) => key < 3,
                        Some(toml::Value::String(s)) => key == 3 && s == Param::ALL[table].unit(),
                        _ => false,
                    };
                    prop_assert!(fits, "{}.{} = {token} accepted", Param::ALL[table].name(), FIELDS[key]);
                }
            }
            (PlantExpect::Anything, _) => {}
        }
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------------
// Design files

/// The JSON paths a design error may name.
const TF_FIELDS: [&str; 4] = ["controller", "prefilter", "specs.upper", "specs.lower"];

/// The weights of the weighted specs the fuzzed design carries, in reading order.
const WEIGHT_FIELDS: [&str; 3] =
    ["specs.sensitivity.weight", "specs.input_disturbance.weight", "specs.control_effort.weight"];

/// The JSON path an error names (`""` for the top level).
fn design_error_path(e: &DesignError) -> Option<String> {
    match e {
        DesignError::Syntax { field, .. }
        | DesignError::Format { field, .. }
        | DesignError::Empty { field, .. }
        | DesignError::ZeroPolynomial { field, .. }
        | DesignError::BadSpec { field, .. }
        | DesignError::TooLong { field, .. }
        | DesignError::Coefficient { field, .. }
        | DesignError::NoResponse { field, .. } => Some(field.clone()),
        DesignError::Lti(LtiError::Improper { what, .. }) => Some(what.clone()),
        _ => None,
    }
}

fn check_design(text: &str) -> Result<Result<Design, DesignError>, TestCaseError> {
    check_reader("design", text, Design::from_json, check_accepted_design, check_design_error)
}

fn check_accepted_design(text: &str, d: &Design) -> Result<(), TestCaseError> {
    let tfs = [&d.controller, &d.prefilter, &d.specs.upper, &d.specs.lower];
    for (tf, name) in tfs.iter().zip(TF_FIELDS) {
        for poly in [&tf.num, &tf.den] {
            prop_assert!(poly.coeffs().iter().all(|c| c.is_finite()), "{name}: {poly:?} from {text:?}");
            prop_assert!(!poly.is_zero(), "{name}: zero polynomial accepted from {text:?}");
        }
    }
    let weights = d.specs.weighted.iter().map(|w| &w.weight);
    for tf in [&d.controller, &d.prefilter].into_iter().chain(weights) {
        prop_assert!(tf.num.degree() <= tf.den.degree(), "improper {tf:?} accepted from {text:?}");
    }
    for w in &d.specs.weighted {
        prop_assert!(w.from.is_finite() && w.from > 0.0 && w.to.is_finite() && w.to > w.from, "{w:?} from {text:?}");
        for poly in [&w.weight.num, &w.weight.den] {
            prop_assert!(poly.coeffs().iter().all(|c| c.is_finite()) && !poly.is_zero(), "{w:?} from {text:?}");
        }
    }
    let w = &d.specs.frequencies;
    prop_assert!(!w.is_empty() && w.iter().all(|w| w.is_finite() && *w > 0.0), "{w:?} from {text:?}");
    prop_assert!(w.windows(2).all(|p| p[0] < p[1]), "unsorted {w:?} from {text:?}");
    prop_assert!(d.specs.m.is_finite() && d.specs.m > 0.0, "m = {} from {text:?}", d.specs.m);
    let again = Design::from_json(&d.to_json());
    prop_assert_eq!(again.as_ref(), Ok(d), "to_json of the accepted {:?} does not read back", text);
    Ok(())
}

/// The keys of a JSON path as the reader writes it (`specs.upper.den[2]`, `specs["odd key"]`),
/// indices dropped; `None` if it does not parse.
fn path_keys(path: &str) -> Option<Vec<String>> {
    let mut keys = Vec::new();
    let mut rest = path;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("[\"") {
            // A quoted key is written with its JSON escapes: it ends at the first unescaped `"`.
            let mut chars = r.char_indices();
            let end = loop {
                match chars.next()? {
                    (_, '\\') => {
                        chars.next()?;
                    }
                    (i, '"') => break i,
                    _ => {}
                }
            };
            keys.push(r[..end].to_string());
            rest = r[end..].strip_prefix("\"]")?;
        } else if let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            r[..end].parse::<usize>().ok()?;
            rest = &r[end + 1..];
        } else {
            let r = if rest.len() == path.len() { rest } else { rest.strip_prefix('.')? };
            let end = r.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(r.len());
            if end == 0 {
                return None;
            }
            keys.push(r[..end].to_string());
            rest = &r[end..];
        }
    }
    Some(keys)
}

/// `parent` joined with `key` the way the reader writes paths.
fn join_key(parent: &str, key: &str) -> String {
    if !key.is_empty() && key.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
        if parent.is_empty() { key.to_string() } else { format!("{parent}.{key}") }
    } else {
        format!("{parent}[\"{key}\"]")
    }
}

/// Whether `path` is a plausible JSON path of `text`: it parses, and every key in it is written
/// in the text.
fn path_in_text(path: &str, text: &str) -> bool {
    // The reader escapes control characters in the keys it names.
    let text = escaped(text);
    path_keys(path).is_some_and(|keys| keys.iter().all(|k| text.contains(&format!("\"{k}"))))
}

fn check_design_error(text: &str, e: &DesignError) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(!msg.contains('\n') && !msg.is_empty(), "not one line: {msg:?} for {text:?}");
    let has_position = msg.contains(" at line ") && msg.contains(" column ");
    match e {
        DesignError::Syntax { field, .. } => {
            prop_assert!(has_position, "syntax error without line and column: {msg}");
            prop_assert!(
                field.is_empty() || (msg.contains(&format!("`{field}`")) && path_in_text(field, text)),
                "{msg}"
            );
        }
        DesignError::Format { field, .. } => {
            prop_assert!(has_position, "{msg}");
            if field.is_empty() {
                prop_assert!(msg.contains("field `") || msg.contains("expected an object"), "names no field: {msg}");
            } else {
                prop_assert!(msg.contains(&format!("`{field}`")) && path_in_text(field, text), "{msg} for {text:?}");
            }
        }
        DesignError::Empty { field, .. } | DesignError::ZeroPolynomial { field, .. } => {
            let known = TF_FIELDS
                .iter()
                .chain(&WEIGHT_FIELDS)
                .any(|t| *field == format!("{t}.num") || *field == format!("{t}.den"))
                || field == "specs.frequencies";
            prop_assert!(known && msg.contains(&format!("`{field}`")), "{msg}");
        }
        DesignError::BadSpec { field, value, .. } => {
            let range =
                Weighted::ALL.iter().any(|k| ["from", "to"].iter().any(|e| *field == format!("specs.{}.{e}", k.key())));
            let known = field == "specs.m" || field.starts_with("specs.frequencies[") || range;
            prop_assert!(known && msg.contains(&format!("`{field}`")) && msg.contains(&format!("{value:?}")), "{msg}");
        }
        DesignError::TooLong { field, len, max, .. } => {
            let array = TF_FIELDS
                .iter()
                .chain(&WEIGHT_FIELDS)
                .any(|t| *field == format!("{t}.num") || *field == format!("{t}.den"))
                || field == "specs.frequencies";
            prop_assert!(array && len > max && msg.contains(&format!("`{field}`")), "{msg}");
        }
        DesignError::Coefficient { field, value, min, max } => {
            let (array, _) = field.rsplit_once('[').unwrap_or((field, ""));
            let known = TF_FIELDS
                .iter()
                .chain(&WEIGHT_FIELDS)
                .any(|t| array == format!("{t}.num") || array == format!("{t}.den"));
            let outside = *value != 0.0 && !(*min..=*max).contains(&value.abs());
            prop_assert!(known && outside && msg.contains(&format!("`{field}`")), "{msg}");
        }
        DesignError::NoResponse { field, frequency } => {
            let known = TF_FIELDS.contains(&field.as_str()) || WEIGHT_FIELDS.contains(&field.as_str());
            prop_assert!(known && frequency.is_finite() && msg.contains(&format!("`{field}`")), "{msg}");
        }
        DesignError::Lti(LtiError::Improper { what, num_degree, den_degree }) => {
            let known = what == "controller" || what == "prefilter" || WEIGHT_FIELDS.contains(&what.as_str());
            prop_assert!(known && num_degree > den_degree, "{msg}");
            prop_assert!(msg.contains(what.as_str()) && msg.contains("improper"), "{msg}");
        }
        DesignError::Lti(_) | DesignError::Io { .. } => prop_assert!(false, "{e:?} names no JSON field: {msg}"),
    }
    Ok(())
}

/// One step of a JSON path.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Idx(usize),
}

fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => s = join_key(&s, k),
            Seg::Idx(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Every path of `v` (objects' keys and arrays' elements), in document order.
fn all_paths(v: &serde_json::Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, child) in map {
                prefix.push(Seg::Key(k.clone()));
                out.push(prefix.clone());
                all_paths(child, prefix, out);
                prefix.pop();
            }
        }
        serde_json::Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                prefix.push(Seg::Idx(i));
                out.push(prefix.clone());
                all_paths(child, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// Values a JSON value may be replaced by.
const JSON_TOKENS: &[&str] = &[
    "NaN",
    "Infinity",
    "-Infinity",
    "nan",
    "inf",
    "-1",
    "0",
    "-0.0",
    "1",
    "1e400",
    "-1e400",
    "1e-400",
    "5e-324",
    "123456789012345678901234567890",
    "-123456789012345678901234567890",
    "18446744073709551616",
    "\"1.0\"",
    "\"\"",
    "[]",
    "[1, 2]",
    "[[1]]",
    "[[1], [1]]",
    "[\"a\"]",
    "{}",
    "{\"num\": [1], \"den\": [1]}",
    "true",
    "false",
    "null",
    "",
    "-",
    "1.",
    ".5",
    "01",
    "0x10",
    "1e",
    "+1",
];

#[derive(Debug, Clone)]
enum JsonEdit {
    /// Replace the value at the path by a token.
    Replace(&'static str),
    /// Drop the key (or array element) at the path.
    Delete,
    /// Write the key twice.
    Duplicate,
    /// Rename the key.
    Rename(&'static str),
    /// Add an unknown key next to the one at the path.
    Insert(&'static str),
}

/// Renders `v` as JSON, one value per line, applying `edit` at `at`.
fn render_json(v: &serde_json::Value, path: &mut Vec<Seg>, at: &[Seg], edit: &JsonEdit, out: &mut String) {
    let here = path.as_slice() == at;
    if here && let JsonEdit::Replace(token) = edit {
        out.push_str(token);
        return;
    }
    match v {
        serde_json::Value::Object(map) => {
            let mut items = Vec::new();
            for (k, child) in map {
                let (target, value) = render_child(child, Seg::Key(k.clone()), path, at, edit);
                match (target, edit) {
                    (true, JsonEdit::Delete) => {}
                    (true, JsonEdit::Duplicate) => {
                        items.push(format!("\"{k}\": {value}"));
                        items.push(format!("\"{k}\": {value}"));
                    }
                    (true, JsonEdit::Rename(to)) => items.push(format!("\"{to}\": {value}")),
                    (true, JsonEdit::Insert(key)) => {
                        items.push(format!("\"{k}\": {value}"));
                        items.push(format!("\"{key}\": 1"));
                    }
                    _ => items.push(format!("\"{k}\": {value}")),
                }
            }
            out.push_str(&format!("{{\n{}\n}}", items.join(",\n")));
        }
        serde_json::Value::Array(list) => {
            let mut items = Vec::new();
            for (i, child) in list.iter().enumerate() {
                let (target, value) = render_child(child, Seg::Idx(i), path, at, edit);
                match (target, edit) {
                    (true, JsonEdit::Delete) => {}
                    (true, JsonEdit::Duplicate) => {
                        items.push(value.clone());
                        items.push(value);
                    }
                    _ => items.push(value),
                }
            }
            out.push_str(&format!("[\n{}\n]", items.join(",\n")));
        }
        other => out.push_str(&other.to_string()),
    }
}

/// Renders the member `child` at `seg` below `path`: whether it is the edit's target, and its text.
fn render_child(
    child: &serde_json::Value,
    seg: Seg,
    path: &mut Vec<Seg>,
    at: &[Seg],
    edit: &JsonEdit,
) -> (bool, String) {
    path.push(seg);
    let target = path.as_slice() == at;
    let mut value = String::new();
    render_json(child, path, at, edit, &mut value);
    path.pop();
    (target, value)
}

/// The paper's design with one weighted spec of each kind, so that every key of the format is
/// mutated.
fn fuzzed_design() -> Design {
    let weight = |num: &[f64], den: &[f64]| Tf::new(num.to_vec(), den.to_vec(), "weight").unwrap();
    let mut d = Design::paper();
    d.specs = d
        .specs
        .with(WeightedSpec::peak(Weighted::Sensitivity, 2.0))
        .with(WeightedSpec { kind: Weighted::InputDisturbance, weight: weight(&[700.0], &[1.0]), from: 0.01, to: 10.0 })
        .with(WeightedSpec {
            kind: Weighted::ControlEffort,
            weight: weight(&[0.01, 0.04], &[1.0, 10.0]),
            from: 0.05,
            to: 500.0,
        });
    d
}

fn paper_json() -> serde_json::Value {
    serde_json::from_str(&fuzzed_design().to_json()).unwrap()
}

/// Whether the error's path is about `at`: one of the two (indices dropped) is a prefix of the
/// other, component by component.
fn related(error_path: &str, at: &str) -> bool {
    let (Some(a), Some(b)) = (path_keys(error_path), path_keys(at)) else { return false };
    let n = a.len().min(b.len());
    a[..n] == b[..n]
}

/// Text-level mutations: a key deleted, duplicated, renamed or added, a value replaced.
#[test]
fn design_reader_names_the_mutated_path() {
    let value = paper_json();
    let mut paths = Vec::new();
    all_paths(&value, &mut Vec::new(), &mut paths);
    let edit = prop_oneof![
        4 => prop::sample::select(JSON_TOKENS).prop_map(JsonEdit::Replace),
        1 => Just(JsonEdit::Delete),
        1 => Just(JsonEdit::Duplicate),
        1 => prop::sample::select(&["nums", "Num", "gain", "", "m ", "controler"][..]).prop_map(JsonEdit::Rename),
        1 => prop::sample::select(&["gain", "order", "comment", "nu"][..]).prop_map(JsonEdit::Insert),
    ];
    fuzz(30_000, (any::<Index>(), edit), |(i, edit)| {
        let at = &paths[i.index(paths.len())];
        let mut text = String::new();
        render_json(&value, &mut Vec::new(), at, &edit, &mut text);
        let result = check_design(&text)?;
        let at_key = matches!(at.last(), Some(Seg::Key(_)));
        let parent = path_string(&at[..at.len() - 1]);
        let here = path_string(at);
        let Err(e) = &result else {
            // Accepted: only a number replaced by another number can be (no other form of a value
            // is read, such as a transfer function written as `[[num], [den]]`), or an array of numbers by
            // another, or an object by one with the same keys.
            if let JsonEdit::Replace(token) = &edit {
                let original = at.iter().fold(&value, |v, seg| match seg {
                    Seg::Key(k) => &v[k.as_str()],
                    Seg::Idx(i) => &v[*i],
                });
                let same_kind = if original.is_number() {
                    serde_json::from_str::<f64>(token).is_ok()
                } else if original.is_array() {
                    serde_json::from_str::<Vec<f64>>(token).is_ok()
                } else {
                    let keys = |v: &serde_json::Value| v.as_object().map(|m| m.keys().cloned().collect::<Vec<_>>());
                    serde_json::from_str::<serde_json::Value>(token).is_ok_and(|t| keys(&t) == keys(original))
                };
                prop_assert!(same_kind, "`{here}` = {token} accepted");
            }
            return Ok(());
        };
        let msg = e.to_string();
        let key = match at.last() {
            Some(Seg::Key(k)) => k.clone(),
            _ => String::new(),
        };
        match &edit {
            JsonEdit::Delete if at_key => {
                let ok = matches!(e, DesignError::Format { field, .. } if *field == parent)
                    && msg.contains(&format!("missing field `{key}`"));
                prop_assert!(ok, "deleted `{here}`: {msg}");
            }
            JsonEdit::Duplicate if at_key => {
                let ok = matches!(e, DesignError::Format { field, .. } if *field == here)
                    && msg.contains(&format!("duplicate field `{key}`"));
                prop_assert!(ok, "duplicated `{here}`: {msg}");
            }
            JsonEdit::Rename(to) | JsonEdit::Insert(to) if at_key => {
                let new = join_key(&parent, to);
                let ok = matches!(e, DesignError::Format { field, .. } if *field == new)
                    && msg.contains(&format!("unknown field `{to}`"));
                prop_assert!(ok, "`{here}` renamed or joined by `{to}`: {msg}");
            }
            JsonEdit::Replace(_) => {
                let path = design_error_path(e).unwrap_or_default();
                let syntax = matches!(e, DesignError::Syntax { .. }) && !msg.contains("number out of range");
                // `from` and `to` are checked as a pair: `to` must exceed `from`, whichever moved.
                let pair = |p: &str| p.strip_suffix(".from").or_else(|| p.strip_suffix(".to")).map(String::from);
                let same_range = pair(&path).is_some() && pair(&path) == pair(&here);
                prop_assert!(
                    syntax || related(&path, &here) || same_range,
                    "`{here}` replaced: the error is about `{path}`: {msg}"
                );
            }
            _ => {
                // An array element deleted or duplicated: a shape error about that array.
                let path = design_error_path(e).unwrap_or_default();
                prop_assert!(related(&path, &here), "`{here}` edited: the error is about `{path}`: {msg}");
            }
        }
        Ok(())
    });
}

#[derive(Debug, Clone)]
enum TfShape {
    Empty,
    Zeros(usize),
    LeadingZeros(usize),
    Coefficients(Vec<f64>),
}

/// Coefficients, some of them degenerate: zero, negative, tiny, huge.
fn coefficient() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(1.0),
        Just(-1.0),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        Just(f64::MAX),
        Just(-f64::MAX),
        -1e6..1e6f64,
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
    ]
}

fn tf_shape() -> impl Strategy<Value = TfShape> {
    prop_oneof![
        Just(TfShape::Empty),
        (1..6usize).prop_map(TfShape::Zeros),
        (1..4usize).prop_map(TfShape::LeadingZeros),
        prop::collection::vec(coefficient(), 1..8).prop_map(TfShape::Coefficients),
    ]
}

#[derive(Debug, Clone)]
enum SpecsEdit {
    Frequencies(Vec<f64>),
    M(f64),
    /// The range of the weighted spec `Weighted::ALL[kind]`.
    Range {
        kind: usize,
        from: f64,
        to: f64,
    },
}

/// A fault the reader must report: of a transfer function, or of a spec value (its JSON path).
enum Fault {
    Tf(String),
    Spec(String),
}

fn specs_edit() -> impl Strategy<Value = SpecsEdit> {
    let w = prop_oneof![
        Just(0.0),
        Just(-1.0),
        Just(1.0),
        Just(5e-324),
        1e-3..1e3f64,
        any::<f64>().prop_filter("finite", |x| x.is_finite())
    ];
    prop_oneof![
        prop::collection::vec(w.clone(), 0..12).prop_map(SpecsEdit::Frequencies),
        prop_oneof![Just(0.0), Just(-0.0), Just(-1.4), Just(1.4), Just(5e-324), Just(f64::MAX), -10.0..10.0f64]
            .prop_map(SpecsEdit::M),
        (0..3usize, w.clone(), w).prop_map(|(kind, from, to)| SpecsEdit::Range { kind, from, to }),
    ]
}

/// A frequency the reader takes: within `FREQUENCY_RANGE`.
fn in_range(w: f64) -> bool {
    let (lo, hi) = FREQUENCY_RANGE;
    (lo..=hi).contains(&w)
}

/// What the reader must say about a frequency list: `None` if it is valid, else the first bad
/// index (or the empty list).
fn first_bad_frequency(w: &[f64]) -> Option<String> {
    if w.is_empty() {
        return Some("specs.frequencies".into());
    }
    (0..w.len()).find(|&i| !(in_range(w[i]) && (i == 0 || w[i] > w[i - 1]))).map(|i| format!("specs.frequencies[{i}]"))
}

/// The first coefficient outside `COEFFICIENT_RANGE` in magnitude (0 aside).
fn first_bad_coefficient(c: &[f64]) -> Option<usize> {
    let (min, max) = COEFFICIENT_RANGE;
    c.iter().position(|&x| x != 0.0 && !(min..=max).contains(&x.abs()))
}

/// `|p(jw)|` of descending coefficients, by Horner's rule in complex numbers.
fn magnitude_at(p: &[f64], w: f64) -> f64 {
    let s = Complex64::new(0.0, w);
    p.iter().fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c).norm()
}

/// Semantic mutations: degenerate transfer functions and specs, written as valid JSON.
#[test]
fn design_reader_checks_transfer_functions_and_specs() {
    let strategy = (0..7usize, any::<bool>(), tf_shape(), prop::option::of(specs_edit()));
    fuzz(20_000, strategy, |(which, num, shape, specs)| {
        let mut v = paper_json();
        let tf_path = if which < 4 { TF_FIELDS[which] } else { WEIGHT_FIELDS[which - 4] };
        let key = if num { "num" } else { "den" };
        let slot = tf_path.split('.').fold(&mut v, |v, k| &mut v[k]);
        let original: Vec<f64> = serde_json::from_value(slot[key].clone()).unwrap();
        let coeffs = match &shape {
            TfShape::Empty => vec![],
            TfShape::Zeros(n) => vec![0.0; *n],
            TfShape::LeadingZeros(n) => [vec![0.0; *n], original.clone()].concat(),
            TfShape::Coefficients(c) => c.clone(),
        };
        slot[key] = serde_json::json!(coeffs);
        let other: Vec<f64> = serde_json::from_value(slot[if num { "den" } else { "num" }].clone()).unwrap();
        match &specs {
            Some(SpecsEdit::Frequencies(w)) => v["specs"]["frequencies"] = serde_json::json!(w),
            Some(SpecsEdit::M(m)) => v["specs"]["m"] = serde_json::json!(m),
            Some(SpecsEdit::Range { kind, from, to }) => {
                let entry = &mut v["specs"][Weighted::ALL[*kind].key()];
                (entry["from"], entry["to"]) = (serde_json::json!(from), serde_json::json!(to));
            }
            None => {}
        }
        let text = if which % 2 == 0 { v.to_string() } else { serde_json::to_string_pretty(&v).unwrap() };
        let result = check_design(&text)?;

        // The first fault in reading order: this transfer function, then the specs.
        let field = format!("{tf_path}.{key}");
        let degree = |c: &[f64]| c.iter().position(|&x| x != 0.0).map(|first| c.len() - 1 - first);
        let (n_deg, d_deg) = if num { (degree(&coeffs), degree(&other)) } else { (degree(&other), degree(&coeffs)) };
        let tf_fault = if coeffs.is_empty() {
            Some(format!("empty {field}"))
        } else if degree(&coeffs).is_none() {
            Some(format!("zero {field}"))
        } else if let Some(i) = first_bad_coefficient(&coeffs) {
            Some(format!("coefficient {field}[{i}]"))
        } else if !(2..4).contains(&which) && n_deg > d_deg {
            Some(format!("improper {tf_path}"))
        } else {
            None
        };
        let spec_fault = match &specs {
            Some(SpecsEdit::Frequencies(w)) => first_bad_frequency(w),
            Some(SpecsEdit::M(m)) if *m <= 0.0 => Some("specs.m".into()),
            _ => None,
        };
        // A weighted spec is read after the others, its weight before its range.
        let range_fault = match &specs {
            Some(SpecsEdit::Range { kind, from, to }) => {
                let key = Weighted::ALL[*kind].key();
                if !in_range(*from) {
                    Some(format!("specs.{key}.from"))
                } else if !in_range(*to) || *to <= *from {
                    Some(format!("specs.{key}.to"))
                } else {
                    None
                }
            }
            _ => None,
        };
        // The faults in reading order; the reader reports the first.
        let weighted_tf = |k: usize| if which == 4 + k { tf_fault.clone().map(Fault::Tf) } else { None };
        let weighted_range = |k: usize| match &specs {
            Some(SpecsEdit::Range { kind, .. }) if *kind == k => range_fault.clone().map(Fault::Spec),
            _ => None,
        };
        let first = [if which < 4 { tf_fault.clone().map(Fault::Tf) } else { None }, spec_fault.map(Fault::Spec)]
            .into_iter()
            .chain((0..3).flat_map(|k| [weighted_tf(k), weighted_range(k)]))
            .flatten()
            .next();
        let (tf_fault, spec_fault) = match first {
            Some(Fault::Tf(f)) => (Some(f), None),
            Some(Fault::Spec(f)) => (None, Some(f)),
            None => (None, None),
        };
        match (tf_fault, spec_fault, &result) {
            (None, None, Ok(d)) => {
                // Leading zeros are dropped: the design is the paper's.
                if matches!(shape, TfShape::LeadingZeros(_)) && specs.is_none() {
                    prop_assert_eq!(d, &fuzzed_design());
                }
            }
            // Nothing out of range, and a denominator that vanishes on the imaginary axis there.
            (None, None, Err(DesignError::NoResponse { field, frequency })) => {
                let den = if num { &other } else { &coeffs };
                let vanishes = magnitude_at(den, *frequency) == 0.0;
                prop_assert!(field == tf_path && vanishes, "{field} at {frequency} rad/s: {den:?} from {text}");
            }
            (Some(fault), _, Err(e)) => {
                let ok = match e {
                    DesignError::Empty { field: f, .. } => fault == format!("empty {f}"),
                    DesignError::ZeroPolynomial { field: f, .. } => fault == format!("zero {f}"),
                    DesignError::Coefficient { field: f, .. } => fault == format!("coefficient {f}"),
                    DesignError::Lti(LtiError::Improper { what, .. }) => fault == format!("improper {what}"),
                    _ => false,
                };
                prop_assert!(ok, "{fault} expected, got {e}");
            }
            (None, Some(fault), Err(e)) => {
                let ok = match e {
                    DesignError::Empty { field, .. } | DesignError::BadSpec { field, .. } => *field == fault,
                    _ => false,
                };
                prop_assert!(ok, "{fault} expected, got {e}");
            }
            (tf, spec, got) => prop_assert!(false, "expected {tf:?} / {spec:?}, got {got:?} for {text}"),
        }
        Ok(())
    });
}

/// (a) Arbitrary text and the design file cut or spliced.
#[test]
fn design_reader_survives_arbitrary_text() {
    fuzz(20_000, arbitrary_text("[\\[\\]{}\":,0-9.eE+\\- a-z\n\\\\]{0,300}"), |text| check_design(&text).map(|_| ()));
    let strategy = (any::<Index>(), any::<Index>(), "[\\[\\]{}\":,0-9.eE+\\- a-z\n\\\\]{0,12}");
    fuzz(10_000, strategy, |(at, cut, insert)| {
        let text = Design::paper().to_json();
        let at = floor_char_boundary(&text, at.index(text.len() + 1));
        let _ = check_design(&text[..floor_char_boundary(&text, cut.index(text.len() + 1))])?;
        let _ = check_design(&format!("{}{insert}{}", &text[..at], &text[at..]))?;
        Ok(())
    });
}

/// Nesting far beyond what a file needs is refused with a message, not a stack overflow.
#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    for depth in [64, 1000, 100_000] {
        let toml = format!("[ke]\nnominal = {}1{}\n", "[".repeat(depth), "]".repeat(depth));
        let err = UncertaintyBox::from_toml_str(&toml).unwrap_err();
        assert!(!err.to_string().contains('\n') && err.to_string().len() < 300, "{err}");
        let json = format!("{{\"controller\": {{\"num\": {}1{}}}}}", "[".repeat(depth), "]".repeat(depth));
        let err = Design::from_json(&json).unwrap_err().to_string();
        assert!(err.contains("controller.num"), "{err}");
    }
}

// ---------------------------------------------------------------------------------------------
// The design options (what `qft design` passes the engine): every option out of its range is
// refused before any work, with a `BadOption` naming it; none panics.

/// One engine option set out of its range: the field's name and the options.
fn bad_option() -> impl Strategy<Value = (&'static str, Options)> {
    let base = Options::default;
    let real = |values: &'static [f64]| proptest::sample::select(values);
    prop_oneof![
        prop_oneof![0usize..2, 5usize..10_000].prop_map(move |points| ("points", Options { points, ..base() })),
        real(&[0.0, -1.0, 7.0, 11.0, 20.0, f64::NAN, f64::INFINITY])
            .prop_map(move |phase_step| ("phase_step", Options { phase_step, ..base() })),
        real(&[0.0, -0.1, 1.5, f64::NAN, f64::INFINITY])
            .prop_map(move |gain_tol_db| ("gain_tol_db", Options { gain_tol_db, ..base() })),
        prop_oneof![Just(0usize), 9usize..1000]
            .prop_map(move |prefilter_order| ("prefilter_order", Options { prefilter_order, ..base() })),
        (0usize..2).prop_map(move |dense| ("dense", Options { dense, ..base() })),
        real(&[0.0, 1.0, -0.5, 2.0, f64::NAN]).prop_map(move |reserve| ("reserve", Options { reserve, ..base() })),
        (0usize..2000).prop_map(move |budget| ("budget", Options { budget, ..base() })),
        real(&[0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY])
            .prop_map(move |time_limit| ("time_limit", Options { time_limit, ..base() })),
    ]
}

#[test]
fn design_options_out_of_range_are_refused_naming_the_option() {
    let (uncertainty, specs) = (UncertaintyBox::paper(), Specs::paper());
    fuzz(2_000, bad_option(), |(field, options)| {
        let result = catch_unwind(AssertUnwindSafe(|| design(&uncertainty, &specs, &options)))
            .map_err(|p| TestCaseError::fail(format!("panicked: {}", panic_message(p.as_ref()))))?;
        match result {
            Err(QftDesignError::BadOption { field: f, .. }) if f == field => Ok(()),
            Err(e) => Err(TestCaseError::fail(format!("{field}: {e}"))),
            Ok(_) => Err(TestCaseError::fail(format!("{field}: accepted"))),
        }
    });
}

#[test]
fn a_single_design_frequency_is_refused_naming_the_frequencies() {
    let specs = Specs { frequencies: vec![1.0], ..Specs::paper() };
    let err = design(&UncertaintyBox::paper(), &specs, &Options::default()).unwrap_err();
    assert!(matches!(&err, QftDesignError::BadOption { field, .. } if field == "frequencies"), "{err}");
}
