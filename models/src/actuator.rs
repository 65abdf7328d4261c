//! The linearised hydraulic force actuator of the paper (section III-IV) and its uncertainty.
//!
//! ```text
//! G(s) = ksp/(tau s + 1) * Ks ke (Ai + Ao) / ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s)
//! ```
//! Voltage `V` (V) in, contact force `F` (N) out. [`Actuator`] is the uncertainty box (Table 1,
//! SI units), [`PlantParams`] one point in it, [`grid`] a Cartesian plant set.

use std::fmt::Write as _;
use std::path::Path;

use num_complex::Complex64;

use crate::error::PlantError;
use crate::poly::Poly;
use crate::tf::Tf;

/// The ten uncertain parameters of Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    Ke,
    Ks,
    Kp,
    C,
    D,
    Ma,
    Ai,
    Ao,
    Ksp,
    Tau,
}

/// The lower bound physics puts on a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sign {
    Positive,
    NonNegative,
}

impl Param {
    pub const ALL: [Param; 10] =
        [Param::Ke, Param::Ks, Param::Kp, Param::C, Param::D, Param::Ma, Param::Ai, Param::Ao, Param::Ksp, Param::Tau];

    /// Position in a [`PlantParams`] array.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name used in files, on the command line and as FMU variable name (Table 1's).
    pub fn name(self) -> &'static str {
        ["ke", "Ks", "Kp", "C", "d", "ma", "Ai", "Ao", "ksp", "tau"][self.index()]
    }

    /// SI unit, as written in plant files.
    pub fn unit(self) -> &'static str {
        ["N/m", "m^2/s", "m^3/(Pa s)", "m^3/Pa", "N s/m", "kg", "m^2", "m^2", "m/V", "s"][self.index()]
    }

    pub fn description(self) -> &'static str {
        [
            "environment stiffness",
            "valve flow gain per spool displacement",
            "valve flow-pressure coefficient",
            "hydraulic compliance (V0/beta)",
            "piston damping",
            "piston mass",
            "piston area, blind (inner) side",
            "piston area, rod (outer) side",
            "valve spool displacement per volt",
            "valve time constant",
        ][self.index()]
    }

    fn sign(self) -> Sign {
        match self {
            Param::Kp | Param::D | Param::Tau => Sign::NonNegative,
            _ => Sign::Positive,
        }
    }

    /// Checks that `value` is finite and physical for this parameter (`field` names it in the
    /// error: a plant-file field, or the FMU variable itself).
    pub fn check(self, field: &str, value: f64) -> Result<f64, PlantError> {
        if !value.is_finite() {
            return Err(PlantError::NotFinite { param: self.name().into(), field: field.into(), value });
        }
        let allowed = match self.sign() {
            Sign::Positive if value <= 0.0 => "greater than 0",
            Sign::NonNegative if value < 0.0 => "at least 0",
            _ => return Ok(value),
        };
        Err(PlantError::Unphysical { param: self.name().into(), field: field.into(), value, allowed: allowed.into() })
    }

    /// Looks a parameter up by its exact name.
    pub fn from_name(name: &str) -> Result<Param, PlantError> {
        Param::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| PlantError::UnknownVaried { name: name.to_string(), allowed: Param::names() })
    }

    /// The names of all parameters, comma separated, for error messages.
    pub fn names() -> String {
        Param::ALL.map(Param::name).join(", ")
    }

    /// Parses a comma-separated list such as `ke,Ks,Kp`.
    pub fn parse_list(list: &str) -> Result<Vec<Param>, PlantError> {
        list.split(',').map(|s| Param::from_name(s.trim())).collect()
    }
}

/// The nominal value and range of one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub nominal: f64,
    pub min: f64,
    pub max: f64,
}

