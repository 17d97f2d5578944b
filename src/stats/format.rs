//! Number formatting shared by the comparison's notes and its report.

/// Formats a p-value: three significant digits down to 0.001, scientific below.
pub fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        return "n/a".into();
    }
    if p == 0.0 {
        return "< 1e-300".into();
    }
    if p >= 0.001 {
        let s = format!("{p:.3}");
        if p >= 0.1 {
            s
        } else {
            format!("{}", sig(p, 3))
        }
    } else {
        format!("{p:.1e}")
    }
}

/// `x` rounded to `digits` significant digits, as a plain number.
fn sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let mag = x.abs().log10().floor() as i32;
    let f = 10f64.powi(digits - 1 - mag);
    (x * f).round() / f
}
