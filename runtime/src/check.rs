//! Finite-difference checks of a model's Jacobians: for tests of generated models and of
//! hand-written problems alike.

use crate::Model;

/// Largest relative discrepancy between each analytic Jacobian and central differences:
/// max |J − J_fd| / max(max |J_fd|, 1), entries taken over the whole matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JacobianCheck {
    /// ∂f/∂q.
    pub forcing_dq: f64,
    /// ∂f/∂u.
    pub forcing_du: f64,
    /// ∂(M v)/∂q.
    pub mass_v_dq: f64,
}

impl JacobianCheck {
    /// The worst of the three.
    pub fn max(&self) -> f64 {
        self.forcing_dq.max(self.forcing_du).max(self.mass_v_dq)
    }
}

/// Compare ∂f/∂q, ∂f/∂u ([`Model::evaluate_all`]) and `mass_v_dq` (with vector `v`) at (t, q, u) with
/// central differences of `forcing` and `mass` (step 1e-6 (1 + |x_j|), error ~1e-9 relative).
///
/// # Panics
/// If `q`, `u` or `v` do not have length `model.info().dof()`.
pub fn check_jacobians(
    model: &dyn Model,
    t: f64,
    q: &[f64],
    u: &[f64],
    v: &[f64],
) -> JacobianCheck {
    let n = model.info().dof();
    let hub = model.info().hub_at(t);
    assert!(
        q.len() == n && u.len() == n && v.len() == n,
        "check_jacobians: wrong lengths"
    );
    let mut analytic = vec![0.0; n * n];
    let mut numeric = vec![0.0; n * n];
    let mut plus = vec![0.0; n];
    let mut minus = vec![0.0; n];
    let mut m = vec![0.0; n * n];
    let mass_times_v = |q: &[f64], m: &mut [f64], out: &mut [f64]| {
        model.mass(hub, q, m);
        for (r, o) in out.iter_mut().enumerate() {
            *o = (0..n).map(|c| m[r + c * n] * v[c]).sum();
        }
    };
    let compare = |analytic: &[f64], numeric: &[f64]| {
        let scale = numeric.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        analytic
            .iter()
            .zip(numeric)
            .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()))
            / scale
    };
    // Column j of the derivative of `g` with respect to x_j.
    let mut differentiate = |x: &[f64], g: &mut dyn FnMut(&[f64], &mut [f64]), out: &mut [f64]| {
        let mut xp = x.to_vec();
        for j in 0..n {
            let h = 1e-6 * (1.0 + x[j].abs());
            xp[j] = x[j] + h;
            g(&xp, &mut plus);
            xp[j] = x[j] - h;
            g(&xp, &mut minus);
            xp[j] = x[j];
            for r in 0..n {
                out[r + j * n] = (plus[r] - minus[r]) / (2.0 * h);
            }
        }
    };

    crate::forcing_dq(model, hub, q, u, &mut analytic);
    differentiate(q, &mut |x, f| model.forcing(hub, x, u, f), &mut numeric);
    let forcing_dq = compare(&analytic, &numeric);

    crate::forcing_du(model, hub, q, u, &mut analytic);
    differentiate(u, &mut |x, f| model.forcing(hub, q, x, f), &mut numeric);
    let forcing_du = compare(&analytic, &numeric);

    model.mass_v_dq(hub, q, v, &mut analytic);
    differentiate(q, &mut |x, out| mass_times_v(x, &mut m, out), &mut numeric);
    let mass_v_dq = compare(&analytic, &numeric);

    JacobianCheck {
        forcing_dq,
        forcing_du,
        mass_v_dq,
    }
}