impl Range {
    /// `n` values over the range. With `n` odd, `min`, `nominal` and `max` are always among them,
    /// spaced evenly on each side of the nominal (`n = 3` is the paper's {min, nominal, max});
    /// with `n` even they are spaced evenly from `min` to `max`; `n = 1` is the nominal.
    pub fn points(&self, n: usize) -> Vec<f64> {
        if n == 1 {
            return vec![self.nominal];
        }
        if n.is_multiple_of(2) {
            return (0..n).map(|i| self.min + (self.max - self.min) * i as f64 / (n - 1) as f64).collect();
        }
        let half = (n - 1) / 2;
        let below = (0..half).map(|i| self.min + (self.nominal - self.min) * i as f64 / half as f64);
        let above = (0..=half).map(|i| self.nominal + (self.max - self.nominal) * i as f64 / half as f64);
        below.chain(above).collect()
    }
}

/// One plant: the ten parameter values in SI units, indexed by [`Param::index`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams(pub [f64; 10]);

impl PlantParams {
    pub fn get(&self, p: Param) -> f64 {
        self.0[p.index()]
    }

    pub fn set(&mut self, p: Param, value: f64) {
        self.0[p.index()] = value;
    }

    /// Numerator constant `ksp Ks ke (Ai + Ao)`.
    fn gain(&self) -> f64 {
        let [ke, ks, _, _, _, _, ai, ao, ksp, _] = self.0;
        ksp * ks * ke * (ai + ao)
    }

    /// The actuator polynomial `(Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s`, descending.
    fn actuator_den(&self) -> Poly {
        let [ke, _, kp, c, d, ma, ai, ao, _, _] = self.0;
        Poly::new(vec![c * ma, kp * ma + c * d, kp * d + c * ke + ai * ai + ao * ao, kp * ke])
    }

    /// `G(s)` as a transfer function (voltage in volts to force in newtons).
    pub fn tf(&self) -> Tf {
        let valve = Poly::new(vec![self.get(Param::Tau), 1.0]);
        Tf { num: Poly::constant(self.gain()), den: valve.mul(&self.actuator_den()) }
    }

    /// `G(s)` as a state-space system (controllable canonical form of [`PlantParams::tf`]).
    pub fn ss(&self) -> crate::ss::Ss {
        self.tf().to_ss().expect("G(s) is strictly proper by construction")
    }

    /// `G(jw)` evaluated directly from the parameters: the fast path of the robust analysis.
    #[inline]
    pub fn freqresp(&self, w: f64) -> Complex64 {
        let [ke, _, kp, c, d, ma, ai, ao, _, tau] = self.0;
        let valve = Complex64::new(1.0, tau * w);
        let fluid = Complex64::new(kp, c * w);
        let mech = Complex64::new(ke - ma * w * w, d * w);
        let den = valve * (fluid * mech + Complex64::new(0.0, (ai * ai + ao * ao) * w));
        self.gain() / den
    }

    /// Gain at `w` rad/s in dB and phase in degrees, unwrapped to lie in (-360, 0] as on the
    /// paper's Nichols charts (`G` has four poles and no zeros, so its phase falls from 0 to -360).
    pub fn nichols(&self, w: f64) -> (f64, f64) {
        let g = self.freqresp(w);
        let mut phase = g.arg().to_degrees();
        if phase > 0.0 {
            phase -= 360.0;
        }
        (crate::tf::db(g.norm()), phase)
    }
}

/// The uncertain actuator: a nominal value and a range for each of the ten parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    ranges: [Range; 10],
}

impl Actuator {
    /// Table 1 of the paper, in SI units (the paper's table swaps the units of Ks and Kp).
    pub fn paper() -> Actuator {
        let r = |nominal, min, max| Range { nominal, min, max };
        Actuator {
            ranges: [
                r(75e3, 50e3, 100e3),
                r(0.375, 0.25, 0.5),
                r(2.5e-12, 0.0, 5e-12),
                r(1.5e-11, 1e-11, 3e-11),
                r(700.0, 600.0, 800.0),
                r(20.0, 19.9, 20.1),
                r(0.00203, 0.00193, 0.00213),
                r(0.00152, 0.00144, 0.00160),
                r(0.0012, 0.0011, 0.0013),
                r(0.035, 0.030, 0.040),
            ],
        }
    }

