//! PATH's CACC with constant spacing (Rajamani), as SUMO's Plexe CC model computes it.
//!
//! Mirrors `MSCFModel_CC::_cacc` (eclipse-sumo 1.28, src/microsim/cfmodels/MSCFModel_CC.cpp),
//! commented there "Eq. 7.39 of the Rajamani book" (Vehicle Dynamics and Control):
//!
//! ```text
//! double epsilon = -gap2pred + spacing;
//! double epsilon_dot = egoSpeed - predSpeed;
//! return caccAlpha1 * predAcceleration + caccAlpha2 * leaderAcceleration +
//!        caccAlpha3 * epsilon_dot + caccAlpha4 * (egoSpeed - leaderSpeed) + caccAlpha5 * epsilon;
//! ```
//!
//! with the alphas of `MSCFModel_CC::createVehicleVariables` / `recomputeParameters`:
//! a1 = 1 - C1, a2 = C1, a3 = -(2 xi - C1 (xi + sqrt(xi^2 - 1))) wn,
//! a4 = -(xi + sqrt(xi^2 - 1)) wn C1, a5 = -wn^2.
//!
//! Which accelerations SUMO feeds in: with `useControllerAcceleration` (key `ccca`, default
//! true in `CC_VehicleVariables`) predAcceleration/leaderAcceleration are the
//! *controller* accelerations `frontControllerAcceleration`/`leaderControllerAcceleration`
//! received through `ccpsa`/`cclsa`; with `ccca` = 0 they are the actual accelerations.
//! The predecessor and leader speeds are the received ones too; only the gap is radar.
//! Pure: no I/O, no clock, no allocation.

use super::bounds::{finite_and, Refusal};

/// SUMO's default C1 (vType attribute `c1`).
pub const SUMO_C1: f64 = 0.5;
/// SUMO's default damping ratio xi (vType attribute `xi`).
pub const SUMO_XI: f64 = 1.0;
/// SUMO's default bandwidth omega_n, rad/s (vType attribute `omegaN`).
pub const SUMO_OMEGA_N_RAD_PER_S: f64 = 0.2;
/// SUMO's default constant spacing, m (vType attribute `constSpacing`, key `ccsp`).
pub const SUMO_DESIRED_GAP_M: f64 = 5.0;

/// Gains of PATH's CACC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathCaccParams {
    /// C1, weight of the leader against the predecessor, in [0, 1].
    pub c1: f64,
    /// xi, damping ratio, >= 1.
    pub xi: f64,
    /// omega_n, bandwidth, rad/s.
    pub omega_n_rad_per_s: f64,
    /// The constant desired gap (SUMO's `caccSpacing`), m.
    pub desired_gap_m: f64,
}

impl Default for PathCaccParams {
    /// SUMO's defaults: C1 = 0.5, xi = 1, omega_n = 0.2 rad/s, spacing 5 m.
    fn default() -> Self {
        Self {
            c1: SUMO_C1,
            xi: SUMO_XI,
            omega_n_rad_per_s: SUMO_OMEGA_N_RAD_PER_S,
            desired_gap_m: SUMO_DESIRED_GAP_M,
        }
    }
}

impl PathCaccParams {
    /// Refuses non-finite values, C1 outside [0, 1], xi < 1 (sqrt(xi^2 - 1) would be NaN),
    /// omega_n <= 0 and a negative gap; the error names the key.
    pub fn validate(&self) -> Result<(), Refusal> {
        let Self {
            c1,
            xi,
            omega_n_rad_per_s: wn,
            desired_gap_m,
        } = *self;
        let gap = desired_gap_m;
        finite_and("c1", c1, (0.0..=1.0).contains(&c1), "in [0, 1]")?;
        finite_and("xi", xi, xi >= 1.0, ">= 1 (sqrt(xi^2 - 1))")?;
        finite_and("omega_n_rad_per_s", wn, wn > 0.0, "> 0")?;
        finite_and("desired_gap_m", gap, gap >= 0.0, ">= 0")
    }
}

/// PATH's CACC for one follower; stateless apart from the precomputed alphas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathCacc {
    params: PathCaccParams,
    alpha: [f64; 5],
}

impl Default for PathCacc {
    fn default() -> Self {
        Self::new(PathCaccParams::default())
    }
}

impl PathCacc {
    /// Precomputes alpha1..5 as `recomputeParameters` does; validate `params` first.
    pub fn new(params: PathCaccParams) -> Self {
        let PathCaccParams {
            c1,
            xi,
            omega_n_rad_per_s: wn,
            ..
        } = params;
        let alpha = [
            1.0 - c1,
            c1,
            -(2.0 * xi - c1 * (xi + (xi * xi - 1.0).sqrt())) * wn,
            -(xi + (xi * xi - 1.0).sqrt()) * wn * c1,
            -wn * wn,
        ];
        Self { params, alpha }
    }

