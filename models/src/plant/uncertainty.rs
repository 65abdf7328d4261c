//! The uncertainty box (Table 1, SI units: a nominal value and a range per parameter) and its
//! plant file (TOML).

use std::fmt::Write as _;
use std::path::Path;

use super::error::PlantError;
use super::linear::Plant;
use super::params::{Param, Range};

/// The uncertain actuator: a nominal value and a range for each of the ten parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyBox {
    ranges: [Range; 10],
}

impl UncertaintyBox {
    /// Table 1 of the paper, in SI units (the paper's table swaps the units of Ks and Kp).
    pub fn paper() -> UncertaintyBox {
        let r = |nominal, min, max| Range { nominal, min, max };
        UncertaintyBox {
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

    /// The box of `ranges` (in [`Param::ALL`]'s order), checked as the plant file is: each value
    /// finite and physical, `min <= nominal <= max`.
    pub fn from_ranges(ranges: [Range; 10]) -> Result<UncertaintyBox, PlantError> {
        for p in Param::ALL {
            ranges[p.index()].check(p)?;
        }
        Ok(UncertaintyBox { ranges })
    }

    /// The box with every range scaled by `scale` about its nominal: each of `min` and `max`
    /// moves to `scale` times its distance from the nominal (0 is the nominal plant alone, 1 the
    /// box itself, bit for bit). How a design's cost grows as the box approaches its full width
    /// tells how much of it the box's corners take (`qft plant --scale`, `bench/scale.py`). A
    /// scale above 1 that takes a value past its physical limit is refused as the plant file is.
    pub fn scaled(&self, scale: f64) -> Result<UncertaintyBox, PlantError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(PlantError::BadScale { scale });
        }
        // Written from the ends, so that a scale of 1 leaves them as they are.
        let ranges = self.ranges.map(|r| Range {
            nominal: r.nominal,
            min: (r.min + (1.0 - scale) * (r.nominal - r.min)).min(r.nominal),
            max: (r.max - (1.0 - scale) * (r.max - r.nominal)).max(r.nominal),
        });
        UncertaintyBox::from_ranges(ranges)
    }

    pub fn range(&self, p: Param) -> Range {
        self.ranges[p.index()]
    }

    pub fn nominal(&self) -> Plant {
        Plant(self.ranges.map(|r| r.nominal))
    }