    pub fn range(&self, p: Param) -> Range {
        self.ranges[p.index()]
    }

    pub fn nominal(&self) -> PlantParams {
        PlantParams(self.ranges.map(|r| r.nominal))
    }

    /// Reads a plant file; see [`Actuator::from_toml_str`] for the format.
    pub fn from_file(path: &Path) -> Result<Actuator, PlantError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| PlantError::Io { path: path.display().to_string(), message: e.to_string() })?;
        Actuator::from_toml_str(&text)
    }

    /// Parses the plant format: one table per parameter, every parameter present,
    ///
    /// ```toml
    /// [ke]
    /// nominal = 75e3
    /// min = 50e3
    /// max = 100e3
    /// unit = "N/m"
    /// ```
    /// Read strictly: unknown tables or keys, missing fields, non-finite numbers, a unit other than
    /// the parameter's SI unit, `min > max`, a nominal outside `[min, max]` and unphysical values
    /// (a mass that is not positive) are errors naming the parameter and field.
    pub fn from_toml_str(text: &str) -> Result<Actuator, PlantError> {
        // The spanned document, not `toml::Table`: its numbers are still text, so a float that
        // overflows (`1e400`) or an integer beyond 64 bits is reported at its parameter and field
        // instead of as a parse error without either.
        let doc = toml::de::DeTable::parse(text).map_err(|e| syntax_error(text, &e))?;
        let table = doc.get_ref();
        if let Some((name, _)) = table.iter().find(|(k, _)| Param::from_name(k.get_ref()).is_err()) {
            return Err(PlantError::UnknownParameter { name: name.get_ref().to_string(), allowed: Param::names() });
        }
        let mut ranges = [Range { nominal: 0.0, min: 0.0, max: 0.0 }; 10];
        for p in Param::ALL {
            let entry = table.get(p.name()).ok_or(PlantError::MissingParameter { param: p.name().into() })?;
            let entry = entry.get_ref().as_table().ok_or_else(|| PlantError::NotATable {
                param: p.name().into(),
                found: entry.get_ref().type_str().into(),
            })?;
            ranges[p.index()] = parse_range(p, entry)?;
        }
        Ok(Actuator { ranges })
    }

    /// Writes the plant format that [`Actuator::from_toml_str`] reads.
    pub fn to_toml(&self) -> String {
        let mut out = String::new();
        for p in Param::ALL {
            let r = self.range(p);
            let _ = writeln!(
                out,
                "# {}\n[{}]\nnominal = {:e}\nmin = {:e}\nmax = {:e}\nunit = \"{}\"\n",
                p.description(),
                p.name(),
                r.nominal,
                r.min,
                r.max,
                p.unit()
            );
        }
        out
    }
}

/// A TOML syntax error as one line: where it is (line and column, counted from 1, the column in
/// characters) and what is wrong, without the source excerpt `toml`'s `Display` adds.
fn syntax_error(text: &str, e: &toml::de::Error) -> PlantError {
    let start = e.span().map_or(0, |s| s.start).min(text.len());
    let line = text.as_bytes()[..start].iter().filter(|&&b| b == b'\n').count() + 1;
    // Count characters, not bytes, from the start of the line (continuation bytes do not count).
    let line_start = text.as_bytes()[..start].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let column = text.as_bytes()[line_start..start].iter().filter(|&&b| (b & 0xC0) != 0x80).count() + 1;
    let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    PlantError::Syntax { line, column, message }
}

