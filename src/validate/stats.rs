//! Small statistics used by the workbench: distribution tails (from `statrs`), Holm's
//! correction, ranks, Spearman's correlation and least-squares curve fits.

use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, StudentsT};

/// P(X ≥ x) for X ~ χ²(k); 1 for x ≤ 0.
pub fn chi2_sf(x: f64, k: f64) -> f64 {
    if x.is_nan() || x <= 0.0 || k <= 0.0 {
        return 1.0;
    }
    ChiSquared::new(k).map(|d| d.sf(x)).unwrap_or(f64::NAN)
}

/// P(F ≥ f) for F ~ F(d1, d2).
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() || f <= 0.0 || d1 <= 0.0 || d2 <= 0.0 {
        return 1.0;
    }
    FisherSnedecor::new(d1, d2)
        .map(|d| d.sf(f))
        .unwrap_or(f64::NAN)
}

/// Two-sided p-value of Student's t with `df` degrees of freedom.
pub fn t_two_sided(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return if t.is_nan() { f64::NAN } else { 0.0 };
    }
    if df <= 0.0 {
        return f64::NAN;
    }
    StudentsT::new(0.0, 1.0, df)
        .map(|d| 2.0 * d.sf(t.abs()))
        .unwrap_or(f64::NAN)
}

/// The middle value of `v` once sorted, the upper one of the two for an even count (None when
/// empty): the scale the workbench takes from a set of σ.
pub(crate) fn upper_median(v: impl Iterator<Item = f64>) -> Option<f64> {
    let mut s: Vec<f64> = v.collect();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied()
}

/// Holm's step-down adjustment of p-values (family-wise error), in the input order.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut idx: Vec<usize> = (0..m).collect();
    idx.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![1.0; m];
    let mut run: f64 = 0.0;
    for (k, &i) in idx.iter().enumerate() {
        let adj = ((m - k) as f64 * p[i]).min(1.0);
        run = run.max(adj);
        out[i] = run;
    }
    out
}

/// Ranks (1-based, ties get their average rank).
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Pearson's correlation (NaN when either side is constant).
pub fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// Spearman's rank correlation and its two-sided p-value (t approximation, n − 2 dof).
pub fn spearman(x: &[f64], y: &[f64]) -> (f64, f64) {
    let rho = pearson(&ranks(x), &ranks(y));
    let n = x.len() as f64;
    if !rho.is_finite() || n < 3.0 {
        return (f64::NAN, f64::NAN);
    }
    let t = rho * ((n - 2.0) / (1.0 - rho * rho).max(1e-300)).sqrt();
    (rho, t_two_sided(t, n - 2.0))
}

/// R² of the least-squares fit of `y` on the columns of `basis` plus an intercept, and the
/// fitted values. None when the basis is degenerate.
pub fn r2_fit(basis: &[Vec<f64>], y: &[f64]) -> Option<(f64, Vec<f64>)> {
    let n = y.len();
    let k = basis.len() + 1;
    if n <= k {
        return None;
    }
    let a = nalgebra::DMatrix::from_fn(n, k, |i, j| if j == 0 { 1.0 } else { basis[j - 1][i] });
    let b = nalgebra::DVector::from_column_slice(y);
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if svd.singular_values.min() <= smax * 1e-10 {
        return None;
    }
    let beta = svd.solve(&b, 0.0).ok()?;
    let fit = &a * beta;
    let my = y.iter().sum::<f64>() / n as f64;
    let tss: f64 = y.iter().map(|v| (v - my).powi(2)).sum();
    let rss: f64 = y.iter().zip(fit.iter()).map(|(v, f)| (v - f).powi(2)).sum();
    if tss <= 0.0 {
        return None;
    }
    Some((1.0 - rss / tss, fit.iter().copied().collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tails_match_scipy() {
        // scipy.stats.chi2.sf(3.84, 1) = 0.050043521248705
        assert!((chi2_sf(3.84, 1.0) - 0.050043521248705).abs() < 1e-9);
        // F(2, d2) has the closed form sf = (1 + 2F/d2)^(−d2/2) = (1 + 8/30)^(−15)
        // = 0.028844623295697 (also scipy.stats.f.sf(4.0, 2, 30)).
        assert!((f_sf(4.0, 2.0, 30.0) - 0.028844623295697).abs() < 1e-9);
        // 2*scipy.stats.t.sf(2.0, 10) = 0.073388034770
        assert!((t_two_sided(2.0, 10.0) - 0.073388034770).abs() < 1e-8);
    }

    #[test]
    fn holm_by_hand() {
        // p = [0.01, 0.04, 0.03], m = 3: sorted 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 → max 0.06.
        let a = holm(&[0.01, 0.04, 0.03]);
        assert!(
            (a[0] - 0.03).abs() < 1e-12
                && (a[2] - 0.06).abs() < 1e-12
                && (a[1] - 0.06).abs() < 1e-12
        );
    }

    #[test]
    fn spearman_with_ties() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), [3.5, 1.0, 3.5, 2.0]);
        let (rho, _) = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 8.0, 16.0, 32.0]);
        assert!((rho - 1.0).abs() < 1e-12);
        // scipy.stats.spearmanr([1,2,3,4,5,6],[2,1,4,3,6,5]) = (0.8285714, p = 0.04156)
        let (rho, p) = spearman(
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            &[2.0, 1.0, 4.0, 3.0, 6.0, 5.0],
        );
        assert!((rho - 0.8285714285714).abs() < 1e-9);
        assert!((p - 0.0415626938).abs() < 1e-6, "{p}");
    }

    #[test]
    fn quadratic_fit_is_exact_on_a_parabola() {
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 1.0 + 0.5 * v - 0.2 * v * v).collect();
        let (r2, _) = r2_fit(&[x.clone(), x.iter().map(|v| v * v).collect()], &y).unwrap();
        assert!((r2 - 1.0).abs() < 1e-12);
    }
}
