//! Group summaries: n, mean, SD, SEM, t confidence interval of the mean, median, quartiles
//! (numpy's default linear interpolation, Hyndman & Fan type 7), min, max.

use super::dist::t_quantile;
use crate::error::{Error, Result};
use serde::Serialize;

/// Descriptive statistics of one group of values, in the unit of the metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Descriptives {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 denominator).
    pub sd: f64,
    /// Standard error of the mean, SD / √n.
    pub sem: f64,
    /// Lower end of the confidence interval of the mean: mean − t(1 − α/2, n − 1) · SEM.
    pub mean_ci_low: f64,
    /// Upper end of the confidence interval of the mean.
    pub mean_ci_high: f64,
    /// Median.
    pub median: f64,
    /// First quartile (25th percentile, linear interpolation).
    pub q1: f64,
    /// Third quartile (75th percentile, linear interpolation).
    pub q3: f64,
    /// Interquartile range q3 − q1.
    pub iqr: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// Arithmetic mean (NaN for an empty slice; callers check n).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample variance with the n − 1 denominator (two-pass, so constant data give exactly 0).
pub fn variance(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() as f64 - 1.0)
}

/// The `p` quantile (0 ≤ p ≤ 1) of sorted values by linear interpolation between order
/// statistics (numpy `percentile`'s default, type 7).
///
/// # Panics
/// When `sorted` is empty.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    assert!(!sorted.is_empty(), "quantile of no values");
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Sorts a copy of `x` (values are finite: they come from parsed table cells).
pub fn sorted(x: &[f64]) -> Vec<f64> {
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

/// Summarises `x` with a `level` (e.g. 0.95) confidence interval of the mean.
/// Needs at least two values.
pub fn summarize(x: &[f64], level: f64) -> Result<Descriptives> {
    if x.len() < 2 {
        return Err(Error::Stats(format!(
            "a summary needs at least 2 values, got {}",
            x.len()
        )));
    }
    let n = x.len();
    let m = mean(x);
    let sd = variance(x).sqrt();
    let sem = sd / (n as f64).sqrt();
    let half = t_quantile(0.5 + level / 2.0, n as f64 - 1.0) * sem;
    let s = sorted(x);
    let q1 = quantile_sorted(&s, 0.25);
    let q3 = quantile_sorted(&s, 0.75);
    Ok(Descriptives {
        n,
        mean: m,
        sd,
        sem,
        mean_ci_low: m - half,
        mean_ci_high: m + half,
        median: quantile_sorted(&s, 0.5),
        q1,
        q3,
        iqr: q3 - q1,
        min: s[0],
        max: s[n - 1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_summary() {
        let s = summarize(&[1.0, 2.0, 3.0, 4.0], 0.95).unwrap();
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, 2.5);
        assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        // numpy.percentile([1, 2, 3, 4], [25, 50, 75]) = [1.75, 2.5, 3.25]
        assert_eq!((s.q1, s.median, s.q3), (1.75, 2.5, 3.25));
        assert_eq!((s.min, s.max, s.iqr), (1.0, 4.0, 1.5));
        assert!(summarize(&[1.0], 0.95).is_err());
    }

    #[test]
    fn constant_group_has_zero_spread() {
        let s = summarize(&[2.5; 6], 0.95).unwrap();
        assert_eq!(
            (s.sd, s.sem, s.mean_ci_low, s.mean_ci_high),
            (0.0, 0.0, 2.5, 2.5)
        );
    }
}