fn parse_range(p: Param, entry: &toml::de::DeTable) -> Result<Range, PlantError> {
    const KEYS: [&str; 4] = ["nominal", "min", "max", "unit"];
    if let Some((key, _)) = entry.iter().find(|(k, _)| !KEYS.contains(&k.get_ref().as_ref())) {
        return Err(PlantError::UnknownKey { param: p.name().into(), key: key.get_ref().to_string() });
    }
    let field = |name: &str| -> Result<&toml::de::DeValue, PlantError> {
        entry
            .get(name)
            .map(|v| v.get_ref())
            .ok_or(PlantError::MissingField { param: p.name().into(), field: name.into() })
    };
    let wrong_type = |name: &str, expected: String, found: &toml::de::DeValue| PlantError::WrongType {
        param: p.name().into(),
        field: name.into(),
        expected,
        found: found.type_str().into(),
    };
    let number = |name: &str| -> Result<f64, PlantError> {
        let bad = |reason: &str, text: &str| PlantError::BadNumber {
            param: p.name().into(),
            field: name.into(),
            text: text.into(),
            reason: reason.into(),
        };
        let value = match field(name)? {
            // TOML floats are decimal (`1e5`, `1_000.5`, `inf`, `nan`); the parser has dropped the
            // underscores and checked the syntax, so Rust's parser reads every one of them.
            toml::de::DeValue::Float(x) => {
                x.as_str().parse::<f64>().map_err(|_| bad("it is not a decimal number", x.as_str()))?
            }
            toml::de::DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix()).map_err(|_| {
                bad("it is beyond the 64-bit integer range; write it as a float such as 1e20", &i.to_string())
            })? as f64,
            other => return Err(wrong_type(name, "a number".into(), other)),
        };
        p.check(name, value)
    };
    let unit = field("unit")?;
    let unit = unit.as_str().ok_or_else(|| wrong_type("unit", format!("the string \"{}\"", p.unit()), unit))?;
    if unit != p.unit() {
        return Err(PlantError::WrongUnit { param: p.name().into(), found: unit.into(), expected: p.unit().into() });
    }
    let (nominal, min, max) = (number("nominal")?, number("min")?, number("max")?);
    if min > max {
        return Err(PlantError::MinAboveMax { param: p.name().into(), min, max });
    }
    if !(min..=max).contains(&nominal) {
        return Err(PlantError::NominalOutOfRange { param: p.name().into(), nominal, min, max });
    }
    Ok(Range { nominal, min, max })
}

