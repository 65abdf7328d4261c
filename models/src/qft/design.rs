//! A QFT design: the feedback controller `K(s)`, the prefilter `F(s)` and the specs they were
//! made for, and its JSON file.
//!
//! ```json
//! {
//!   "controller": {"num": [...], "den": [...]},
//!   "prefilter":  {"num": [...], "den": [...]},
//!   "specs": {
//!     "frequencies": [0.01, 0.05, ...],
//!     "upper": {"num": [...], "den": [...]},
//!     "lower": {"num": [...], "den": [...]},
//!     "m": 1.4,
//!     "sensitivity": {"weight": {"num": [2.0], "den": [1.0]}, "from": 0.01, "to": 1000}
//!   }
//! }
//! ```
//! Coefficients are in descending powers of `s` (python-control order). `sensitivity`,
//! `input_disturbance` and `control_effort` are optional ([`crate::qft::specs::Weighted`]): for
//! every plant, `|1/(1+L)|`, `|G/(1+L)|` (N/V) or `|K/(1+L)|` (V/N) at most `|weight(jw)|` for
//! `from <= w <= to` rad/s. The file is read strictly: an unknown or missing key, a non-finite
//! coefficient, an improper controller, prefilter or weight, or a spec out of range is an error
//! naming the field.
//!
//! The reader also bounds what a file can ask of the programs that take it (`qft analyze`, `qft
//! serve`'s API): at most [`MAX_ORDER`] for every transfer function, at most [`MAX_FREQUENCIES`]
//! design frequencies, every frequency in [`FREQUENCY_RANGE`], every coefficient 0 or of a
//! magnitude in [`COEFFICIENT_RANGE`], and a finite response at every frequency the design is
//! checked at (no pole on the imaginary axis there).

use std::path::Path;

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::lti::tf::{Tf, TfData, logspace};
use crate::qft::DesignError;
use crate::qft::specs::{Specs, Weighted, WeightedSpec, dense_grid};

/// The highest order (degree of `num` or `den`) of any transfer function of a design file. The
/// richest structure of the library is of order 5 and a default prefilter of order 6 at most; the
/// analysis's work grows with the order (every plant's closed loop at every dense frequency, and
/// its Routh array).
pub const MAX_ORDER: usize = 12;

/// The most design frequencies a file may give (each adds a template and its bounds).
pub const MAX_FREQUENCIES: usize = 64;

/// The range, rad/s, of the design frequencies and of the weighted specs' `from` and `to`.
pub const FREQUENCY_RANGE: (f64, f64) = (1e-4, 1e6);

/// The magnitudes a non-zero coefficient may have. With [`MAX_ORDER`] and [`FREQUENCY_RANGE`]
/// every response and every product of the loop polynomials stays finite and normal.
pub const COEFFICIENT_RANGE: (f64, f64) = (1e-100, 1e100);

/// Controller, prefilter and the specs they were designed for.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Feedback controller `K(s)`: `u = K (F r - y)`.
    pub controller: Tf,
    /// Prefilter `F(s)` on the reference.
    pub prefilter: Tf,
    pub specs: Specs,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignData {
    #[serde(deserialize_with = "object")]
    controller: TfData,
    #[serde(deserialize_with = "object")]
    prefilter: TfData,
    #[serde(deserialize_with = "object")]
    specs: SpecsData,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecsData {
    frequencies: Vec<f64>,
    #[serde(deserialize_with = "object")]
    upper: TfData,
    #[serde(deserialize_with = "object")]
    lower: TfData,
    m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "some_object")]
    sensitivity: Option<WeightedData>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "some_object")]
    input_disturbance: Option<WeightedData>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "some_object")]
    control_effort: Option<WeightedData>,
}

