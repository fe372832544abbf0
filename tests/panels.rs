//! Several panels and tip masses (docs/physics.md §10b), each against evidence the
//! derivation did not produce: the `[plate]` form's own equations (a panel written as
//! `[[panel]]` must give them bit for bit), the symmetry of two identical wings (their
//! modes split into one wing's hub-held modes and one wing's modes on half the hub; a
//! mirrored motion never turns the hub), the conservation laws of the full order, the exact
//! frequency equation of a cantilever with a tip mass, and the rotating-beam series with a
//! tip mass.
//!
//! The models are derived here from TOML text and evaluated by the interpreter (the
//! generated code of the two scenes in models/ is checked against the interpreter by
//! tests/generated_vs_interpreted.rs).

use kanegen_cli::interpreted::Interpreted;
use kanegen_cli::simulate::{SimOptions, run_scene};
use kanegen_codegen::model::parse_model;
use kanegen_runtime::analysis::beam::{self, Plane};
use kanegen_runtime::analysis::frequencies::spectrum;
use kanegen_runtime::{HubState, Model};

mod common;
use common::Lcg;

fn interpreted(label: &str, text: &str) -> Interpreted {
    let spec = parse_model(label, text).unwrap_or_else(|e| panic!("{label}: {e:#?}\n{text}"));
    Interpreted::derive(&spec, label, text)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A model file's text written with one `[[panel]]` (named `p`) instead of `[plate]`,
/// `[modes]` and `[initial]`'s deformation keys.
fn as_panel_table(text: &str) -> String {
    let mut doc: toml::Table = text.parse().unwrap();
    let mut panel = doc.remove("plate").unwrap().as_table().unwrap().clone();
    panel.insert("name".into(), "p".into());
    panel.insert("modes".into(), doc.remove("modes").unwrap());
    if let Some(toml::Value::Table(init)) = doc.get_mut("initial") {
        let deformation: toml::Table = init
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "omega" | "theta"))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        init.retain(|k, _| k == "omega" || k == "theta");
        panel.insert("initial".into(), deformation.into());
    }
    doc.insert("panel".into(), toml::Value::Array(vec![panel.into()]));
    toml::to_string(&doc).unwrap()
}

