//! The CSV row quantities of a run beyond the state — [`crate::outputs_and_torque`] — at
//! [`LANES`] states in one pass where the model has lane programs ([`crate::RowLanes`]),
//! else state by state: bit for bit the same numbers either way.

use crate::lanes::{LANES, Lanes};
use crate::model::{HubState, Model, Outputs};

/// The CSV row quantities ([`crate::outputs_and_torque`]) of [`LANES`] states at times
/// `t` (lane l of `q[k]` and `u[k]` is state l's entry k): through the model's
/// [`RowLanes`](crate::RowLanes) when it has them, else state by state. Bit for bit the
/// one-state results either way.
pub fn rows_at<M: Model + ?Sized>(
    model: &M,
    t: [f64; LANES],
    q: &[Lanes],
    u: &[Lanes],
    out: &mut [(Outputs, f64); LANES],
) {
    let info = model.info();
    let hub = t.map(|t| info.hub_at(t));
    if let Some(rows) = model.capabilities().row_lanes {
        rows.rows(&hub, q, u, out);
        return;
    }
    crate::model::with_scratch(q.len() + u.len(), |both| {
        let (ql, ul) = both.split_at_mut(q.len());
        for (l, o) in out.iter_mut().enumerate() {
            ql.iter_mut().zip(q).for_each(|(x, v)| *x = v.0[l]);
            ul.iter_mut().zip(u).for_each(|(x, v)| *x = v.0[l]);
            *o = crate::model::outputs_and_torque_at(model, hub[l], ql, ul);
        }
    });
}

/// The hub rates and accelerations of [`LANES`] hub states, packed.
#[inline]
pub fn spin(hub: &[HubState; LANES]) -> (Lanes, Lanes) {
    (Lanes(hub.map(|h| h.omega)), Lanes(hub.map(|h| h.omega_dot)))
}

/// [`RowLanes::rows`](crate::RowLanes) of a prescribed model from its lane programs (what
/// generated models call): u̇ (`acceleration` returns the lanes where it is valid), the
/// outputs (tip, energy, momentum) and the required torque at that u̇, one pass of each
/// program at the lanes' (ω, ω̇). A lane where u̇ could not be computed so (M not positive
/// definite) is computed by [`crate::outputs_and_torque_at`], as one state.
#[allow(clippy::too_many_arguments)]
pub fn prescribed<const N: usize, M, A, O, T>(
    model: &M,
    hub: &[HubState; LANES],
    q: &[Lanes],
    u: &[Lanes],
    out: &mut [(Outputs, f64); LANES],
    acceleration: A,
    outputs: O,
    torque: T,
) where
    M: Model + ?Sized,
    A: FnOnce((Lanes, Lanes), &[Lanes], &[Lanes], &mut [Lanes; N]) -> [bool; LANES],
    O: FnOnce((Lanes, Lanes), &[Lanes], &[Lanes]) -> [Lanes; 3],
    T: FnOnce((Lanes, Lanes), &[Lanes], &[Lanes], &[Lanes]) -> Lanes,
{
    let spin = spin(hub);
    let mut u_dot = [Lanes::ZERO; N];
    let ok = acceleration(spin, q, u, &mut u_dot);
    let [tip, energy, momentum] = outputs(spin, q, u);
    let torque = torque(spin, q, u, &u_dot);
    for l in 0..LANES {
        out[l] = if ok[l] {
            (
                Outputs {
                    omega: hub[l].omega,
                    theta: hub[l].theta,
                    tip: tip.0[l],
                    energy: energy.0[l],
                    momentum: momentum.0[l],
                },
                torque.0[l],
            )
        } else {
            let ql: Vec<f64> = q.iter().map(|x| x.0[l]).collect();
            let ul: Vec<f64> = u.iter().map(|x| x.0[l]).collect();
            crate::model::outputs_and_torque_at(model, hub[l], &ql, &ul)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_whose_acceleration_failed_are_computed_one_by_one() {
        let model = crate::problems::HarmonicOscillator::new(1.5);
        let t = [0.0, 0.5, 1.0, 1.5];
        let hub = t.map(|t| HubState {
            t,
            omega: t,
            omega_dot: 2.0 * t,
            theta: 3.0 * t,
        });
        let q = [Lanes([0.1, 0.2, 0.3, 0.4])];
        let u = [Lanes([-1.0, -2.0, -3.0, -4.0])];
        let mut out = [(Outputs::default(), 0.0); LANES];
        prescribed::<1, _, _, _, _>(
            &model,
            &hub,
            &q,
            &u,
            &mut out,
            |_, _, _, u_dot| {
                u_dot[0] = Lanes([7.0; LANES]);
                [true, false, true, false]
            },
            |spin, _, _| [spin.0, spin.1, Lanes::splat(5.0)],
            |_, _, _, u_dot| u_dot[0] + 1.0,
        );
        for l in [0, 2] {
            let (o, torque) = out[l];
            assert_eq!((o.omega, o.theta), (t[l], 3.0 * t[l]));
            assert_eq!((o.tip, o.energy, o.momentum), (t[l], 2.0 * t[l], 5.0));
            assert_eq!(torque, 8.0, "the torque sees the lanes' u̇");
        }
        for l in [1, 3] {
            let want =
                crate::model::outputs_and_torque_at(&model, hub[l], &[q[0].0[l]], &[u[0].0[l]]);
            let (o, torque) = out[l];
            assert_eq!(o, want.0, "lane {l} from the one-state path");
            assert!(torque.to_bits() == want.1.to_bits() || (torque.is_nan() && want.1.is_nan()));
        }
    }
}