impl SpecsData {
    /// The entry of `kind`.
    fn weighted(&mut self, kind: Weighted) -> &mut Option<WeightedData> {
        match kind {
            Weighted::Sensitivity => &mut self.sensitivity,
            Weighted::InputDisturbance => &mut self.input_disturbance,
            Weighted::ControlEffort => &mut self.control_effort,
        }
    }
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WeightedData {
    #[serde(deserialize_with = "object")]
    weight: TfData,
    from: f64,
    to: f64,
}

impl Design {
    /// The paper's design:
    /// `K(s) = (0.004 + 0.002 s + 4.9778e-5 s^2)(0.0623 s + 1) / (s (s/130 + 1)(0.1295 s + 1))`,
    /// `F(s) = (1 + s/16.25)(1 + s/z)(1 + s/conj z) / ((1 + s/104.36)(1 + s/p)(1 + s/conj p))`,
    /// `z = 20.08 + 145.74j`, `p = 4.52 + 2.09j`, with the paper's specs.
    pub fn paper() -> Design {
        let poly = |c: &[f64]| crate::lti::poly::Poly::new(c.to_vec());
        let controller = Tf {
            num: poly(&[4.9778e-5, 0.002, 0.004]).mul(&poly(&[0.0623, 1.0])),
            den: poly(&[1.0, 0.0]).mul(&poly(&[1.0 / 130.0, 1.0])).mul(&poly(&[0.1295, 1.0])),
        };
        let prefilter = Tf {
            num: poly(&[1.0 / 16.25, 1.0]).mul(&unit_dc_pair(Complex64::new(20.08, 145.74))),
            den: poly(&[1.0 / 104.36, 1.0]).mul(&unit_dc_pair(Complex64::new(4.52, 2.09))),
        };
        Design { controller, prefilter, specs: Specs::paper() }
    }

    /// Reads a design file.
    pub fn from_file(path: &Path) -> Result<Design, DesignError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| DesignError::Io { path: path.display().to_string(), message: e.to_string() })?;
        Design::from_json(&text)
    }

    /// Parses the JSON form shown in the module docs and checks it. Every error names the JSON
    /// path of the value at fault (`controller.num`, `specs.frequencies[3]`); a syntax error also
    /// gives the line and column.
    pub fn from_json(text: &str) -> Result<Design, DesignError> {
        let mut de = serde_json::Deserializer::from_str(text);
        let data: DesignData = object(&mut de).and_then(|d| de.end().map(|()| d)).map_err(|e| json_error(text, &e))?;
        let controller = tf_field(&data.controller, "controller")?;
        controller.check_proper("controller")?;
        let prefilter = tf_field(&data.prefilter, "prefilter")?;
        prefilter.check_proper("prefilter")?;
        let mut data_specs = data.specs;
        let mut specs = Specs {
            upper: tf_field(&data_specs.upper, "specs.upper")?,
            lower: tf_field(&data_specs.lower, "specs.lower")?,
            frequencies: std::mem::take(&mut data_specs.frequencies),
            m: data_specs.m,
            weighted: Vec::new(),
        };
        check_specs(&specs)?;
        // After the required specs, in the order they are written.
        for kind in Weighted::ALL {
            if let Some(w) = data_specs.weighted(kind).take() {
                specs.weighted.push(weighted_spec(kind, &w)?);
            }
        }
        let design = Design { controller, prefilter, specs };
        design.check_responses()?;
        Ok(design)
    }

    /// Fails unless every transfer function of the design has a finite response at the design
    /// frequencies, over [`FREQUENCY_RANGE`] and on the analysis's default dense grid.
    fn check_responses(&self) -> Result<(), DesignError> {
        let (lo, hi) = FREQUENCY_RANGE;
        let mut at = logspace(lo, hi, 1001);
        at.extend(dense_grid(2000));
        at.extend(&self.specs.frequencies);
        let weights = self.specs.weighted.iter().map(|w| (&w.weight, format!("specs.{}.weight", w.kind.key())));
        let named = [
            (&self.controller, "controller".to_string()),
            (&self.prefilter, "prefilter".to_string()),
            (&self.specs.upper, "specs.upper".to_string()),
            (&self.specs.lower, "specs.lower".to_string()),
        ];
        for (tf, field) in named.into_iter().chain(weights) {
            if let Some(&frequency) = at.iter().find(|&&w| !tf.freqresp(w).is_finite()) {
                return Err(DesignError::NoResponse { field, frequency });
            }
        }
        Ok(())
    }

    /// The JSON form, pretty-printed.
    pub fn to_json(&self) -> String {
        let mut specs = SpecsData {
            frequencies: self.specs.frequencies.clone(),
            upper: self.specs.upper.to_data(),
            lower: self.specs.lower.to_data(),
            m: self.specs.m,
            sensitivity: None,
            input_disturbance: None,
            control_effort: None,
        };
        for w in &self.specs.weighted {
            *specs.weighted(w.kind) = Some(WeightedData { weight: w.weight.to_data(), from: w.from, to: w.to });
        }
        let data = DesignData { controller: self.controller.to_data(), prefilter: self.prefilter.to_data(), specs };
        serde_json::to_string_pretty(&data).expect("a design of finite numbers always serialises")
    }
}

