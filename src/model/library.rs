//! The built-in effects: physically described modifications that matter for stalk cutting.
//!
//! Each is written so that its neutral parameter value (0) leaves the model unchanged, which
//! makes "the model without the effect" the null hypothesis of the likelihood-ratio test.

use super::mode::Mode;
use super::Param;

/// A built-in effect's formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Builtin {
    /// Wedge angle raises the compressive (radial) force.
    WedgeAngle,
    /// Strain-rate strengthening with cutting speed.
    RateStrengthening,
    /// Edge wear growing with cut order.
    EdgeWear,
    /// Stalk diameter scaling beyond the model's.
    DiameterScaling,
    /// Moisture / turgor softening.
    MoistureSoftening,
    /// Blade–tissue friction.
    Friction,
}

/// Reference blade edge angle of [`Builtin::WedgeAngle`], degrees.
pub const WEDGE_REF_DEG: f64 = 30.0;
/// Reference cutting speed of [`Builtin::RateStrengthening`], m/s (quasi-static calibration
/// is far below; 10 m/s is a typical rotary-blade edge speed).
pub const RATE_REF_M_S: f64 = 10.0;
/// Reference stalk diameter of [`Builtin::DiameterScaling`], mm.
pub const DIAMETER_REF_MM: f64 = 8.0;
/// Reference moisture of [`Builtin::MoistureSoftening`], % wet basis.
pub const MOISTURE_REF_PCT: f64 = 85.0;

/// Every built-in effect, in listing order.
pub(super) const ALL: [Builtin; 6] = [
    Builtin::WedgeAngle,
    Builtin::RateStrengthening,
    Builtin::EdgeWear,
    Builtin::DiameterScaling,
    Builtin::MoistureSoftening,
    Builtin::Friction,
];

impl Builtin {
    /// The effect's name (what `--with` takes).
    pub fn name(self) -> &'static str {
        match self {
            Builtin::WedgeAngle => "wedge_angle",
            Builtin::RateStrengthening => "rate_strengthening",
            Builtin::EdgeWear => "edge_wear",
            Builtin::DiameterScaling => "diameter_scaling",
            Builtin::MoistureSoftening => "moisture_softening",
            Builtin::Friction => "friction",
        }
    }

    /// One-line physical description.
    pub fn description(self) -> &'static str {
        match self {
            Builtin::WedgeAngle => {
                "a blunter blade edge (larger wedge angle) pushes more tissue aside: the \
                 compressive (radial) force scales by 1 + c·(tan(β/2) − tan(15°)), β = blade_angle_deg"
            }
            Builtin::RateStrengthening => {
                "tissue strength rises (m > 0) or falls (m < 0) with loading rate, so strengths \
                 calibrated quasi-statically err more at speed: forces scale by (v/10 m/s)^m, \
                 v = cutting_speed_m_s"
            }
            Builtin::EdgeWear => {
                "the edge rounds as it cuts: forces grow by w per 100 cuts, 1 + w·cut_index/100"
            }
            Builtin::DiameterScaling => {
                "thicker stalks have a stiffer rind and denser bundles than the model's geometry \
                 alone says: forces scale by (diameter_mm/8 mm)^α"
            }
            Builtin::MoistureSoftening => {
                "wetter (turgid) tissue fails at a different stress: forces scale by \
                 exp(−s·(moisture_pct − 85 %)), s > 0 softens"
            }
            Builtin::Friction => {
                "Coulomb friction on the blade faces adds μ times the compressive force to the \
                 tangential force: F_t += μ·F_n"
            }
        }
    }

    /// Its parameters, each at its neutral value.
    pub fn params(self) -> Vec<Param> {
        match self {
            Builtin::WedgeAngle => vec![Param::free(
                "wedge_c",
                0.0,
                -0.9,
                10.0,
                "1",
                "radial force change per unit of tan(β/2)",
            )],
            Builtin::RateStrengthening => vec![Param::free(
                "rate_m",
                0.0,
                -1.0,
                1.0,
                "1",
                "strain-rate sensitivity exponent",
            )],
            Builtin::EdgeWear => vec![Param::free(
                "wear_w",
                0.0,
                -0.5,
                5.0,
                "1/(100 cuts)",
                "relative force increase per 100 cuts",
            )],
            Builtin::DiameterScaling => vec![Param::free(
                "diameter_alpha",
                0.0,
                -3.0,
                3.0,
                "1",
                "extra diameter exponent",
            )],
            Builtin::MoistureSoftening => vec![Param::free(
                "moisture_s",
                0.0,
                -0.3,
                0.3,
                "1/%",
                "softening per percent moisture",
            )],
            Builtin::Friction => vec![Param::free(
                "friction_mu",
                0.0,
                0.0,
                2.0,
                "1",
                "blade–tissue friction coefficient",
            )],
        }
    }

    /// The observables (patterns) it acts on.
    pub fn on(self) -> Vec<String> {
        let v: &[&str] = match self {
            Builtin::WedgeAngle => &["peak_radial_n"],
            Builtin::Friction => &["peak_tangential_n"],
            _ => &["peak_*_n"],
        };
        v.iter().map(|s| s.to_string()).collect()
    }

    /// The row variables it reads.
    pub fn variables(self) -> &'static [&'static str] {
        match self {
            Builtin::WedgeAngle => &["blade_angle_deg"],
            Builtin::RateStrengthening => &["cutting_speed_m_s"],
            Builtin::EdgeWear => &["cut_index"],
            Builtin::DiameterScaling => &["diameter_mm"],
            Builtin::MoistureSoftening => &["moisture_pct"],
            Builtin::Friction => &[],
        }
    }

    /// Model outputs it reads (besides the ones it modifies).
    pub fn reads_outputs(self) -> &'static [&'static str] {
        match self {
            Builtin::Friction => &["peak_radial_n"],
            _ => &[],
        }
    }

    /// How it combines with the outputs.
    pub fn mode(self) -> Mode {
        match self {
            Builtin::Friction => Mode::Add,
            _ => Mode::Factor,
        }
    }

    /// Its value for parameters `p`, row variables `x` (in [`Builtin::variables`] order) and
    /// read outputs `o` (in [`Builtin::reads_outputs`] order).
    pub fn value(self, p: &[f64], x: &[f64], o: &[f64]) -> f64 {
        match self {
            Builtin::WedgeAngle => {
                let half = (x[0] * 0.5).to_radians();
                1.0 + p[0] * (half.tan() - (WEDGE_REF_DEG * 0.5).to_radians().tan())
            }
            Builtin::RateStrengthening => (x[0] / RATE_REF_M_S).powf(p[0]),
            Builtin::EdgeWear => 1.0 + p[0] * x[0] / 100.0,
            Builtin::DiameterScaling => (x[0] / DIAMETER_REF_MM).powf(p[0]),
            Builtin::MoistureSoftening => (-p[0] * (x[0] - MOISTURE_REF_PCT)).exp(),
            Builtin::Friction => p[0] * o[0],
        }
    }
}