    /// Reads a plant file; see [`UncertaintyBox::from_toml_str`] for the format.
    pub fn from_file(path: &Path) -> Result<UncertaintyBox, PlantError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| PlantError::Io { path: path.display().to_string(), message: e.to_string() })?;
        UncertaintyBox::from_toml_str(&text)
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
    pub fn from_toml_str(text: &str) -> Result<UncertaintyBox, PlantError> {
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
        Ok(UncertaintyBox { ranges })
    }

    /// Writes the plant format that [`UncertaintyBox::from_toml_str`] reads.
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
    // Plant files of 0.1.0 wrote units as `m^3/(Pa s)`; they read as the same unit.
    let legacy = unit.replace('^', "").replace(' ', ".");
    if unit != p.unit() && legacy != p.unit() {
        return Err(PlantError::WrongUnit { param: p.name().into(), found: unit.into(), expected: p.unit().into() });
    }
    let range = Range { nominal: number("nominal")?, min: number("min")?, max: number("max")? };
    range.check(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plant_file_with_the_units_of_0_1_0_reads_as_the_same_box() {
        let old = UncertaintyBox::paper()
            .to_toml()
            .replace("\"m2/s\"", "\"m^2/s\"")
            .replace("\"m3/(Pa.s)\"", "\"m^3/(Pa s)\"")
            .replace("\"m3/Pa\"", "\"m^3/Pa\"")
            .replace("\"N.s/m\"", "\"N s/m\"")
            .replace("\"m2\"", "\"m^2\"");
        assert_eq!(old.matches('^').count(), 5, "{old}");
        assert_eq!(UncertaintyBox::from_toml_str(&old).unwrap(), UncertaintyBox::paper());
        let wrong = old.replace("\"m^3/Pa\"", "\"m^3/bar\"");
        assert_eq!(
            UncertaintyBox::from_toml_str(&wrong).unwrap_err(),
            PlantError::WrongUnit { param: "C".into(), found: "m^3/bar".into(), expected: "m3/Pa".into() }
        );
    }

    #[test]
    fn a_scaled_box_moves_each_end_toward_the_nominal_by_the_scale() {
        let paper = UncertaintyBox::paper();
        assert_eq!(paper.scaled(1.0).unwrap(), paper);
        // Half the paper's box: tau 30..40 ms becomes 32.5..37.5 ms, Kp 0..5e-12 becomes
        // 1.25e-12..3.75e-12; at 0 every range is the nominal alone.
        let half = paper.scaled(0.5).unwrap();
        let tau = half.range(Param::Tau);
        assert!((tau.min - 0.0325).abs() < 1e-15 && (tau.max - 0.0375).abs() < 1e-15, "{tau:?}");
        let kp = half.range(Param::Kp);
        assert!((kp.min - 1.25e-12).abs() < 1e-25 && (kp.max - 3.75e-12).abs() < 1e-25, "{kp:?}");
        let point = paper.scaled(0.0).unwrap();
        assert!(Param::ALL.iter().all(|&p| {
            let r = point.range(p);
            r.min == r.nominal && r.max == r.nominal
        }));
        // Twice the box takes Kp below 0 (its range starts at 0): refused as the plant file is.
        assert!(matches!(paper.scaled(2.0), Err(PlantError::Unphysical { ref param, .. }) if param == "Kp"));
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            assert!(matches!(paper.scaled(bad), Err(PlantError::BadScale { .. })), "{bad}");
        }
    }

    #[test]
    fn plant_file_round_trips() {
        let a = UncertaintyBox::paper();
        assert_eq!(UncertaintyBox::from_toml_str(&a.to_toml()).unwrap(), a);
    }

    fn paper_with(param: &str, replace: &str, by: &str) -> String {
        let text = UncertaintyBox::paper().to_toml();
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
                format!("{}[kv]\nnominal = 1\n", UncertaintyBox::paper().to_toml()),
                PlantError::UnknownParameter { name: "kv".into(), allowed: Param::names() },
            ),
        ];
        for (text, want) in cases {
            assert_eq!(UncertaintyBox::from_toml_str(&text).unwrap_err(), want);
        }
        let missing = UncertaintyBox::paper().to_toml().replace("[Ao]", "[Ao_removed]");
        assert!(matches!(UncertaintyBox::from_toml_str(&missing), Err(PlantError::UnknownParameter { .. })));
        assert!(matches!(UncertaintyBox::from_toml_str("[ke"), Err(PlantError::Syntax { .. })));
    }

    /// The paper's file with the `[param]` table replaced by `param = value` at the top.
    fn paper_with_value(param: &str, value: &str) -> String {
        let text = UncertaintyBox::paper().to_toml();
        let start = text.find(&format!("[{param}]")).unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        format!("{param} = {value}\n{}{}", &text[..start], &text[end..])
    }

    // Regression (fuzzing): a syntax error was toml's multi-line report with the source line
    // echoed (the whole line, however long); it is one line with the line and column.
    #[test]
    fn syntax_errors_are_one_line_with_line_and_column() {
        let err = UncertaintyBox::from_toml_str(&paper_with("ke", "max = 1e5", "max = 1e5\nmax = 2")).unwrap_err();
        assert_eq!(err, PlantError::Syntax { line: 6, column: 1, message: "duplicate key".into() });
        assert_eq!(err.to_string(), "plant file is not valid TOML: line 6, column 1: duplicate key");
        let deep = format!("[ke]\nnominal = {}1{}\n", "[".repeat(100_000), "]".repeat(100_000));
        let msg = UncertaintyBox::from_toml_str(&deep).unwrap_err().to_string();
        assert!(msg.starts_with("plant file is not valid TOML: line 2, column ") && msg.len() < 200, "{msg}");
        let err = UncertaintyBox::from_toml_str("[ke]\nnominal = é").unwrap_err();
        assert!(matches!(err, PlantError::Syntax { line: 2, column: 11, .. }), "{err}");
    }

    // Regression (fuzzing): `1e400` and a 20-digit integer were syntax errors naming no parameter
    // or field ("floating-point number overflowed", "invalid type: integer ... as i128").
    #[test]
    fn numbers_beyond_f64_or_i64_name_the_field() {
        let err = UncertaintyBox::from_toml_str(&paper_with("ke", "max = 1e5", "max = 1e400")).unwrap_err();
        assert_eq!(err, PlantError::NotFinite { param: "ke".into(), field: "max".into(), value: f64::INFINITY });
        let err =
            UncertaintyBox::from_toml_str(&paper_with("d", "min = 6e2", "min = 99999999999999999999")).unwrap_err();
        assert!(
            matches!(&err, PlantError::BadNumber { param, field, text, .. }
                if param == "d" && field == "min" && text == "99999999999999999999"),
            "{err:?}"
        );
        assert!(err.to_string().starts_with("parameter `d`: field `min` is 99999999999999999999: "), "{err}");
        // Hexadecimal integers in range are numbers like any other.
        let text = paper_with("ma", "nominal = 2e1", "nominal = 0x14");
        assert_eq!(UncertaintyBox::from_toml_str(&text).unwrap().range(Param::Ma).nominal, 20.0);
    }

    // Regression (fuzzing): a quoted key holding a newline (`"a\nb" = 1`) split the message in two.
    #[test]
    fn names_from_the_file_are_shown_on_one_line() {
        let err = UncertaintyBox::from_toml_str(&paper_with("ke", "min = 5e4", "\"a\\nb\" = 5e4")).unwrap_err();
        assert_eq!(err, PlantError::UnknownKey { param: "ke".into(), key: "a\nb".into() });
        assert!(err.to_string().contains("unknown key `a\\nb`") && !err.to_string().contains('\n'), "{err}");
        let err = UncertaintyBox::from_toml_str(&paper_with("ke", "unit = \"N/m\"", "unit = \"N/m\\n\"")).unwrap_err();
        assert!(err.to_string().contains("unit `N/m\\n`"), "{err}");
    }

    // The type found is named beside the one expected.
    #[test]
    fn wrong_types_say_what_was_found() {
        let err = UncertaintyBox::from_toml_str(&paper_with("ke", "min = 5e4", "min = \"5e4\"")).unwrap_err();
        assert_eq!(err.to_string(), "parameter `ke`: field `min` must be a number, not string");
        let err = UncertaintyBox::from_toml_str(&paper_with_value("tau", "0.035")).unwrap_err();
        assert_eq!(err, PlantError::NotATable { param: "tau".into(), found: "float".into() });
    }
}