/// `(1 + s/z)(1 + s/conj z) = 1 + 2 Re(z)/|z|^2 s + s^2/|z|^2`, descending.
fn unit_dc_pair(z: Complex64) -> crate::lti::poly::Poly {
    let r2 = z.norm_sqr();
    crate::lti::poly::Poly::new(vec![1.0 / r2, 2.0 * z.re / r2, 1.0])
}

/// The transfer function at JSON path `field`: neither array empty nor longer than
/// [`MAX_ORDER`] + 1, neither polynomial zero (a zero numerator would make the block, or the
/// tracking bound, zero at every frequency), every coefficient in [`COEFFICIENT_RANGE`].
fn tf_field(data: &TfData, field: &str) -> Result<Tf, DesignError> {
    for (coeffs, key) in [(&data.num, "num"), (&data.den, "den")] {
        let path = format!("{field}.{key}");
        if coeffs.is_empty() {
            return Err(DesignError::Empty { field: path, expected: "coefficient, in descending powers of s".into() });
        }
        if coeffs.len() > MAX_ORDER + 1 {
            return Err(DesignError::TooLong {
                field: path,
                len: coeffs.len(),
                max: MAX_ORDER + 1,
                what: "coefficients".into(),
                why: format!("order {MAX_ORDER}"),
            });
        }
        if coeffs.iter().all(|&c| c == 0.0) {
            return Err(DesignError::ZeroPolynomial { field: path, len: coeffs.len() });
        }
        let (min, max) = COEFFICIENT_RANGE;
        // NaN and infinities are Tf::from_data's to name (a non-finite coefficient).
        let out_of_range = |c: f64| c.is_finite() && c != 0.0 && !(min..=max).contains(&c.abs());
        if let Some(i) = coeffs.iter().position(|&c| out_of_range(c)) {
            return Err(DesignError::Coefficient { field: format!("{path}[{i}]"), value: coeffs[i], min, max });
        }
    }
    Ok(Tf::from_data(data, field)?)
}

/// Fails unless `w` (`field`, rad/s) is finite and within [`FREQUENCY_RANGE`].
fn check_frequency(field: String, w: f64, allowed: &str) -> Result<(), DesignError> {
    let (lo, hi) = FREQUENCY_RANGE;
    if w.is_finite() && (lo..=hi).contains(&w) {
        return Ok(());
    }
    Err(DesignError::BadSpec { field, value: w, allowed: format!("{allowed}, between {lo:e} and {hi:e} rad/s") })
}

/// The weighted spec of `kind` from its JSON entry `specs.<key>`: a proper weight that is not
/// zero, and `0 < from < to`, all finite.
fn weighted_spec(kind: Weighted, data: &WeightedData) -> Result<WeightedSpec, DesignError> {
    let field = format!("specs.{}", kind.key());
    let weight = tf_field(&data.weight, &format!("{field}.weight"))?;
    weight.check_proper(&format!("{field}.weight"))?;
    check_frequency(format!("{field}.from"), data.from, "a frequency")?;
    let after_from = format!("a frequency greater than `from` ({} rad/s)", data.from);
    check_frequency(format!("{field}.to"), data.to, &after_from)?;
    if data.to <= data.from {
        return Err(DesignError::BadSpec { field: format!("{field}.to"), value: data.to, allowed: after_from });
    }
    Ok(WeightedSpec { kind, weight, from: data.from, to: data.to })
}

