//! The Kepler problem: a nonlinear problem with an exact solution (through Kepler's
//! equation), for the orders of the adaptive and implicit methods away from linearity.

use super::{ExactSolution, info, outputs};
use crate::{HubState, Model, ModelInfo, Outputs};

/// Eccentricity of [`Kepler`]'s orbit.
const ECCENTRICITY: f64 = 0.5;

static KEPLER: ModelInfo = info(
    "kepler",
    &["x", "y"],
    false,
    // Pericentre of a = 1, e = ½: (1 − e, 0) with speed √((1 + e)/(1 − e)) = √3.
    &[1.0 - ECCENTRICITY, 0.0],
    &[0.0, 1.732_050_807_568_877_2],
    2.0 * core::f64::consts::PI,
);

/// q̈ = −μ q/|q|³ with μ = 1: an ellipse of semi-major axis a = 1 and eccentricity ½,
/// period 2π, starting at the pericentre. The exact solution is x = a (cos E − e),
/// y = a √(1 − e²) sin E with Kepler's equation E − e sin E = n t (n = 1), solved by
/// Newton to rounding; the speed varies 3× around the orbit, so every method meets a
/// genuinely nonlinear, non-uniform problem.
#[derive(Clone, Copy, Debug, Default)]
pub struct Kepler;

impl Kepler {
    /// The orbit of this problem.
    pub fn new() -> Self {
        Kepler
    }

    /// The eccentric anomaly E at time t: root of E − e sin E = t.
    pub fn eccentric_anomaly(t: f64) -> f64 {
        let e = ECCENTRICITY;
        let mut big_e = t + e * t.sin();
        for _ in 0..50 {
            let d = (big_e - e * big_e.sin() - t) / (1.0 - e * big_e.cos());
            big_e -= d;
            if d.abs() <= 1e-16 * (1.0 + big_e.abs()) {
                break;
            }
        }
        big_e
    }
}

impl Kepler {
    fn jac_q(&self, _t: f64, q: &[f64], _u: &[f64], out: &mut [f64]) {
        // ∂f_i/∂q_j = −δ_ij/r³ + 3 q_i q_j/r⁵ (column-major).
        let r2 = q[0] * q[0] + q[1] * q[1];
        let r3 = r2 * r2.sqrt();
        let r5 = r3 * r2;
        let (x, y) = (q[0], q[1]);
        out.copy_from_slice(&[
            -1.0 / r3 + 3.0 * x * x / r5,
            3.0 * x * y / r5,
            3.0 * x * y / r5,
            -1.0 / r3 + 3.0 * y * y / r5,
        ]);
    }
    fn jac_u(&self, _t: f64, _q: &[f64], _u: &[f64], out: &mut [f64]) {
        out.fill(0.0);
    }
}

impl Model for Kepler {
    fn info(&self) -> &'static ModelInfo {
        &KEPLER
    }
    fn mass(&self, _hub: HubState, _q: &[f64], m: &mut [f64]) {
        m.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
    }
    fn forcing(&self, _hub: HubState, q: &[f64], _u: &[f64], f: &mut [f64]) {
        let r2 = q[0] * q[0] + q[1] * q[1];
        let r3 = r2 * r2.sqrt();
        f[0] = -q[0] / r3;
        f[1] = -q[1] / r3;
    }
    fn mass_v_dq(&self, _hub: HubState, _q: &[f64], _v: &[f64], out: &mut [f64]) {
        out.fill(0.0);
    }
    fn outputs(&self, _hub: HubState, q: &[f64], u: &[f64]) -> Outputs {
        let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
        let energy = 0.5 * (u[0] * u[0] + u[1] * u[1]) - 1.0 / r;
        outputs(q, energy, q[0] * u[1] - q[1] * u[0])
    }
    fn evaluate_all(
        &self,
        hub: HubState,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
        dq: &mut [f64],
        du: &mut [f64],
    ) {
        self.mass(hub, q, m);
        self.forcing(hub, q, u, f);
        self.jac_q(hub.t, q, u, dq);
        self.jac_u(hub.t, q, u, du);
    }
}

impl ExactSolution for Kepler {
    fn exact(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        let e = ECCENTRICITY;
        let big_e = Self::eccentric_anomaly(t);
        let (s, c) = big_e.sin_cos();
        let b = (1.0 - e * e).sqrt();
        let rate = 1.0 / (1.0 - e * c);
        q[0] = c - e;
        q[1] = b * s;
        u[0] = -s * rate;
        u[1] = b * c * rate;
    }
}
