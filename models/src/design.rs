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
//!     "m": 1.4
//!   }
//! }
//! ```
//! Coefficients are in descending powers of `s` (python-control order). The file is read
//! strictly: an unknown or missing key, a non-finite coefficient, an improper controller or
//! prefilter, or a spec out of range is an error naming the field.

use std::path::Path;

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::error::DesignError;
use crate::specs::Specs;
use crate::tf::{Tf, TfData};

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
    controller: TfData,
    prefilter: TfData,
    specs: SpecsData,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecsData {
    frequencies: Vec<f64>,
    upper: TfData,
    lower: TfData,
    m: f64,
}

impl Design {
    /// The paper's design:
    /// `K(s) = (0.004 + 0.002 s + 4.9778e-5 s^2)(0.0623 s + 1) / (s (s/130 + 1)(0.1295 s + 1))`,
    /// `F(s) = (1 + s/16.25)(1 + s/z)(1 + s/conj z) / ((1 + s/104.36)(1 + s/p)(1 + s/conj p))`,
    /// `z = 20.08 + 145.74j`, `p = 4.52 + 2.09j`, with the paper's specs.
    pub fn paper() -> Design {
        let poly = |c: &[f64]| crate::poly::Poly::new(c.to_vec());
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

    /// Parses the JSON form shown in the module docs and checks it.
    pub fn from_json(text: &str) -> Result<Design, DesignError> {
        let data: DesignData =
            serde_json::from_str(text).map_err(|e| DesignError::Format { message: e.to_string() })?;
        let controller = Tf::from_data(&data.controller, "controller")?;
        controller.check_proper("controller")?;
        let prefilter = Tf::from_data(&data.prefilter, "prefilter")?;
        prefilter.check_proper("prefilter")?;
        let specs = Specs {
            frequencies: data.specs.frequencies,
            upper: Tf::from_data(&data.specs.upper, "specs.upper")?,
            lower: Tf::from_data(&data.specs.lower, "specs.lower")?,
            m: data.specs.m,
        };
        check_specs(&specs)?;
        Ok(Design { controller, prefilter, specs })
    }

    /// The JSON form, pretty-printed.
    pub fn to_json(&self) -> String {
        let data = DesignData {
            controller: self.controller.to_data(),
            prefilter: self.prefilter.to_data(),
            specs: SpecsData {
                frequencies: self.specs.frequencies.clone(),
                upper: self.specs.upper.to_data(),
                lower: self.specs.lower.to_data(),
                m: self.specs.m,
            },
        };
        serde_json::to_string_pretty(&data).expect("a design of finite numbers always serialises")
    }
}

/// `(1 + s/z)(1 + s/conj z) = 1 + 2 Re(z)/|z|^2 s + s^2/|z|^2`, descending.
fn unit_dc_pair(z: Complex64) -> crate::poly::Poly {
    let r2 = z.norm_sqr();
    crate::poly::Poly::new(vec![1.0 / r2, 2.0 * z.re / r2, 1.0])
}

fn check_specs(specs: &Specs) -> Result<(), DesignError> {
    if specs.frequencies.is_empty() {
        return Err(DesignError::Format {
            message: "`specs.frequencies` is empty; give at least one frequency".into(),
        });
    }
    for (i, &w) in specs.frequencies.iter().enumerate() {
        let ascending = i == 0 || w > specs.frequencies[i - 1];
        if !(w.is_finite() && w > 0.0 && ascending) {
            return Err(DesignError::BadSpec {
                field: format!("specs.frequencies[{i}]"),
                value: w,
                allowed: "a finite frequency in rad/s, greater than 0 and than the one before".into(),
            });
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
    use crate::error::LtiError;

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
}