/// [`object`] for an optional entry: present means an object.
fn some_object<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    object(d).map(Some)
}

/// Reads a `T` only from a JSON object. serde's derived structs also accept an array of the
/// values in field order (`"controller": [[1], [1]]`), which would bypass the key checks.
fn object<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
    struct ObjectOnly<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for ObjectOnly<T> {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    d.deserialize_map(ObjectOnly(std::marker::PhantomData))
}

/// A serde_json error with the JSON path of where the parser stopped.
fn json_error(text: &str, e: &serde_json::Error) -> DesignError {
    let field = json_path_at(text, e.line(), e.column());
    // serde_json quotes keys decoded: an escaped newline in an unknown key would break the line.
    let message = crate::files::one_line(&e.to_string());
    match e.classify() {
        serde_json::error::Category::Data => DesignError::Format { field, message },
        _ => DesignError::Syntax { field, message },
    }
}

/// The JSON path (`specs.upper.den[2]`, `specs["odd key"]`) of the value being read at `line`
/// and `column` (serde_json's position: both from 1, the column in bytes, pointing at the last
/// byte read), found by scanning the text up to there. The part before the position is what
/// serde_json has accepted, so the scan only needs to follow strings, brackets, colons and commas.
/// Empty at the top level or without a position (line 0).
fn json_path_at(text: &str, line: usize, column: usize) -> String {
    enum Frame {
        Object { key: Option<String>, expect_key: bool },
        // Inside an array serde_json stops on an element (a value it peeks at is not consumed).
        Array { index: usize },
    }
    let bytes = text.as_bytes();
    if line == 0 {
        return String::new();
    }
    let mut line_start = 0;
    for _ in 1..line {
        match bytes[line_start..].iter().position(|&b| b == b'\n') {
            Some(i) => line_start += i + 1,
            None => break,
        }
    }
    // To the end of the character the column points into, so that every cut is a char boundary.
    let mut end = (line_start + column).min(bytes.len());
    while !text.is_char_boundary(end) {
        end += 1;
    }
    let mut stack: Vec<Frame> = Vec::new();
    let mut i = 0;
    while i < end {
        let b = bytes[i];
        match b {
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < end && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                if let Some(Frame::Object { key, expect_key }) = stack.last_mut()
                    && *expect_key
                {
                    // As written, cut to 64 characters, control characters escaped (a message is one line).
                    let mut raw: String = text[start..i.min(end)].chars().take(64).collect();
                    // A key cut inside an escape would end in a lone `\`, which would escape the
                    // closing quote of `["key"]`.
                    if raw.chars().rev().take_while(|&c| c == '\\').count() % 2 == 1 {
                        raw.pop();
                    }
                    *key = Some(crate::files::one_line(&raw));
                    *expect_key = false;
                }
            }
            b'{' => stack.push(Frame::Object { key: None, expect_key: true }),
            b'[' => stack.push(Frame::Array { index: 0 }),
            b'}' | b']' => {
                stack.pop();
            }
            b',' => match stack.last_mut() {
                Some(Frame::Object { expect_key, .. }) => *expect_key = true,
                Some(Frame::Array { index }) => *index += 1,
                None => {}
            },
            _ => {}
        }
        i += 1;
    }
    let mut path = String::new();
    for frame in &stack {
        match frame {
            // `a.b` for a key of letters, digits and `_`, else `["a key"]` (the key as written, its
            // escapes kept, so `"` is `\"`), so the path reads one way.
            Frame::Object { key: Some(key), .. }
                if !key.is_empty() && key.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') =>
            {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
            }
            Frame::Object { key: Some(key), .. } => path.push_str(&format!("[\"{key}\"]")),
            Frame::Array { index } => path.push_str(&format!("[{index}]")),
            _ => {}
        }
    }
    path
}

