//! Length units: the unit a file states (LAMMPS `ITEM: UNITS`, EDEM header brackets) or the
//! user's `--length-unit`, resolved to a factor to metres.

use crate::error::{Error, Result};
use std::path::Path;

/// A length unit the user can name with `--length-unit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
    /// Micrometres.
    Um,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn factor(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Mm => 1e-3,
            LengthUnit::Um => 1e-6,
        }
    }
    /// The unit's name (`m`, `mm`, `um`).
    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::M => "m",
            LengthUnit::Mm => "mm",
            LengthUnit::Um => "um",
        }
    }
}

impl std::str::FromStr for LengthUnit {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "m" => Ok(LengthUnit::M),
            "mm" => Ok(LengthUnit::Mm),
            "um" | "µm" | "μm" => Ok(LengthUnit::Um),
            _ => Err(Error::param(
                "--length-unit",
                format!("`{s}` is not m, mm or um"),
            )),
        }
    }
}

/// Where a snapshot's length unit comes from.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum UnitSource {
    /// The file does not say.
    #[default]
    Unspecified,
    /// The file says.
    File {
        /// Metres per file length unit.
        factor: f64,
        /// The unit as the file names it (`si`, `mm`, ...).
        name: String,
        /// m/s per file velocity unit, when the file's unit system fixes it.
        velocity: Option<f64>,
    },
}

impl UnitSource {
    /// The factor for velocities: the file's own, else the length factor (time in seconds).
    pub(crate) fn velocity_factor(&self, length_factor: f64) -> Option<f64> {
        match self {
            UnitSource::File { velocity, .. } => velocity.or(Some(length_factor)),
            UnitSource::Unspecified => Some(length_factor),
        }
    }
}

/// The unit styles of the LAMMPS `units` command.
pub(crate) const LAMMPS_STYLES: [&str; 8] = [
    "lj", "real", "metal", "si", "cgs", "electron", "micro", "nano",
];

/// A LAMMPS unit style (`ITEM: UNITS`) → source; `lj` (reduced units) says nothing about metres.
pub(crate) fn lammps_style(style: &str) -> UnitSource {
    // (length m per unit, velocity m/s per unit) from the LAMMPS `units` command doc.
    let (l, v) = match style {
        "si" => (1.0, 1.0),
        "cgs" => (1e-2, 1e-2),
        "micro" => (1e-6, 1.0),
        "nano" => (1e-9, 1.0),
        "metal" => (1e-10, 100.0),
        "real" => (1e-10, 1e5),
        "electron" => (5.291_772_109e-11, 5.291_772_109e-11 / 1e-15),
        _ => return UnitSource::Unspecified,
    };
    UnitSource::File {
        factor: l,
        name: style.to_string(),
        velocity: Some(v),
    }
}

/// A length unit written in a header (`m`, `mm`, `µm`, `cm`, `nm`, `in`) → metres per unit.
pub(crate) fn parse_length(s: &str) -> Option<f64> {
    Some(match s.trim() {
        "m" => 1.0,
        "cm" => 1e-2,
        "mm" => 1e-3,
        "um" | "µm" | "μm" | "micron" => 1e-6,
        "nm" => 1e-9,
        "in" => 0.0254,
        _ => return None,
    })
}

/// Resolves the factor to metres: the file's unit when it states one (a contradicting
/// `--length-unit` is an error), else `--length-unit`, else metres.
pub(crate) fn resolve(path: &Path, src: &UnitSource, flag: Option<LengthUnit>) -> Result<f64> {
    match (src, flag) {
        (UnitSource::File { factor, name, .. }, Some(u)) => {
            if ((factor - u.factor()) / factor).abs() > 1e-9 {
                return Err(Error::parse(
                    path,
                    None,
                    format!(
                        "the file states its length unit as `{name}` but --length-unit is {}; drop the flag or fix the file",
                        u.name()
                    ),
                ));
            }
            Ok(*factor)
        }
        (UnitSource::File { factor, .. }, None) => Ok(*factor),
        (UnitSource::Unspecified, Some(u)) => Ok(u.factor()),
        (UnitSource::Unspecified, None) => Ok(1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_unit_wins_and_conflicts_are_errors() {
        let p = Path::new("f");
        let si = lammps_style("si");
        assert_eq!(resolve(p, &si, None).unwrap(), 1.0);
        assert_eq!(resolve(p, &si, Some(LengthUnit::M)).unwrap(), 1.0);
        let e = resolve(p, &si, Some(LengthUnit::Mm))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`si`") && e.contains("mm"), "{e}");
        assert_eq!(
            resolve(p, &UnitSource::Unspecified, Some(LengthUnit::Um)).unwrap(),
            1e-6
        );
        assert_eq!(resolve(p, &lammps_style("lj"), None).unwrap(), 1.0);
        assert_eq!(parse_length("µm"), Some(1e-6));
        assert_eq!(parse_length("ft"), None);
    }
}
