//! The ten uncertain parameters of the actuator (Table 1): names, SI units, physical checks, ranges.

use super::error::PlantError;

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

    /// Position in a [`crate::plant::Plant`] array.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name used in files, on the command line and as FMU variable name (Table 1's).
    pub fn name(self) -> &'static str {
        ["ke", "Ks", "Kp", "C", "d", "ma", "Ai", "Ao", "ksp", "tau"][self.index()]
    }

    /// SI unit in Modelica's syntax (`m3/(Pa.s)`), as plant files, FMUs and the Modelica
    /// package write it.
    pub fn unit(self) -> &'static str {
        ["N/m", "m2/s", "m3/(Pa.s)", "m3/Pa", "N.s/m", "kg", "m2", "m2", "m/V", "s"][self.index()]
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
    /// The range itself if its values are finite and physical for `p` and `min <= nominal <=
    /// max`; otherwise the error naming the parameter and field.
    pub fn check(self, p: Param) -> Result<Range, PlantError> {
        let Range { nominal, min, max } = self;
        for (field, value) in [("nominal", nominal), ("min", min), ("max", max)] {
            p.check(field, value)?;
        }
        if min > max {
            return Err(PlantError::MinAboveMax { param: p.name().into(), min, max });
        }
        if !(min..=max).contains(&nominal) {
            return Err(PlantError::NominalOutOfRange { param: p.name().into(), nominal, min, max });
        }
        Ok(self)
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_point_grid_is_min_nominal_max() {
        // Table 1's C.
        let r = Range { nominal: 1.5e-11, min: 1e-11, max: 3e-11 };
        assert_eq!(r.points(3), vec![1e-11, 1.5e-11, 3e-11]);
        assert_eq!(r.points(1), vec![1.5e-11]);
        let five = r.points(5);
        assert_eq!(five.len(), 5);
        assert!((five[1] - 1.25e-11).abs() < 1e-24 && (five[3] - 2.25e-11).abs() < 1e-24);
        assert_eq!(r.points(2), vec![1e-11, 3e-11]);
    }

    #[test]
    fn varied_names_are_checked() {
        assert_eq!(Param::parse_list("ke, Ks").unwrap(), vec![Param::Ke, Param::Ks]);
        let err = Param::parse_list("ke,kS").unwrap_err();
        assert!(err.to_string().contains("`kS` is not a parameter"), "{err}");
    }
}