fn check_specs(specs: &Specs) -> Result<(), DesignError> {
    if specs.frequencies.is_empty() {
        return Err(DesignError::Empty { field: "specs.frequencies".into(), expected: "frequency in rad/s".into() });
    }
    if specs.frequencies.len() > MAX_FREQUENCIES {
        return Err(DesignError::TooLong {
            field: "specs.frequencies".into(),
            len: specs.frequencies.len(),
            max: MAX_FREQUENCIES,
            what: "frequencies".into(),
            why: "each adds a template and its bounds".into(),
        });
    }
    for (i, &w) in specs.frequencies.iter().enumerate() {
        let field = format!("specs.frequencies[{i}]");
        check_frequency(
            field.clone(),
            w,
            if i == 0 { "a frequency" } else { "a frequency greater than the one before" },
        )?;
        if i > 0 && w <= specs.frequencies[i - 1] {
            let allowed = format!("greater than the frequency before ({} rad/s): ascending", specs.frequencies[i - 1]);
            return Err(DesignError::BadSpec { field, value: w, allowed });
        }
    }
    if !(specs.m.is_finite() && specs.m > 0.0) {
        return Err(DesignError::BadSpec {
            field: "specs.m".into(),
            value: specs.m,
            allowed: "a finite bound on |L/(1+L)| greater than 0 (the paper uses 1.4)".into(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::LtiError;

    #[test]
    fn paper_controller_has_the_published_coefficients() {
        let d = Design::paper();
        // Feedthrough K(inf) = 4.9778e-5 * 0.0623 / (1/130 * 0.1295) = 3.113e-3 V/N (DESIGN.md).
        let k = &d.controller;
        let kinf = k.num.leading() / k.den.leading();
        assert!((kinf - 4.9778e-5 * 0.0623 * 130.0 / 0.1295).abs() < 1e-15);
        assert!((kinf - 3.113e-3).abs() < 1e-6);
        // Integral action: a pole at the origin.
        assert_eq!(*k.den.coeffs().last().unwrap(), 0.0);
        // F has unit DC gain and its poles are at -104.36 and -4.52 +- 2.09j.
        assert!((d.prefilter.dcgain() - 1.0).abs() < 1e-12);
        let poles = d.prefilter.poles().unwrap();
        assert!(poles.iter().any(|p| (p - Complex64::new(-4.52, 2.09)).norm() < 1e-9));
        assert!(poles.iter().any(|p| (p.re + 104.36).abs() < 1e-9));
    }

    #[test]
    fn design_file_round_trips() {
        let d = Design::paper();
        assert_eq!(Design::from_json(&d.to_json()).unwrap(), d);
    }

    fn with_every_weighted_spec() -> Design {
        let mut d = Design::paper();
        let tf = |num: &[f64], den: &[f64]| Tf::new(num.to_vec(), den.to_vec(), "w").unwrap();
        d.specs = d
            .specs
            .with(WeightedSpec { kind: Weighted::ControlEffort, weight: tf(&[0.05], &[1.0]), from: 0.01, to: 1000.0 })
            .with(WeightedSpec::peak(Weighted::Sensitivity, 2.0))
            .with(WeightedSpec {
                kind: Weighted::InputDisturbance,
                weight: tf(&[1e-3, 0.0], &[1.0, 1.0]),
                from: 0.01,
                to: 10.0,
            });
        d
    }

    #[test]
    fn weighted_specs_round_trip_in_their_order_and_a_file_without_them_is_unchanged() {
        let d = with_every_weighted_spec();
        let kinds: Vec<Weighted> = d.specs.weighted.iter().map(|w| w.kind).collect();
        assert_eq!(kinds, Weighted::ALL);
        assert_eq!(Design::from_json(&d.to_json()).unwrap(), d);
        let v: serde_json::Value = serde_json::from_str(&d.to_json()).unwrap();
        assert_eq!(v["specs"]["input_disturbance"]["weight"]["num"], serde_json::json!([1e-3, 0.0]));
        assert_eq!(v["specs"]["sensitivity"]["to"], serde_json::json!(1000.0));
        assert!(!Design::paper().to_json().contains("sensitivity"));
    }

    #[test]
    fn bad_weighted_specs_name_the_field() {
        let refused = |key: &str, field: &str, value: serde_json::Value| {
            let mut v: serde_json::Value = serde_json::from_str(&with_every_weighted_spec().to_json()).unwrap();
            v["specs"][key][field] = value;
            Design::from_json(&v.to_string()).unwrap_err()
        };
        let err = refused("sensitivity", "to", serde_json::json!(0.01));
        assert!(matches!(&err, DesignError::BadSpec { field, .. } if field == "specs.sensitivity.to"), "{err}");
        let err = refused("control_effort", "from", serde_json::json!(0.0));
        assert!(matches!(&err, DesignError::BadSpec { field, .. } if field == "specs.control_effort.from"), "{err}");
        let err = refused("input_disturbance", "weight", serde_json::json!({"num": [1.0, 0.0], "den": [1.0]}));
        assert!(err.to_string().contains("specs.input_disturbance.weight is improper"), "{err}");
        let err = refused("sensitivity", "weight", serde_json::json!({"num": [0.0], "den": [1.0]}));
        assert_eq!(err, DesignError::ZeroPolynomial { field: "specs.sensitivity.weight.num".into(), len: 1 });
        let err = refused("sensitivity", "peak", serde_json::json!(2.0));
        assert!(matches!(&err, DesignError::Format { field, .. } if field == "specs.sensitivity.peak"), "{err}");
        let err = refused("sensitivity", "weight", serde_json::json!(2.0));
        assert!(matches!(&err, DesignError::Format { field, .. } if field == "specs.sensitivity.weight"), "{err}");
    }

    #[test]
    fn bad_design_files_name_the_field() {
        let good = Design::paper().to_json();
        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        v["controller"]["num"] = serde_json::json!([1.0, 0.0, 0.0, 0.0, 0.0]);
        let err = Design::from_json(&v.to_string()).unwrap_err();
        assert!(matches!(err, DesignError::Lti(LtiError::Improper { num_degree: 4, den_degree: 3, .. })), "{err}");
        assert!(err.to_string().contains("controller is improper"), "{err}");

        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        v["specs"]["gain"] = serde_json::json!(2.0);
        let err = Design::from_json(&v.to_string()).unwrap_err().to_string();
        assert!(err.contains("unknown field `gain`"), "{err}");

        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        v.as_object_mut().unwrap().remove("prefilter");
        let err = Design::from_json(&v.to_string()).unwrap_err().to_string();
        assert!(err.contains("missing field `prefilter`"), "{err}");

        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        v["specs"]["frequencies"][3] = serde_json::json!(-1.0);
        let err = Design::from_json(&v.to_string()).unwrap_err();
        assert!(matches!(&err, DesignError::BadSpec { field, .. } if field == "specs.frequencies[3]"), "{err}");

        // JSON has no NaN; a huge exponent overflows to infinity in serde_json and is refused.
        let text = good.replacen("0.004", "1e999", 1);
        assert!(Design::from_json(&text).is_err());
    }

    fn paper_value() -> serde_json::Value {
        serde_json::from_str(&Design::paper().to_json()).unwrap()
    }

    // Regression (fuzzing): type errors, missing keys inside an object and numbers out of range
    // named no path ("invalid type: string \"x\", expected f64 at line 67 column 12", "missing
    // field `den`" without saying whose, "number out of range at line 7 column 11").
    #[test]
    fn format_errors_name_the_json_path() {
        let mut v = paper_value();
        v["specs"]["m"] = serde_json::json!("x");
        let err = Design::from_json(&v.to_string()).unwrap_err();
        assert!(matches!(&err, DesignError::Format { field, .. } if field == "specs.m"), "{err:?}");
        assert!(err.to_string().starts_with("design file at `specs.m`: invalid type: string \"x\""), "{err}");

        let mut v = paper_value();
        v["specs"]["upper"].as_object_mut().unwrap().remove("den");
        let err = Design::from_json(&serde_json::to_string_pretty(&v).unwrap()).unwrap_err();
        assert!(err.to_string().starts_with("design file at `specs.upper`: missing field `den` at line "), "{err}");

        let mut v = paper_value();
        v["prefilter"]["num"][2] = serde_json::json!([1.0]);
        let err = Design::from_json(&v.to_string()).unwrap_err();
        assert!(matches!(&err, DesignError::Format { field, .. } if field == "prefilter.num[2]"), "{err:?}");

        let text = Design::paper().to_json().replacen("0.004", "1e400", 1);
        let err = Design::from_json(&text).unwrap_err();
        assert!(matches!(&err, DesignError::Syntax { field, .. } if field == "controller.num[3]"), "{err:?}");
        assert!(err.to_string().contains("number out of range at line 7 column 11"), "{err}");

        let err = Design::from_json("{\"controller\": {\"num\": [1], \"den\": [1]}, \"specs\": ").unwrap_err();
        assert!(matches!(&err, DesignError::Syntax { field, .. } if field == "specs"), "{err:?}");
        let err = Design::from_json("[]").unwrap_err();
        assert!(matches!(&err, DesignError::Format { field, .. } if field.is_empty()), "{err:?}");
    }

    // Regression (fuzzing): an unknown key holding an escaped newline split serde_json's message
    // in two; keys that are not plain names are quoted in the path.
    #[test]
    fn format_errors_are_one_line() {
        let mut v = paper_value();
        v["controller"]["\nden"] = serde_json::json!(1.0);
        let err = Design::from_json(&v.to_string()).unwrap_err();
        let msg = err.to_string();
        assert!(!msg.contains('\n') && msg.contains("unknown field `\\nden`"), "{msg}");
        assert!(matches!(&err, DesignError::Format { field, .. } if field == "controller[\"\\nden\"]"), "{err:?}");
    }

    // Regression (fuzzing): `"num": []` and an all-zero numerator were accepted as the zero
    // controller, prefilter or tracking bound; an empty or all-zero denominator was "the denominator
    // is zero" without the path.
    #[test]
    fn empty_and_zero_polynomials_name_the_array() {
        let refused = |path: &[&str], coeffs: serde_json::Value| {
            let mut v = paper_value();
            *path.iter().fold(&mut v, |v, k| &mut v[*k]) = coeffs;
            Design::from_json(&v.to_string()).unwrap_err()
        };
        let err = refused(&["controller", "num"], serde_json::json!([]));
        assert_eq!(
            err,
            DesignError::Empty {
                field: "controller.num".into(),
                expected: "coefficient, in descending powers of s".into()
            }
        );
        assert!(err.to_string().starts_with("design file: `controller.num` is empty"), "{err}");
        let err = refused(&["prefilter", "num"], serde_json::json!([0.0, -0.0]));
        assert_eq!(err, DesignError::ZeroPolynomial { field: "prefilter.num".into(), len: 2 });
        let err = refused(&["specs", "lower", "den"], serde_json::json!([0.0]));
        assert_eq!(err, DesignError::ZeroPolynomial { field: "specs.lower.den".into(), len: 1 });
        let err = refused(&["specs", "upper", "num"], serde_json::json!([0]));
        assert_eq!(err, DesignError::ZeroPolynomial { field: "specs.upper.num".into(), len: 1 });
        let err = refused(&["specs", "frequencies"], serde_json::json!([]));
        assert!(matches!(&err, DesignError::Empty { field, .. } if field == "specs.frequencies"), "{err:?}");
        // Leading zeros are dropped, as python-control does.
        let mut v = paper_value();
        v["controller"]["den"] = serde_json::json!([0.0, 0.0, 0.0009961538461538463, 0.1371923076923077, 1.0, 0.0]);
        assert_eq!(Design::from_json(&v.to_string()).unwrap(), Design::paper());
    }

    // Regression (issue 23): `specs.frequencies` of [1e-300, 1e300] panicked three layers down
    // (templates, the prefilter fit's grid); a controller of order 100 took minutes to analyse;
    // coefficients of 1e308 gave NaN analyses; a pole on the imaginary axis an infinite response.
    #[test]
    fn the_reader_bounds_orders_frequencies_coefficients_and_responses() {
        let refused = |path: &[&str], value: serde_json::Value| {
            let mut v = paper_value();
            *path.iter().fold(&mut v, |v, k| &mut v[*k]) = value;
            Design::from_json(&v.to_string()).unwrap_err()
        };
        let err = refused(&["specs", "frequencies"], serde_json::json!([1e-300, 1e300]));
        assert!(
            matches!(&err, DesignError::BadSpec { field, value, .. } if field == "specs.frequencies[0]" && *value == 1e-300)
        );
        assert!(err.to_string().contains("between 1e-4 and 1e6 rad/s"), "{err}");
        let err = refused(&["specs", "frequencies"], serde_json::json!([1.0, 2e6]));
        assert!(matches!(&err, DesignError::BadSpec { field, .. } if field == "specs.frequencies[1]"), "{err}");
        let err = refused(&["specs", "frequencies"], serde_json::json!([1.0, 1.0]));
        assert!(err.to_string().contains("greater than the frequency before (1 rad/s)"), "{err}");
        let many: Vec<f64> = (1..=65).map(f64::from).collect();
        let err = refused(&["specs", "frequencies"], serde_json::json!(many));
        assert!(matches!(&err, DesignError::TooLong { len: 65, max: 64, .. }), "{err}");
        // Order 1000: refused by its length, before any polynomial is built.
        let mut den = vec![0.0; 1001];
        den[0] = 1.0;
        let err = refused(&["controller", "den"], serde_json::json!(den));
        assert!(matches!(&err, DesignError::TooLong { field, len: 1001, max: 13, .. } if field == "controller.den"));
        assert!(err.to_string().contains("at most 13 are allowed (order 12)"), "{err}");
        let err = refused(&["prefilter", "num"], serde_json::json!([1e308]));
        assert_eq!(
            err,
            DesignError::Coefficient { field: "prefilter.num[0]".into(), value: 1e308, min: 1e-100, max: 1e100 }
        );
        let err = refused(&["specs", "lower", "den"], serde_json::json!([-1e-300, 1.0]));
        assert!(matches!(&err, DesignError::Coefficient { field, .. } if field == "specs.lower.den[0]"), "{err}");
        // 1/(s^2 + 1): poles at +-1j, and 1 rad/s is on the grid the design is checked on.
        let err = refused(&["prefilter"], serde_json::json!({"num": [1.0], "den": [1.0, 0.0, 1.0]}));
        assert_eq!(err, DesignError::NoResponse { field: "prefilter".into(), frequency: 1.0 });
        let err = refused(
            &["specs", "sensitivity"],
            serde_json::json!({"weight": {"num": [2.0], "den": [1.0]}, "from": 0.0, "to": 1.0}),
        );
        assert!(matches!(&err, DesignError::BadSpec { field, .. } if field == "specs.sensitivity.from"), "{err}");
        // The extremes of the ranges are accepted.
        let mut v = paper_value();
        v["specs"]["frequencies"] = serde_json::json!([1e-4, 1.0, 1e6]);
        v["controller"]["num"] = serde_json::json!([1e-100, 1e100]);
        v["controller"]["den"] = serde_json::json!([1.0, 1e100]);
        Design::from_json(&v.to_string()).unwrap();
    }

    // Regression (fuzzing): serde's derived structs read an array of the values in field order,
    // so `"controller": [[1], [1]]` or a whole file `[{...}, {...}, {...}]` was accepted without
    // a single key.
    #[test]
    fn only_objects_are_read_as_objects() {
        let mut v = paper_value();
        v["controller"] = serde_json::json!([[1.0], [1.0]]);
        let err = Design::from_json(&v.to_string()).unwrap_err();
        assert!(matches!(&err, DesignError::Format { field, .. } if field == "controller"), "{err:?}");
        assert!(err.to_string().contains("invalid type: sequence, expected an object"), "{err}");
        let v = paper_value();
        let positional = serde_json::json!([v["controller"], v["prefilter"], v["specs"]]);
        let err = Design::from_json(&positional.to_string()).unwrap_err();
        assert!(matches!(&err, DesignError::Format { field, .. } if field.is_empty()), "{err:?}");
    }
}