/// Names of the built-in effects.
pub fn builtin_names() -> Vec<&'static str> {
    ALL.iter().map(|b| b.name()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_parameter_leaves_the_model_unchanged() {
        for b in ALL {
            let params = b.params();
            let p: Vec<f64> = params.iter().map(|p| p.value).collect();
            assert!(p.iter().all(|&v| v == 0.0), "{}", b.name());
            let x = vec![42.0; b.variables().len()];
            let v = b.value(&p, &x, &[7.0]);
            let neutral = match b.mode() {
                Mode::Factor => 1.0,
                Mode::Add => 0.0,
            };
            assert_eq!(v, neutral, "{}", b.name());
            assert!(params.iter().all(|p| p.lo <= p.value && p.value <= p.hi));
        }
        assert!(ALL.len() >= 6);
    }

    #[test]
    fn values_by_hand() {
        // tan(37.5°) − tan(15°) = 0.767327 − 0.267949 = 0.499378
        let v = Builtin::WedgeAngle.value(&[1.0], &[75.0], &[]);
        assert!((v - 1.499378).abs() < 1e-6, "{v}");
        assert!((Builtin::RateStrengthening.value(&[0.5], &[40.0], &[]) - 2.0).abs() < 1e-12);
        assert_eq!(Builtin::EdgeWear.value(&[0.2], &[50.0], &[]), 1.1);
        assert!((Builtin::DiameterScaling.value(&[2.0], &[4.0], &[]) - 0.25).abs() < 1e-12);
        assert!(
            (Builtin::MoistureSoftening.value(&[0.1], &[95.0], &[]) - (-1f64).exp()).abs() < 1e-12
        );
        assert_eq!(Builtin::Friction.value(&[0.3], &[], &[10.0]), 3.0);
    }
}
