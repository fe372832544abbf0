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
