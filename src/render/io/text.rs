//! Number parsing shared by the text readers: every failure names the file, the 1-based line
//! and the column.

use crate::error::{Error, Result};
use std::path::Path;

/// A finite float; `nan`, `inf` and text are errors.
pub(crate) fn f64_at(path: &Path, line: usize, col: &str, tok: &str) -> Result<f64> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(Error::parse(
            path,
            Some(line),
            format!("column `{col}`: `{tok}` is not a finite number"),
        )),
        Err(_) => Err(Error::parse(
            path,
            Some(line),
            format!("column `{col}`: `{tok}` is not a number"),
        )),
    }
}

/// A non-negative integer id (`12`, also `12.0` as some writers print floats).
pub(crate) fn id_at(path: &Path, line: usize, col: &str, tok: &str) -> Result<u64> {
    if let Ok(v) = tok.parse::<u64>() {
        return Ok(v);
    }
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 9.0e15 => Ok(v as u64),
        _ => Err(Error::parse(
            path,
            Some(line),
            format!("column `{col}`: `{tok}` is not a non-negative integer id"),
        )),
    }
}

/// An integer (type, material id).
pub(crate) fn i64_at(path: &Path, line: usize, col: &str, tok: &str) -> Result<i64> {
    if let Ok(v) = tok.parse::<i64>() {
        return Ok(v);
    }
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(v as i64),
        _ => Err(Error::parse(
            path,
            Some(line),
            format!("column `{col}`: `{tok}` is not an integer"),
        )),
    }
}

/// A flag: `0`/`1` (also `0.0`/`1.0`), `true`/`false`, `True`/`False`.
pub(crate) fn bool_at(path: &Path, line: usize, col: &str, tok: &str) -> Result<bool> {
    match tok {
        "1" | "true" | "True" | "TRUE" => return Ok(true),
        "0" | "false" | "False" | "FALSE" => return Ok(false),
        _ => {}
    }
    match tok.parse::<f64>() {
        Ok(v) if v == 0.0 || v == 1.0 => Ok(v == 1.0),
        _ => Err(Error::parse(
            path,
            Some(line),
            format!("column `{col}`: `{tok}` is not a flag (0, 1, true or false)"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_their_errors() {
        let p = Path::new("f.txt");
        assert_eq!(f64_at(p, 3, "x", "1e-3").unwrap(), 1e-3);
        let e = f64_at(p, 3, "x", "nan").unwrap_err().to_string();
        assert_eq!(e, "f.txt:3: column `x`: `nan` is not a finite number");
        let e = f64_at(p, 4, "radius", "abc").unwrap_err().to_string();
        assert_eq!(e, "f.txt:4: column `radius`: `abc` is not a number");
        assert_eq!(id_at(p, 1, "id", "7").unwrap(), 7);
        assert_eq!(id_at(p, 1, "id", "7.0").unwrap(), 7);
        assert!(id_at(p, 1, "id", "-1").is_err());
        assert_eq!(i64_at(p, 1, "type", "-2").unwrap(), -2);
        assert!(bool_at(p, 1, "fixed", "1").unwrap());
        assert!(bool_at(p, 1, "fixed", "True").unwrap());
        assert!(!bool_at(p, 1, "fixed", "0.0").unwrap());
        let e = bool_at(p, 5, "fixed", "2").unwrap_err().to_string();
        assert_eq!(
            e,
            "f.txt:5: column `fixed`: `2` is not a flag (0, 1, true or false)"
        );
    }
}