    /// The gains this law was built from.
    pub fn params(&self) -> &PathCaccParams {
        &self.params
    }

    /// [alpha1, ..., alpha5] (`caccAlpha1..5`).
    pub fn alphas(&self) -> [f64; 5] {
        self.alpha
    }

    /// Rajamani eq. 7.39 exactly as `_cacc` evaluates it (same operation order).
    pub fn desired_accel_mps2(
        &self,
        speed_mps: f64,
        preceding_speed_mps: f64,
        preceding_accel_mps2: f64,
        leader_speed_mps: f64,
        leader_accel_mps2: f64,
        gap_m: f64,
    ) -> f64 {
        let [a1, a2, a3, a4, a5] = self.alpha;
        let epsilon = -gap_m + self.params.desired_gap_m;
        let epsilon_dot = speed_mps - preceding_speed_mps;
        a1 * preceding_accel_mps2
            + a2 * leader_accel_mps2
            + a3 * epsilon_dot
            + a4 * (speed_mps - leader_speed_mps)
            + a5 * epsilon
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn sumo_defaults_and_their_alphas() {
        let p = PathCaccParams::default();
        assert_eq!(
            (p.c1, p.xi, p.omega_n_rad_per_s, p.desired_gap_m),
            (0.5, 1.0, 0.2, 5.0)
        );
        assert!(p.validate().is_ok());
        // xi = 1 so sqrt(xi^2 - 1) = 0:
        // a1 = 0.5, a2 = 0.5, a3 = -(2 - 0.5*1)*0.2 = -0.3, a4 = -1*0.2*0.5 = -0.1, a5 = -0.04.
        let a = PathCacc::new(p).alphas();
        let want = [0.5, 0.5, -0.3, -0.1, -0.04];
        for (x, w) in a.iter().zip(want) {
            assert!(close(*x, w), "{a:?}");
        }
    }

    #[test]
    fn alphas_with_overdamping() {
        // C1 = 0.4, xi = 1.25, wn = 0.5: sqrt(1.5625 - 1) = 0.75, xi + 0.75 = 2.
        // a3 = -(2.5 - 0.4*2)*0.5 = -0.85, a4 = -2*0.5*0.4 = -0.4, a5 = -0.25.
        let c = PathCacc::new(PathCaccParams {
            c1: 0.4,
            xi: 1.25,
            omega_n_rad_per_s: 0.5,
            desired_gap_m: 5.0,
        });
        let want = [0.6, 0.4, -0.85, -0.4, -0.25];
        for (x, w) in c.alphas().iter().zip(want) {
            assert!(close(*x, w), "{:?}", c.alphas());
        }
    }

    #[test]
    fn hand_worked_value() {
        let c = PathCacc::default();
        // At spacing with matched speeds and zero accelerations: 0.
        assert_eq!(c.desired_accel_mps2(25.0, 25.0, 0.0, 25.0, 0.0, 5.0), 0.0);
        // v = 20, vp = 19, ap = 0.4, vl = 18, al = -0.2, gap = 7:
        // eps = -7 + 5 = -2, eps_dot = 1, v - vl = 2.
        // 0.5*0.4 + 0.5*(-0.2) - 0.3*1 - 0.1*2 - 0.04*(-2) = 0.2 - 0.1 - 0.3 - 0.2 + 0.08 = -0.32.
        let a = c.desired_accel_mps2(20.0, 19.0, 0.4, 18.0, -0.2, 7.0);
        assert!(close(a, -0.32), "{a}");
    }

    #[test]
    fn validate_names_the_key() {
        let bad = |p: PathCaccParams| p.validate().unwrap_err().0;
        let d = PathCaccParams::default();
        assert_eq!(bad(PathCaccParams { c1: 1.5, ..d }), "c1");
        assert_eq!(bad(PathCaccParams { c1: f64::NAN, ..d }), "c1");
        assert_eq!(bad(PathCaccParams { xi: 0.9, ..d }), "xi");
        assert_eq!(
            bad(PathCaccParams {
                xi: f64::INFINITY,
                ..d
            }),
            "xi"
        );
        assert_eq!(
            bad(PathCaccParams {
                omega_n_rad_per_s: 0.0,
                ..d
            }),
            "omega_n_rad_per_s"
        );
        assert_eq!(
            bad(PathCaccParams {
                desired_gap_m: -1.0,
                ..d
            }),
            "desired_gap_m"
        );
        // xi < 1 is exactly where the alphas would be NaN.
        assert!(PathCacc::new(PathCaccParams { xi: 0.9, ..d }).alphas()[2].is_nan());
    }
}
