//! How an effect's value combines with the observables it acts on: the one type both the
//! effects ([`super::Effect`]) and the built-in formulas ([`super::Builtin`]) need.

/// How an effect's value combines with the observables it acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// `observable *= value`.
    Factor,
    /// `observable += value` (in the observable's unit).
    Add,
}
