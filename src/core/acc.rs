//! Rajamani's ACC with a constant time gap, as SUMO's Plexe CC model computes it.
//!
//! Mirrors `MSCFModel_CC::_acc` (eclipse-sumo 1.28, src/microsim/cfmodels/MSCFModel_CC.cpp),
//! commented there "Eq. 6.18 of the Rajamani book" (Vehicle Dynamics and Control):
//!
//! ```text
//! return -1.0 / headwayTime * (egoSpeed - predSpeed + vars->accLambda * (-gap2pred + headwayTime * egoSpeed + 2));
//! ```
//!
//! i.e. a_des = -(1/h) (v - v_p + lambda (s0 + h v - gap)) with s0 = 2 m hard-coded in SUMO.
//! Pure: no I/O, no clock, no allocation. It only computes the law; SUMO's CC/ACC switch
//! (`min(_cc, _acc)`, CC alone when gap > 250 m) and actuator limits live elsewhere.

use super::bounds::{finite_and, Refusal};

/// SUMO's `accHeadwayTime` default, s (`CC_VehicleVariables` constructor; set with `ccaht`).
pub const SUMO_TIME_GAP_S: f64 = 1.5;
/// SUMO's `accLambda` default, 1/s (vType attribute `lambda`, default 0.1).
pub const SUMO_LAMBDA_PER_S: f64 = 0.1;
/// The standstill gap SUMO hard-codes as the literal `2` in `_acc`, m.
pub const SUMO_STANDSTILL_GAP_M: f64 = 2.0;

/// Gains of the constant-time-gap ACC.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccParams {
    /// h, the time gap, s.
    pub time_gap_s: f64,
    /// lambda (`accLambda`), 1/s.
    pub lambda_per_s: f64,
    /// s0, the gap kept at standstill, m [default: 2].
    #[serde(default = "crate::law::interface::default_standstill_m")]
    pub standstill_gap_m: f64,
}

impl Default for AccParams {
    /// SUMO's defaults: h = 1.5 s, lambda = 0.1 1/s, s0 = 2 m.
    fn default() -> Self {
        Self {
            time_gap_s: SUMO_TIME_GAP_S,
            lambda_per_s: SUMO_LAMBDA_PER_S,
            standstill_gap_m: SUMO_STANDSTILL_GAP_M,
        }
    }
}

impl AccParams {
    /// Refuses non-finite values, h <= 0, lambda <= 0 and s0 < 0; the error names the key.
    pub fn validate(&self) -> Result<(), Refusal> {
        let Self {
            time_gap_s: h,
            lambda_per_s: lambda,
            standstill_gap_m: s0,
        } = *self;
        finite_and("time_gap_s", h, h > 0.0, "> 0")?;
        finite_and("lambda_per_s", lambda, lambda > 0.0, "> 0")?;
        finite_and("standstill_gap_m", s0, s0 >= 0.0, ">= 0")
    }
}

/// The ACC law for one follower; stateless.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Acc {
    pub params: AccParams,
}

impl Acc {
    /// An ACC with the given gains.
    pub fn new(params: AccParams) -> Self {
        Self { params }
    }

    /// Rajamani eq. 6.18 exactly as `_acc` evaluates it (same operation order).
    pub fn desired_accel_mps2(&self, speed_mps: f64, preceding_speed_mps: f64, gap_m: f64) -> f64 {
        let AccParams {
            time_gap_s: h,
            lambda_per_s: lambda,
            standstill_gap_m: s0,
        } = self.params;
        -1.0 / h * (speed_mps - preceding_speed_mps + lambda * (-gap_m + h * speed_mps + s0))
    }

    /// e = gap - (s0 + h v), m; positive means too far behind.
    pub fn spacing_error_m(&self, speed_mps: f64, gap_m: f64) -> f64 {
        gap_m - (self.params.standstill_gap_m + self.params.time_gap_s * speed_mps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sumo_defaults() {
        let p = AccParams::default();
        assert_eq!(p.time_gap_s, 1.5);
        assert_eq!(p.lambda_per_s, 0.1);
        assert_eq!(p.standstill_gap_m, 2.0);
        assert!(p.validate().is_ok());
    }

    #[test]
    fn equilibrium_is_zero() {
        // v = vp = 20, gap = 2 + 1.5*20 = 32: both brackets vanish.
        let acc = Acc::default();
        assert_eq!(acc.desired_accel_mps2(20.0, 20.0, 32.0), 0.0);
        assert_eq!(acc.spacing_error_m(20.0, 32.0), 0.0);
    }

    #[test]
    fn hand_worked_values() {
        let acc = Acc::default();
        // v = 20, vp = 18, gap = 30: -1/1.5 * (2 + 0.1*(-30 + 30 + 2)) = -2.2/1.5 = -1.4666...
        let a = acc.desired_accel_mps2(20.0, 18.0, 30.0);
        assert!((a - (-2.2 / 1.5)).abs() < 1e-12, "{a}");
        // e = 30 - (2 + 30) = -2 (too close).
        assert_eq!(acc.spacing_error_m(20.0, 30.0), -2.0);
        // h = 1, lambda = 0.5, s0 = 5; v = 10, vp = 12, gap = 25:
        // -1/1 * (-2 + 0.5*(-25 + 10 + 5)) = -(-2 - 5) = 7.
        let acc = Acc::new(AccParams {
            time_gap_s: 1.0,
            lambda_per_s: 0.5,
            standstill_gap_m: 5.0,
        });
        assert_eq!(acc.desired_accel_mps2(10.0, 12.0, 25.0), 7.0);
        assert_eq!(acc.spacing_error_m(10.0, 25.0), 10.0);
    }

    #[test]
    fn mirrors_the_cpp_expression_bit_for_bit() {
        let (v, vp, gap, h, l) = (23.7, 21.3, 27.9, 1.5, 0.1);
        let cpp = -1.0 / h * (v - vp + l * (-gap + h * v + 2.0));
        assert_eq!(Acc::default().desired_accel_mps2(v, vp, gap), cpp);
    }

    #[test]
    fn validate_names_the_key() {
        let bad = |p: AccParams| p.validate().unwrap_err().0;
        let d = AccParams::default();
        assert_eq!(
            bad(AccParams {
                time_gap_s: 0.0,
                ..d
            }),
            "time_gap_s"
        );
        assert_eq!(
            bad(AccParams {
                time_gap_s: f64::NAN,
                ..d
            }),
            "time_gap_s"
        );
        assert_eq!(
            bad(AccParams {
                lambda_per_s: -0.1,
                ..d
            }),
            "lambda_per_s"
        );
        assert_eq!(
            bad(AccParams {
                lambda_per_s: f64::INFINITY,
                ..d
            }),
            "lambda_per_s"
        );
        assert_eq!(
            bad(AccParams {
                standstill_gap_m: -1.0,
                ..d
            }),
            "standstill_gap_m"
        );
        assert!(AccParams {
            standstill_gap_m: 0.0,
            ..d
        }
        .validate()
        .is_ok());
    }
}