/// A random deformation state of `n` coordinates (θ, ω first for a free hub).
fn random_state(rng: &mut Lcg, n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|_| rng.signed(0.01, 0.2)).collect();
    let u = (0..n).map(|_| rng.signed(0.05, 1.0)).collect();
    (q, u)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn one_panel_table_gives_the_plate_forms_equations_bit_for_bit() {
    // Every order, both motions, damping and a tip-free panel: M, f, the Jacobians,
    // ∂(Mv)/∂q, the outputs, u̇ and the required torque, compared bit for bit.
    for name in [
        "seed_spinup_omega10",
        "seed_spinup_omega15_zero",
        "seed_free_full",
        "damped_free_full",
        "kane1987_beam",
    ] {
        let path = format!("{}/models/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let plate = interpreted(&format!("models/{name}.toml"), &text);
        let panel_text = as_panel_table(&text);
        let panel = interpreted("models/as_panel.toml", &panel_text);
        let n = plate.info().dof();
        assert_eq!(panel.info().dof(), n, "{name}");
        let renamed: Vec<String> = plate
            .info()
            .coordinates
            .iter()
            .map(|c| c.replacen("q_", "q_p_", 1))
            .collect();
        assert_eq!(panel.info().coordinates, renamed, "{name}");
        assert_eq!(plate.info().initial_q, panel.info().initial_q, "{name}");
        let mut rng = Lcg::new(7);
        for _ in 0..4 {
            let (q, u) = random_state(&mut rng, n);
            let hub = HubState {
                t: 0.5,
                omega: 3.5,
                omega_dot: 0.7,
                theta: 1.25,
            };
            let eval = |m: &Interpreted| {
                let (mut mm, mut f, mut dq, mut du) = (
                    vec![0.0; n * n],
                    vec![0.0; n],
                    vec![0.0; n * n],
                    vec![0.0; n * n],
                );
                m.evaluate_all(hub, &q, &u, &mut mm, &mut f, &mut dq, &mut du);
                let mut mv = vec![0.0; n * n];
                m.mass_v_dq(hub, &q, &u, &mut mv);
                let o = m.outputs(hub, &q, &u);
                let mut acc = vec![0.0; n];
                kanegen_runtime::acceleration(m, hub, &q, &u, &mut acc);
                let tau = m
                    .capabilities()
                    .required_torque
                    .map(|r| r.required_torque(hub, &q, &u, &u));
                (
                    [
                        bits(&mm),
                        bits(&f),
                        bits(&dq),
                        bits(&du),
                        bits(&mv),
                        bits(&acc),
                    ],
                    [o.tip, o.energy, o.momentum].map(f64::to_bits),
                    tau.map(f64::to_bits),
                )
            };
            assert_eq!(eval(&plate), eval(&panel), "{name}");
        }
    }
}

/// One wing's `[[panel]]` table: 5 m x 2 m, 10 mm, 5 kg/m², a 5 kg tip mass.
fn wing(name: &str, mount: f64, initial: &str) -> String {
    format!(
        "[[panel]]\nname = \"{name}\"\nmount_angle = {mount:?}\nlength = 5.0\nwidth = 2.0\n\
         thickness = 0.01\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.3\nareal_density = 5.0\n\
         [panel.modes]\ntransverse = [3, 2]\nstretch_x = [1, 1]\n\
         [panel.tip_mass]\nmass = 5.0\n[panel.initial]\n{initial}\n"
    )
}

fn free_hub(order: &str, inertia: f64, panels: &[String]) -> String {
    format!(
        "name = \"wings\"\norder = \"{order}\"\n[hub]\nmotion = \"free\"\ninertia = {inertia:?}\n\
         radius = 1.0\n{}",
        panels.concat()
    )
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

#[test]
fn two_identical_wings_have_one_wings_hub_held_modes_twice_and_its_modes_on_half_the_hub() {
    let j = 500.0;
    let two = interpreted(
        "two.toml",
        &free_hub(
            "first",
            j,
            &[
                wing("left", 0.0, ""),
                wing("right", std::f64::consts::PI, ""),
            ],
        ),
    );
    let one = interpreted("one.toml", &free_hub("first", j, &[wing("w", 0.0, "")]));
    let half = interpreted(
        "half.toml",
        &free_hub("first", 0.5 * j, &[wing("w", 0.0, "")]),
    );
    for omega in [0.0, 0.3] {
        let s2 = spectrum(&two, omega).unwrap();
        let s1 = spectrum(&one, omega).unwrap();
        let sh = spectrum(&half, omega).unwrap();
        let held2 = sorted(s2.modes.iter().map(|m| m.frequency_hz).collect());
        let held1 = sorted(
            s1.modes
                .iter()
                .flat_map(|m| [m.frequency_hz, m.frequency_hz])
                .collect(),
        );
        let free2 = sorted(
            s2.free_hub
                .unwrap()
                .unconstrained
                .iter()
                .map(|m| m.frequency_hz)
                .collect(),
        );
        let union = sorted(
            s1.modes
                .iter()
                .chain(&sh.free_hub.unwrap().unconstrained)
                .map(|m| m.frequency_hz)
                .collect(),
        );
        for (what, a, b) in [
            ("hub-held", &held2, &held1),
            ("unconstrained", &free2, &union),
        ] {
            assert_eq!(a.len(), b.len(), "Ω = {omega}: {what}");
            for (x, y) in a.iter().zip(b) {
                // The stiff stretch modes (566 Hz against 0.68 Hz) are solved to 1e-8 by
                // the 15-coordinate quadratic eigenproblem (1.2e-9 measured at Ω = 0.3).
                let bound = if *y > 100.0 { 1e-8 } else { 1e-9 };
                assert!(
                    rel(*x, *y) <= bound,
                    "Ω = {omega}, {what}: {x} vs {y}\n{a:?}\n{b:?}"
                );
            }
        }
        // The coupled wing modes are stiffer than the held ones (the hub joins in).
        assert!(
            free2[1] > held2[1] * 1.2,
            "Ω = {omega}: {free2:?} vs {held2:?}"
        );
    }
}

/// The largest |θ| of a free-hub run of `text` over `t_end` (interpreted: the full order
/// is run briefly).
fn max_theta(text: &str, t_end: f64) -> f64 {
    let model = interpreted("run.toml", text);
    let opts = SimOptions {
        t_end: Some(t_end),
        integrator: Some("radau5".into()),
        rtol: Some(1e-8),
        atol: Some(1e-10),
        dt_out: Some(0.01),
        ..SimOptions::default()
    };
    let run = run_scene(&model, &opts).unwrap();
    let theta = run.table.column("theta").unwrap();
    assert!(run.table.column("tip_left").is_some() && run.table.column("tip_right").is_some());
    theta.iter().fold(0.0f64, |m, t| m.max(t.abs()))
}

#[test]
fn mirrored_wings_never_turn_the_hub_and_equal_ones_do() {
    // Mirrored about the plane through the spin axis normal to the wings: in each wing's
    // own frame the transverse coordinates are opposite and the stretch ones equal (the
    // reflection turns e3 of the wing at π into −e3 of the one at 0, and keeps e1, e2).
    let left = "transverse = [0.02, 0.0, 0.005, 0.0, -0.003, 0.0]\nstretch_x = [1e-5]";
    let mirrored = "transverse = [-0.02, 0.0, -0.005, 0.0, 0.003, 0.0]\nstretch_x = [1e-5]";
    for (order, t_end) in [("first", 1.5), ("full", 0.3)] {
        let pi = std::f64::consts::PI;
        let m = max_theta(
            &free_hub(
                order,
                500.0,
                &[wing("left", 0.0, left), wing("right", pi, mirrored)],
            ),
            t_end,
        );
        let same = max_theta(
            &free_hub(
                order,
                500.0,
                &[wing("left", 0.0, left), wing("right", pi, left)],
            ),
            t_end,
        );
        assert!(
            same > 1e-4,
            "{order}: equal deflections turn the hub by {same}"
        );
        assert!(
            m <= 1e-14,
            "{order}: mirrored deflections turn the hub by {m}"
        );
    }
}

#[test]
fn full_order_wings_with_tip_masses_conserve_energy_and_momentum() {
    // dE/dt = τω = 0 and dH/dt = τ = 0 along u̇ of the interpreted equations, with E and H
    // differentiated exactly on the derivation's graph (as tests/conservation.rs does for
    // one plate), at random states of two unequal wings with tip masses.
    let text = free_hub(
        "full",
        300.0,
        &[
            wing("left", 0.0, ""),
            wing("right", 2.0, "").replace("mass = 5.0", "mass = 12.0\nposition = [3.5, 0.4]"),
        ],
    );
    let spec = parse_model("cons.toml", &text).unwrap();
    let model = Interpreted::derive(&spec, "cons.toml", &text);
    let mut eom = kanegen_codegen::internal::kane::derive(&spec, Default::default());
    let n = eom.dof;
    let (e, h) = (eom.energy, eom.momentum);
    let (qs, us) = (eom.q.clone(), eom.u.clone());
    let grads: Vec<Vec<_>> = [e, h]
        .iter()
        .flat_map(|&x| {
            let g = &mut eom.graph;
            [
                qs.iter().map(|&s| g.diff(x, s)).collect::<Vec<_>>(),
                us.iter().map(|&s| g.diff(x, s)).collect(),
            ]
        })
        .collect();
    let mut rng = Lcg::new(3);
    for k in 0..10 {
        let (mut q, mut u) = random_state(&mut rng, n);
        q[0] = rng.range(-3.0, 3.0);
        u[0] = rng.signed(0.5, 2.0);
        let hub = HubState::spinning(u[0]);
        let mut ud = vec![0.0; n];
        kanegen_runtime::acceleration(&model, hub, &q, &u, &mut ud);
        let mut vals = vec![f64::NAN; eom.graph.symbol_count()];
        for i in 0..n {
            vals[eom.q[i] as usize] = q[i];
            vals[eom.u[i] as usize] = u[i];
        }
        for (which, pair) in ["energy", "momentum"].iter().zip(grads.chunks(2)) {
            let dq = eom.graph.eval(&pair[0], &vals);
            let du = eom.graph.eval(&pair[1], &vals);
            let terms: Vec<f64> = (0..n).flat_map(|i| [dq[i] * u[i], du[i] * ud[i]]).collect();
            let rate: f64 = terms.iter().sum();
            let scale: f64 = terms.iter().map(|t| t.abs()).sum();
            assert!(scale > 0.0);
            assert!(
                rate.abs() <= 1e-10 * scale,
                "state {k}: d{which}/dt = {rate:e} of {scale:e}"
            );
        }
    }
}

/// A beam-like panel (ν = 0, one width function) of 8 clamped-free modes with a tip mass
/// `ratio` times the panel's, on a prescribed hub of radius 0, first order.
fn beam_with_tip_mass(ratio: f64, count: u32) -> (Interpreted, f64) {
    let (a, b, h, e, rho) = (1.0, 0.05, 0.0025, 7.0e10, 7.5);
    let text = format!(
        "name = \"tipped\"\norder = \"first\"\n[hub]\nmotion = \"spin_up\"\nsteady_rate = 1.0\n\
         ramp_time = 1.0\n[[panel]]\nname = \"beam\"\nlength = {a:?}\nwidth = {b:?}\n\
         thickness = {h:?}\nyoungs_modulus = {e:?}\npoisson_ratio = 0.0\n\
         areal_density = {rho:?}\n[panel.modes]\ntransverse = [{count}, 1]\n\
         [panel.tip_mass]\nmass = {:?}\n",
        ratio * rho * a * b
    );
    let d = e * h * h * h / 12.0;
    // λ = ω t_s with t_s = √(ρ a⁴ / D) (m L⁴/EI of the beam: m = ρ b, EI = D b).
    (
        interpreted("tipped.toml", &text),
        (rho * a.powi(4) / d).sqrt(),
    )
}

#[test]
fn tip_mass_frequencies_match_the_euler_bernoulli_frequency_equation() {
    for ratio in [0.1, 1.0, 5.0] {
        // The two references agree: the exact equation and the series at γ = 0.
        let exact = kanegen_testkit::beam_exact::tip_mass_roots(ratio, 3);
        let series = beam::rotating_cantilever_with_tip_mass(0.0, Plane::InPlane, ratio, 3);
        for (x, s) in exact.iter().zip(&series) {
            // The series' λ is ω √(m L⁴/EI), the equation's its square root.
            assert!(
                rel(*s, x * x) <= 1e-9,
                "μ = {ratio}: series {s} vs exact {x}²"
            );
        }
        // Rayleigh–Ritz on the clamped-free functions converges from above, and slowly:
        // their shear vanishes at the tip, the mass's does not (μ = 1: 1.0e-4, 1.2e-3,
        // 4.6e-3 with 4 modes; 1.3e-5, 1.6e-4, 5.8e-4 with 8, the most a [[panel]] takes).
        let errors = |count: u32| -> Vec<f64> {
            let (model, ts) = beam_with_tip_mass(ratio, count);
            let modes = spectrum(&model, 0.0).unwrap().modes;
            exact
                .iter()
                .enumerate()
                .map(|(k, x)| {
                    let l = (2.0 * std::f64::consts::PI * modes[k].frequency_hz * ts).sqrt();
                    assert!(
                        l >= x * (1.0 - 1e-9),
                        "μ = {ratio}, mode {}: {l} below {x}",
                        k + 1
                    );
                    rel(l, *x)
                })
                .collect()
        };
        let (e4, e8) = (errors(4), errors(8));
        for k in 0..3 {
            assert!(
                e8[k] <= 0.25 * e4[k] && e8[k] <= [5e-5, 5e-4, 2e-3][k],
                "μ = {ratio}, mode {}: errors {e4:?} (4 modes), {e8:?} (8 modes)",
                k + 1
            );
        }
    }
}

#[test]
fn spinning_tip_mass_stiffens_as_the_rotating_beam_series_says() {
    for ratio in [0.5, 2.0] {
        let (model, ts) = beam_with_tip_mass(ratio, 8);
        for gamma in [2.0, 5.0] {
            let series = beam::rotating_cantilever_with_tip_mass(gamma, Plane::InPlane, ratio, 3);
            let modes = spectrum(&model, gamma / ts).unwrap().modes;
            for (k, s) in series.iter().enumerate() {
                let l = 2.0 * std::f64::consts::PI * modes[k].frequency_hz * ts;
                // From above, within the bounds of the non-rotating case (the relative error
                // of a softened in-plane mode 1 grows as its λ falls: 2.6e-4 at μ = 2, γ = 5).
                assert!(
                    l >= s * (1.0 - 1e-9) && rel(l, *s) <= [5e-4, 5e-4, 2e-3][k],
                    "μ = {ratio}, γ = {gamma}, mode {}: {l} vs series {s}",
                    k + 1
                );
            }
            // The stiffening is there: above the non-rotating value of the same mode.
            let rest = beam::rotating_cantilever_with_tip_mass(0.0, Plane::InPlane, ratio, 1);
            let flap = beam::rotating_cantilever_with_tip_mass(gamma, Plane::Flapwise, ratio, 1);
            assert!(flap[0] > rest[0], "μ = {ratio}, γ = {gamma}");
        }
    }
}

#[test]
fn global_damping_gives_every_panel_mode_its_rayleigh_ratio() {
    // [damping] acts on every panel's rows (C = α M0 + β K over all deformation
    // coordinates, docs/physics.md §11): with the hub held at Ω = 0 the damping is
    // classical, so each mode's eigenvalues are −ζω ± iω√(1 − ζ²) with
    // ζ = α/(2ω) + βω/2 and ω the undamped frequency.
    let (alpha, beta) = (0.05, 2e-4);
    let panels = [
        wing("left", 0.0, ""),
        wing("right", 2.5, "").replace("length = 5.0", "length = 4.0"),
    ];
    let undamped = interpreted("u.toml", &free_hub("first", 500.0, &panels));
    let damped_text = format!(
        "{}[damping]\nmass_proportional = {alpha:?}\nstiffness_proportional = {beta:?}\n",
        free_hub("first", 500.0, &panels)
    );
    let damped = interpreted("d.toml", &damped_text);
    let compared = assert_rayleigh_ratios(&undamped, &damped, |_| (0, alpha, beta));
    assert!(compared[0] >= 12, "{compared:?} modes compared");
}

/// Every underdamped mode of `damped` at Ω = 0 against the same mode of `undamped`: decay
/// rate ζω and damped frequency ω√(1 − ζ²), ζ = α/(2ω) + βω/2 with `(group, α, β) =
/// damping(undamped frequency in Hz)`, to 1e-8. Returns the number of modes compared per
/// group (0 or 1).
fn assert_rayleigh_ratios(
    undamped: &Interpreted,
    damped: &Interpreted,
    damping: impl Fn(f64) -> (usize, f64, f64),
) -> [usize; 2] {
    let (m0, m1) = (
        spectrum(undamped, 0.0).unwrap().modes,
        spectrum(damped, 0.0).unwrap().modes,
    );
    assert_eq!(m0.len(), m1.len());
    let mut compared = [0, 0];
    for (a, b) in m0.iter().zip(&m1) {
        let (group, alpha, beta) = damping(a.frequency_hz);
        let w = 2.0 * std::f64::consts::PI * a.frequency_hz;
        let zeta = alpha / (2.0 * w) + beta * w / 2.0;
        if zeta >= 1.0 {
            continue; // overdamped stretch modes: no frequency to compare
        }
        let wd = 2.0 * std::f64::consts::PI * b.frequency_hz;
        assert!(
            rel(-b.growth_rate, zeta * w) <= 1e-8,
            "group {group}, mode at {} Hz: σ {} vs ζω {}",
            a.frequency_hz,
            -b.growth_rate,
            zeta * w
        );
        assert!(
            rel(wd, w * (1.0 - zeta * zeta).sqrt()) <= 1e-8,
            "ω_d {wd} vs {w}"
        );
        compared[group] += 1;
    }
    compared
}

#[test]
fn each_panels_damping_gives_its_own_modes_their_rayleigh_ratio() {
    // A wing damped by [damping] and a shorter one by its own [panel.damping]
    // (docs/physics.md §10b): with the hub held at Ω = 0 the panels decouple, M0 and K are
    // block diagonal, and each mode takes the Rayleigh ratio ζ = α/(2ω) + βω/2 of its own
    // panel. A mode is the right wing's when its undamped frequency is one of the right
    // wing alone (the wings' lengths differ, so no frequency is shared).
    let (global, own) = ((0.05, 2e-4), (0.3, 5e-5));
    let right = wing("right", 2.5, "").replace("length = 5.0", "length = 4.0");
    let right_damped = right.replace(
        "[panel.initial]",
        &format!(
            "[panel.damping]\nmass_proportional = {:?}\nstiffness_proportional = {:?}\n\
             [panel.initial]",
            own.0, own.1
        ),
    );
    assert_ne!(right, right_damped);
    let panels = [wing("left", 0.0, ""), right_damped];
    let text = format!(
        "{}[damping]\nmass_proportional = {:?}\nstiffness_proportional = {:?}\n",
        free_hub("first", 500.0, &panels),
        global.0,
        global.1
    );
    let damped = interpreted("d.toml", &text);
    let undamped = interpreted(
        "u.toml",
        &free_hub("first", 500.0, &[wing("left", 0.0, ""), right.clone()]),
    );
    let right_alone = interpreted("r.toml", &free_hub("first", 500.0, &[right]));
    let right_hz: Vec<f64> = spectrum(&right_alone, 0.0)
        .unwrap()
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .collect();
    // Group 1: the right wing's modes (with its own damping), 0: the left wing's.
    let compared = assert_rayleigh_ratios(&undamped, &damped, |hz| {
        if right_hz.iter().any(|&f| rel(hz, f) <= 1e-9) {
            (1, own.0, own.1)
        } else {
            (0, global.0, global.1)
        }
    });
    assert!(
        compared[0] >= 5 && compared[1] >= 5,
        "{compared:?} modes compared"
    );
}