/// The Cartesian plant set: `points` values of each parameter in `vary` (see [`Range::points`]),
/// the others at nominal. `grid(&Actuator::paper(), &Param::ALL, 3)` is the paper's 3^10 = 59049
/// plants; the first plant has every varied parameter at its first point.
pub fn grid(actuator: &Actuator, vary: &[Param], points: usize) -> Result<Vec<PlantParams>, PlantError> {
    if points == 0 {
        return Err(PlantError::TooFewPoints { points });
    }
    let mut plants = vec![actuator.nominal()];
    let mut seen = Vec::new();
    for &p in vary {
        if seen.contains(&p) {
            continue;
        }
        seen.push(p);
        let values = actuator.range(p).points(points);
        plants = plants
            .iter()
            .flat_map(|plant| {
                values.iter().map(move |&v| {
                    let mut q = *plant;
                    q.set(p, v);
                    q
                })
            })
            .collect();
    }
    Ok(plants)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_response_matches_the_transfer_function() {
        let p = Actuator::paper().nominal();
        let (g, ss) = (p.tf(), p.ss());
        for w in [0.01, 1.0, 5.0, 100.0, 1000.0] {
            let (a, b, c) = (p.freqresp(w), g.freqresp(w), ss.freqresp(w));
            assert!((a - b).norm() < 1e-12 * b.norm(), "w = {w}");
            assert!((c - b).norm() < 1e-9 * b.norm(), "w = {w}");
        }
        assert_eq!(ss.order(), 4);
        // DC gain of G is ksp Ks ke (Ai + Ao) / (Kp ke) = ksp Ks (Ai + Ao) / Kp.
        let dc = 0.0012 * 0.375 * (0.00203 + 0.00152) / 2.5e-12;
        assert!((g.dcgain() / dc - 1.0).abs() < 1e-12);
    }

    #[test]
    fn three_point_grid_is_min_nominal_max() {
        let r = Actuator::paper().range(Param::C);
        assert_eq!(r.points(3), vec![1e-11, 1.5e-11, 3e-11]);
        assert_eq!(r.points(1), vec![1.5e-11]);
        let five = r.points(5);
        assert_eq!(five.len(), 5);
        assert!((five[1] - 1.25e-11).abs() < 1e-24 && (five[3] - 2.25e-11).abs() < 1e-24);
        assert_eq!(r.points(2), vec![1e-11, 3e-11]);
    }

    #[test]
    fn the_paper_grid_has_59049_plants() {
        let a = Actuator::paper();
        assert_eq!(grid(&a, &Param::ALL, 3).unwrap().len(), 59049);
        let five = grid(&a, &Param::parse_list("ke,Ks,Kp,C,d").unwrap(), 3).unwrap();
        assert_eq!(five.len(), 243);
        assert!(five.iter().all(|p| p.get(Param::Ma) == 20.0 && p.get(Param::Tau) == 0.035));
        assert!(matches!(grid(&a, &Param::ALL, 0), Err(PlantError::TooFewPoints { .. })));
    }

    #[test]
    fn plant_file_round_trips() {
        let a = Actuator::paper();
        assert_eq!(Actuator::from_toml_str(&a.to_toml()).unwrap(), a);
    }

    fn paper_with(param: &str, replace: &str, by: &str) -> String {
        let text = Actuator::paper().to_toml();
        let start = text.find(&format!("[{param}]")).unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        let section = text[start..end].replacen(replace, by, 1);
        format!("{}{}{}", &text[..start], section, &text[end..])
    }

    #[test]
    fn plant_file_errors_name_the_parameter_and_field() {
        let cases: Vec<(String, PlantError)> = vec![
            (
                paper_with("ma", "nominal = 2e1", "nominal = 2e1\nmass = 3"),
                PlantError::UnknownKey { param: "ma".into(), key: "mass".into() },
            ),
            (paper_with("d", "min = 6e2\n", ""), PlantError::MissingField { param: "d".into(), field: "min".into() }),
            (
                paper_with("ke", "min = 5e4", "min = 2e5"),
                PlantError::MinAboveMax { param: "ke".into(), min: 2e5, max: 1e5 },
            ),
            (
                paper_with("tau", "nominal = 3.5e-2", "nominal = 0.05"),
                PlantError::NominalOutOfRange { param: "tau".into(), nominal: 0.05, min: 0.03, max: 0.04 },
            ),
            (
                paper_with("Ks", "max = 5e-1", "max = inf"),
                PlantError::NotFinite { param: "Ks".into(), field: "max".into(), value: f64::INFINITY },
            ),
            (
                paper_with("ke", "unit = \"N/m\"", "unit = \"kN/m\""),
                PlantError::WrongUnit { param: "ke".into(), found: "kN/m".into(), expected: "N/m".into() },
            ),
            (
                paper_with("ma", "min = 1.99e1", "min = -1"),
                PlantError::Unphysical {
                    param: "ma".into(),
                    field: "min".into(),
                    value: -1.0,
                    allowed: "greater than 0".into(),
                },
            ),
            (
                format!("{}[kv]\nnominal = 1\n", Actuator::paper().to_toml()),
                PlantError::UnknownParameter { name: "kv".into(), allowed: Param::names() },
            ),
        ];
        for (text, want) in cases {
            assert_eq!(Actuator::from_toml_str(&text).unwrap_err(), want);
        }
        let missing = Actuator::paper().to_toml().replace("[Ao]", "[Ao_removed]");
        assert!(matches!(Actuator::from_toml_str(&missing), Err(PlantError::UnknownParameter { .. })));
        assert!(matches!(Actuator::from_toml_str("[ke"), Err(PlantError::Syntax { .. })));
    }

    /// The paper's file with the `[param]` table replaced by `param = value` at the top.
    fn paper_with_value(param: &str, value: &str) -> String {
        let text = Actuator::paper().to_toml();
        let start = text.find(&format!("[{param}]")).unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        format!("{param} = {value}\n{}{}", &text[..start], &text[end..])
    }

    // Regression (fuzzing): a syntax error was toml's multi-line report with the source line
    // echoed (the whole line, however long); it is one line with the line and column.
    #[test]
    fn syntax_errors_are_one_line_with_line_and_column() {
        let err = Actuator::from_toml_str(&paper_with("ke", "max = 1e5", "max = 1e5\nmax = 2")).unwrap_err();
        assert_eq!(err, PlantError::Syntax { line: 6, column: 1, message: "duplicate key".into() });
        assert_eq!(err.to_string(), "plant file is not valid TOML: line 6, column 1: duplicate key");
        let deep = format!("[ke]\nnominal = {}1{}\n", "[".repeat(100_000), "]".repeat(100_000));
        let msg = Actuator::from_toml_str(&deep).unwrap_err().to_string();
        assert!(msg.starts_with("plant file is not valid TOML: line 2, column ") && msg.len() < 200, "{msg}");
        let err = Actuator::from_toml_str("[ke]\nnominal = é").unwrap_err();
        assert!(matches!(err, PlantError::Syntax { line: 2, column: 11, .. }), "{err}");
    }

    // Regression (fuzzing): `1e400` and a 20-digit integer were syntax errors naming no parameter
    // or field ("floating-point number overflowed", "invalid type: integer ... as i128").
    #[test]
    fn numbers_beyond_f64_or_i64_name_the_field() {
        let err = Actuator::from_toml_str(&paper_with("ke", "max = 1e5", "max = 1e400")).unwrap_err();
        assert_eq!(err, PlantError::NotFinite { param: "ke".into(), field: "max".into(), value: f64::INFINITY });
        let err = Actuator::from_toml_str(&paper_with("d", "min = 6e2", "min = 99999999999999999999")).unwrap_err();
        assert!(
            matches!(&err, PlantError::BadNumber { param, field, text, .. }
                if param == "d" && field == "min" && text == "99999999999999999999"),
            "{err:?}"
        );
        assert!(err.to_string().starts_with("parameter `d`: field `min` is 99999999999999999999: "), "{err}");
        // Hexadecimal integers in range are numbers like any other.
        let text = paper_with("ma", "nominal = 2e1", "nominal = 0x14");
        assert_eq!(Actuator::from_toml_str(&text).unwrap().range(Param::Ma).nominal, 20.0);
    }

    // Regression (fuzzing): a quoted key holding a newline (`"a\nb" = 1`) split the message in two.
    #[test]
    fn names_from_the_file_are_shown_on_one_line() {
        let err = Actuator::from_toml_str(&paper_with("ke", "min = 5e4", "\"a\\nb\" = 5e4")).unwrap_err();
        assert_eq!(err, PlantError::UnknownKey { param: "ke".into(), key: "a\nb".into() });
        assert!(err.to_string().contains("unknown key `a\\nb`") && !err.to_string().contains('\n'), "{err}");
        let err = Actuator::from_toml_str(&paper_with("ke", "unit = \"N/m\"", "unit = \"N/m\\n\"")).unwrap_err();
        assert!(err.to_string().contains("unit `N/m\\n`"), "{err}");
    }

    // The type found is named beside the one expected.
    #[test]
    fn wrong_types_say_what_was_found() {
        let err = Actuator::from_toml_str(&paper_with("ke", "min = 5e4", "min = \"5e4\"")).unwrap_err();
        assert_eq!(err.to_string(), "parameter `ke`: field `min` must be a number, not string");
        let err = Actuator::from_toml_str(&paper_with_value("tau", "0.035")).unwrap_err();
        assert_eq!(err, PlantError::NotATable { param: "tau".into(), found: "float".into() });
    }

    #[test]
    fn varied_names_are_checked() {
        assert_eq!(Param::parse_list("ke, Ks").unwrap(), vec![Param::Ke, Param::Ks]);
        let err = Param::parse_list("ke,kS").unwrap_err();
        assert!(err.to_string().contains("`kS` is not a parameter"), "{err}");
    }
}
