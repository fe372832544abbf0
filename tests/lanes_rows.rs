//! `Model::outputs_and_torque_lanes` evaluates the CSV row quantities at four states in one
//! pass of each generated program. Every compiled model, at states spread over its run and
//! over a range of amplitudes: each lane must hold bit for bit what the one-state
//! `outputs_and_torque` gives (the generated lane programs where a model has them, the
//! provided state-by-state method elsewhere).

use kanegen_runtime::model::outputs_and_torque;
use kanegen_runtime::{LANES, Lanes};

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[test]
fn lane_rows_are_the_one_state_rows_bit_for_bit() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rand = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut with_lane_programs = 0;
    for model in kanegen::all() {
        let info = model.info();
        let n = info.dof();
        let t_end = info.simulation.t_end;
        for (round, scale) in [1e-4, 1e-2, 0.3].into_iter().enumerate() {
            let t: [f64; LANES] = std::array::from_fn(|l| t_end * (l + 4 * round) as f64 / 12.0);
            let states: Vec<(Vec<f64>, Vec<f64>)> = (0..LANES)
                .map(|_| {
                    let q = (0..n).map(|_| scale * rand()).collect();
                    let u = (0..n).map(|_| scale * rand()).collect();
                    (q, u)
                })
                .collect();
            let pack = |which: usize| -> Vec<Lanes> {
                (0..n)
                    .map(|k| {
                        Lanes(std::array::from_fn(|l| {
                            if which == 0 {
                                states[l].0[k]
                            } else {
                                states[l].1[k]
                            }
                        }))
                    })
                    .collect()
            };
            let mut out = [(Default::default(), 0.0); LANES];
            kanegen_runtime::rows::rows_at(model, t, &pack(0), &pack(1), &mut out);
            for l in 0..LANES {
                let (o, torque) = outputs_and_torque(*model, t[l], &states[l].0, &states[l].1);
                let (lo, lt) = out[l];
                let pairs = [
                    ("omega", lo.omega, o.omega),
                    ("theta", lo.theta, o.theta),
                    ("tip", lo.tip, o.tip),
                    ("energy", lo.energy, o.energy),
                    ("momentum", lo.momentum, o.momentum),
                    ("torque", lt, torque),
                ];
                for (what, got, want) in pairs {
                    assert!(
                        same(got, want),
                        "{}: {what} at t = {} (scale {scale}, lane {l}): lanes {got:e}, one state {want:e}",
                        info.name,
                        t[l]
                    );
                }
            }
        }
        if info.motion != kanegen_runtime::Motion::Free {
            with_lane_programs += 1;
        }
    }
    // The prescribed scenes are there: the generated lane programs were exercised.
    assert!(
        with_lane_programs >= 5,
        "{with_lane_programs} prescribed models"
    );
}

/// radau9's stages 1–4 go through a model's `StageLanes` (M and f at four states in one
/// pass, `integrate::FirstOrder::eval_lanes`): each lane must be bit for bit the one-state
/// `mass` and `forcing` at that lane's hub state — every compiled model that has the
/// capability, at three amplitudes.
#[test]
fn stage_lanes_are_the_one_state_mass_and_forcing_bit_for_bit() {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut rand = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut with_stage_lanes = 0;
    for model in kanegen::all() {
        let info = model.info();
        let Some(stages) = model.capabilities().stage_lanes else {
            continue;
        };
        with_stage_lanes += 1;
        let n = info.dof();
        let t_end = info.simulation.t_end;
        for (round, scale) in [1e-4, 1e-2, 0.3].into_iter().enumerate() {
            let hub: [kanegen_runtime::HubState; LANES] =
                std::array::from_fn(|l| info.hub_at(t_end * (l + 4 * round) as f64 / 12.0));
            let states: Vec<(Vec<f64>, Vec<f64>)> = (0..LANES)
                .map(|_| {
                    let q = (0..n).map(|_| scale * rand()).collect();
                    let u = (0..n).map(|_| scale * rand()).collect();
                    (q, u)
                })
                .collect();
            let pack = |which: usize| -> Vec<Lanes> {
                (0..n)
                    .map(|k| {
                        Lanes(std::array::from_fn(|l| {
                            if which == 0 {
                                states[l].0[k]
                            } else {
                                states[l].1[k]
                            }
                        }))
                    })
                    .collect()
            };
            let (q, u) = (pack(0), pack(1));
            let mut m = vec![Lanes::ZERO; n * n];
            let mut f = vec![Lanes::ZERO; n];
            stages.mass(&hub, &q, &mut m);
            stages.forcing(&hub, &q, &u, &mut f);
            for l in 0..LANES {
                let (mut m1, mut f1) = (vec![0.0; n * n], vec![0.0; n]);
                model.mass(hub[l], &states[l].0, &mut m1);
                model.forcing(hub[l], &states[l].0, &states[l].1, &mut f1);
                for (k, want) in m1.iter().enumerate() {
                    let got = m[k].0[l];
                    assert!(
                        same(got, *want),
                        "{}: M[{k}] at t = {} (scale {scale}, lane {l}): lanes {got:e}, one state {want:e}",
                        info.name,
                        hub[l].t
                    );
                }
                for (k, want) in f1.iter().enumerate() {
                    let got = f[k].0[l];
                    assert!(
                        same(got, *want),
                        "{}: f[{k}] at t = {} (scale {scale}, lane {l}): lanes {got:e}, one state {want:e}",
                        info.name,
                        hub[l].t
                    );
                }
            }
        }
    }
    // The full-order prescribed scenes carry stage lanes (kane1987_beam among them).
    assert!(with_stage_lanes >= 1, "no compiled model has stage lanes");
}
