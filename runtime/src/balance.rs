//! The work–energy and momentum balances of a run: an accuracy figure for every run,
//! driven, damped or free (docs/physics.md §10, "The balances a run reports").
//!
//! Along an exact solution of the full-order equations
//!
//! - E(t) − E0 = ∫ τ ω dt − ∫ q̇ᵀ C q̇ dt (work of the hub torque minus structural dissipation),
//! - H(t) − H0 = ∫ τ dt,
//!
//! where τ is the applied torque of a free hub (0 without one) or the torque a prescribed
//! hub needs to follow its law (τ_req), and C = α M0 + β K the damping matrix of the
//! `[damping]` table. [`Balance`] accumulates the two integrals over every accepted step of
//! the integrator (not only the written rows) and reports the residuals
//!
//! - r_E = E − E0 − ∫ τ ω dt + ∫ q̇ᵀ C q̇ dt, relative to S_E = max(max |E|, ∫ |τ ω| dt, ∫ q̇ᵀ C q̇ dt),
//! - r_H = H − H0 − ∫ τ dt, relative to S_H = max(max |H|, ∫ |τ| dt),
//!
//! scales that are zero only for a run that never moves. Each step's integrals are
//! quadrature rules whose nodes include the step's ends: the value at the end of a step is
//! computed with the outputs, which the balance needs there anyway, and it is the start
//! value of the next step (evaluated again, from the dense output, only when the next step
//! is taken on another smooth piece of a torque law, so the one-sided torque of the piece
//! a step was taken on is used at all its nodes, never the value across a corner).
//!
//! - For the second-order structural methods (Wilson-θ, Newmark, HHT-α, generalized-α),
//!   no evaluation inside the step: the integral over [tₖ, tₖ₊₁] is that of the quadratic
//!   through the values at tₖ₋₁, tₖ and tₖ₊₁ (for equal steps h (5 gₖ₊₁ + 8 gₖ − gₖ₋₁)/12,
//!   the two-step Adams–Moulton rule), with Simpson (one evaluation at the middle) on the
//!   first step of a run or of a piece. Its error is −h⁴ g‴/24 per step, O(h³) over a run,
//!   an order below the methods' O(h²) error, which `tests/balance.rs` checks: halving
//!   Wilson-θ's step divides the residual by about 4, as the method's error, not by 8.
//!   (Their dense output is a cubic Hermite, O(h⁴) off the solution inside a step, so a
//!   rule with nodes inside the step would not measure the solution much better.)
//! - For the other methods, Gauss–Lobatto rules: 4 points (nodes 0, ½ ∓ 1/(2√5), 1,
//!   weights 1/12, 5/12, 5/12, 1/12; exact for degree 5, error O(h⁷) per step) for `rk4`,
//!   `dopri5`, `radau5` and `exact-linear`; 5 points (nodes 0, ½ ∓ √(3/7)/2, ½, 1; exact
//!   for degree 7, error O(h⁹)) for `dop853` and `radau9`, whose steps are long: two or
//!   three evaluations of the dense output inside the step. (The 3-point Gauss rule used
//!   for all before was, on radau9's steps, in error by about half the momentum residual
//!   it reported; `tests/balance.rs` holds every rule's integrals to a tenth of the
//!   reported residuals against 5-point Gauss–Legendre.) `exact-linear`'s exact steps
//!   span the rest of the run: there the rule is bisected until the halves agree with the
//!   whole to 1e-11 of the run's scales (at most 2¹⁴ pieces a step; 0.24 s for `kanegen
//!   simulate seed_spinup_omega10 --integrator exact-linear` instead of 0.006 s, whose
//!   residual, 6.9e-3 of the scale, was the quadrature's error over one 15 s step).
//!
//! The residual measures the integration (and, at zero and first order, the truncation of
//! the equations, since E and H are computed with the exact kinematics).
//!
//! C is read from the model itself: the deformation rows' damping force is the only part
//! of f linear in u at q = 0, u = 0 with the hub at rest (the gyroscopic terms are
//! proportional to the spin or to products of speeds), so C = −∂f/∂u there, restricted to
//! the deformation block; zero for a model without `[damping]`.
//!
//! Cost per accepted step: the step's end (the outputs, needed there anyway, the torque —
//! for a prescribed hub an acceleration solve and τ_req — and one n × n product), and for
//! the methods other than the structural ones the torque and the n × n product (not the
//! outputs: E and H are needed at the ends only) at two (three for `radau9` and `dop853`)
//! points of the dense output inside the step. (The 3-point Gauss rule used
//! before took three evaluations inside the step and the outputs at its end: an
//! every-step Wilson-θ run of `seed_spinup_omega10` spent more time in the balance than
//! in the integration; docs/performance.md, "Cost of the balance residuals in
//! `simulate`".)
//!
//! Where the evaluations run: [`Balance::step`] does everything on the integrating thread.
//! For the Gauss–Lobatto rules on one model ([`Balance::can_defer`]) the step splits in two:
//! [`Gatherer::gather`] reads the dense output at the rule's nodes on the integrating
//! thread (the only work there), and [`Balance::consume`] evaluates and sums them — the same
//! evaluations in the same order, so the same numbers bit for bit — wherever the caller
//! runs it. `kanegen simulate` runs it on its row thread, off the integration's path.

use crate::integrate::Integrator;
use crate::model::{forcing_du, outputs_and_torque_at, torque_and_rate_at};
use crate::{HubState, LANES, Lanes, Model, Motion, Outputs};

/// Running work–energy and momentum balances of one run (see the module documentation).
#[derive(Clone, Debug)]
pub struct Balance {
    n: usize,
    /// Symmetric part of the damping matrix (n × n, column-major; zero hub row and column).
    damping: Vec<f64>,
    e0: f64,
    h0: f64,
    /// ∫ τ ω dt.
    work: f64,
    /// ∫ |τ ω| dt.
    work_abs: f64,
    /// ∫ q̇ᵀ C q̇ dt.
    dissipated: f64,
    /// ∫ τ dt.
    impulse: f64,
    /// ∫ |τ| dt.
    impulse_abs: f64,
    max_e: f64,
    max_h: f64,
    last_r_e: f64,
    last_r_h: f64,
    max_r_e: f64,
    max_r_h: f64,
    t: f64,
    steps: u64,
    q: Vec<f64>,
    u: Vec<f64>,
    /// The end of the last step (the start of the next) and the end of the one before it.
    last: Option<Node>,
    before: Option<Node>,
}

/// What [`Balance::summary`] reports.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct BalanceSummary {
    /// r_E at the last step, J.
    pub energy_end: f64,
    /// max |r_E| over the steps, J.
    pub energy_max: f64,
    /// S_E, J.
    pub energy_scale: f64,
    /// r_H at the last step, kg m²/s.
    pub momentum_end: f64,
    /// max |r_H| over the steps, kg m²/s.
    pub momentum_max: f64,
    /// S_H, kg m²/s.
    pub momentum_scale: f64,
    /// ∫ τ ω dt, J.
    pub work: f64,
    /// ∫ q̇ᵀ C q̇ dt, J.
    pub dissipated: f64,
    /// ∫ τ dt, N m s.
    pub impulse: f64,
    /// Steps accumulated.
    pub steps: u64,
    /// Time reached, s.
    pub t: f64,
}

impl BalanceSummary {
    /// (end, max) of |r_E| / S_E (0 when the scale is 0: a run that never moves).
    pub fn energy_relative(&self) -> (f64, f64) {
        relative(self.energy_end, self.energy_max, self.energy_scale)
    }

    /// (end, max) of |r_H| / S_H.
    pub fn momentum_relative(&self) -> (f64, f64) {
        relative(self.momentum_end, self.momentum_max, self.momentum_scale)
    }
}

fn relative(end: f64, max: f64, scale: f64) -> (f64, f64) {
    if scale > 0.0 {
        (end / scale, max / scale)
    } else {
        (end, max)
    }
}

/// How a step's integrals are taken (see the module documentation).
#[derive(Clone, Copy)]
enum Rule {
    /// The quadratic through the ends of this step and the previous one (Simpson on the
    /// first step of a run or of a piece).
    Quadratic,
    /// Gauss–Lobatto: the weight of each end and the interior nodes with their weights,
    /// on [0, 1].
    Lobatto(f64, &'static [(f64, f64)]),
}

/// 4-point Gauss–Lobatto on [0, 1], exact for degree 5: interior nodes ½ ∓ 1/(2√5).
const LOBATTO4: Rule = Rule::Lobatto(
    1.0 / 12.0,
    &[
        (0.5 - 0.223_606_797_749_978_97, 5.0 / 12.0),
        (0.5 + 0.223_606_797_749_978_97, 5.0 / 12.0),
    ],
);

/// 5-point Gauss–Lobatto on [0, 1], exact for degree 7: interior nodes ½ ∓ √(3/7)/2, ½.
const LOBATTO5: Rule = Rule::Lobatto(
    1.0 / 20.0,
    &[
        (0.5 - 0.327_326_835_353_988_54, 49.0 / 180.0),
        (0.5, 16.0 / 45.0),
        (0.5 + 0.327_326_835_353_988_54, 49.0 / 180.0),
    ],
);

/// The rule for the method `name` (see the module documentation).
fn rule(name: &str) -> Rule {
    match name {
        "wilson-theta" | "newmark" | "hht" | "generalized-alpha" => Rule::Quadratic,
        "radau9" | "dop853" => LOBATTO5,
        _ => LOBATTO4,
    }
}

/// The integrand at a step end and the address of the model (or piece) it was evaluated
/// on. The driver makes a piece's model before it drops the previous one, so
/// consecutive pieces have distinct addresses.
#[derive(Clone, Copy, Debug)]
struct Node {
    key: usize,
    t: f64,
    value: Integrand,
}

/// (τ, τ ω, q̇ᵀ C q̇) at one node.
type Integrand = (f64, f64, f64);

/// Weighted sums of τ ω, |τ ω|, q̇ᵀ C q̇, τ, |τ|.
type Sums = [f64; 5];

fn accumulate(sums: &mut Sums, w: f64, (tau, power, dissipation): Integrand) {
    sums[0] += w * power;
    sums[1] += w * power.abs();
    sums[2] += w * dissipation;
    sums[3] += w * tau;
    sums[4] += w * tau.abs();
}

/// The damping matrix of `model`'s deformation rows, C = −∂f/∂u at q = 0, u = 0 with the
/// hub at rest, symmetrised (n × n column-major; the hub row and column of a free hub
/// zero). Zero for an undamped model.
pub fn damping_matrix(model: &dyn Model) -> Vec<f64> {
    let info = model.info();
    let n = info.dof();
    let rest = HubState {
        t: 0.0,
        omega: 0.0,
        omega_dot: 0.0,
        theta: 0.0,
    };
    let (q, u) = (vec![0.0; n], vec![0.0; n]);
    let mut du = vec![0.0; n * n];
    forcing_du(model, rest, &q, &u, &mut du);
    let skip = usize::from(info.motion == Motion::Free);
    let mut c = vec![0.0; n * n];
    for j in skip..n {
        for i in skip..n {
            c[i + j * n] = -0.5 * (du[i + j * n] + du[j + i * n]);
        }
    }
    c
}

impl Balance {
    /// Start at (t0, q0, u0) of `model` (the model integrated: with its hub torque), with
    /// the damping matrix `damping` ([`damping_matrix`] of the model without the torque).
    pub fn new(model: &dyn Model, damping: Vec<f64>, t0: f64, q0: &[f64], u0: &[f64]) -> Self {
        let n = q0.len();
        assert_eq!(damping.len(), n * n, "the damping matrix is n × n");
        let out = model.outputs(model.info().hub_at(t0), q0, u0);
        Balance {
            n,
            damping,
            e0: out.energy,
            h0: out.momentum,
            work: 0.0,
            work_abs: 0.0,
            dissipated: 0.0,
            impulse: 0.0,
            impulse_abs: 0.0,
            max_e: out.energy.abs(),
            max_h: out.momentum.abs(),
            last_r_e: 0.0,
            last_r_h: 0.0,
            max_r_e: 0.0,
            max_r_h: 0.0,
            t: t0,
            steps: 0,
            q: vec![0.0; n],
            u: vec![0.0; n],
            last: None,
            before: None,
        }
    }

    /// The damping matrix used.
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }

    /// The outputs and (τ, τ ω, q̇ᵀ C q̇) at (t, q, u).
    fn integrand(&self, model: &dyn Model, t: f64, q: &[f64], u: &[f64]) -> (Outputs, Integrand) {
        let (out, tau) = outputs_and_torque_at(model, model.info().hub_at(t), q, u);
        (out, (tau, tau * out.omega, self.dissipation(u)))
    }

    /// The integrand at the dense output's time t: the torque and the rate only (the
    /// outputs are not needed inside a step).
    fn integrand_at(
        &mut self,
        model: &dyn Model,
        integrator: &dyn Integrator,
        t: f64,
    ) -> Integrand {
        let (mut q, mut u) = (std::mem::take(&mut self.q), std::mem::take(&mut self.u));
        integrator.interpolate(t, &mut q, &mut u);
        let (tau, omega) = torque_and_rate_at(model, model.info().hub_at(t), &q, &u);
        let value = (tau, tau * omega, self.dissipation(&u));
        (self.q, self.u) = (q, u);
        value
    }

    /// q̇ᵀ C q̇ at the speeds `u`.
    fn dissipation(&self, u: &[f64]) -> f64 {
        let n = self.n;
        let mut p = 0.0;
        for j in 0..n {
            let col = &self.damping[j * n..(j + 1) * n];
            let cu: f64 = col.iter().zip(u).map(|(c, u)| c * u).sum();
            p += cu * u[j];
        }
        p
    }

    fn add(&mut self, w: f64, g: Integrand) {
        let mut sums = [0.0; 5];
        accumulate(&mut sums, w, g);
        self.add_sums(sums);
    }

    fn add_sums(&mut self, [work, work_abs, dissipated, impulse, impulse_abs]: Sums) {
        self.work += work;
        self.work_abs += work_abs;
        self.dissipated += dissipated;
        self.impulse += impulse;
        self.impulse_abs += impulse_abs;
    }

    /// The Lobatto rule (`w_end`, `interior`) over [a, b], the values at the ends given.
    fn lobatto(
        &mut self,
        model: &dyn Model,
        integrator: &dyn Integrator,
        (w_end, interior): (f64, &[(f64, f64)]),
        (a, b): (f64, f64),
        (fa, fb): (Integrand, Integrand),
    ) -> Sums {
        let h = b - a;
        let mut sums = [0.0; 5];
        accumulate(&mut sums, w_end * h, fa);
        for &(x, w) in interior {
            let value = self.integrand_at(model, integrator, a + x * h);
            accumulate(&mut sums, w * h, value);
        }
        accumulate(&mut sums, w_end * h, fb);
        sums
    }

    /// `whole`, the rule over [a, b], or the rule over its halves where the two differ
    /// by more than a part in 1e10 of the run's scales, bisected again at most `depth`
    /// times: for the exact steps of `exact-linear`, which span the rest of the run.
    #[allow(clippy::too_many_arguments)]
    fn bisected(
        &mut self,
        model: &dyn Model,
        integrator: &dyn Integrator,
        rule: (f64, &[(f64, f64)]),
        (a, b): (f64, f64),
        (fa, fb): (Integrand, Integrand),
        whole: Sums,
        depth: u32,
    ) -> Sums {
        let m = 0.5 * (a + b);
        let fm = self.integrand_at(model, integrator, m);
        let left = self.lobatto(model, integrator, rule, (a, m), (fa, fm));
        let right = self.lobatto(model, integrator, rule, (m, b), (fm, fb));
        let halves: Sums = std::array::from_fn(|i| left[i] + right[i]);
        let scale_e = self.max_e.max(self.work_abs).max(self.dissipated);
        let scale_h = self.max_h.max(self.impulse_abs);
        let close = |i: usize, scale: f64| {
            (halves[i] - whole[i]).abs()
                <= 1e-11 * scale.max(halves[i].abs()).max(f64::MIN_POSITIVE)
        };
        if depth == 0 || (close(0, scale_e) && close(2, scale_e) && close(3, scale_h)) {
            return halves;
        }
        let left = self.bisected(model, integrator, rule, (a, m), (fa, fm), left, depth - 1);
        let right = self.bisected(model, integrator, rule, (m, b), (fm, fb), right, depth - 1);
        std::array::from_fn(|i| left[i] + right[i])
    }

    /// Whether [`Balance::step`] may be split into [`Gatherer::gather`] on the integrating
    /// thread and [`Balance::consume`] on another: a Gauss–Lobatto rule (not `exact-linear`'s
    /// bisection) on one model throughout (no smooth pieces of a torque law, whose piece
    /// models live on the integrating thread).
    pub fn can_defer(model: &dyn Model, integrator: &dyn Integrator) -> bool {
        model.capabilities().applied_torque.is_none()
            && integrator.name() != "exact-linear"
            && matches!(rule(integrator.name()), Rule::Lobatto(..))
    }

    /// The integrating thread's part of a deferred balance (see [`Balance::can_defer`]).
    pub fn gatherer(&self) -> Gatherer {
        Gatherer {
            t: self.t,
            started: self.last.is_some(),
            q: vec![0.0; self.n],
            u: vec![0.0; self.n],
        }
    }

    /// [`Balance::step`] from the states [`Gatherer::gather`] took of the step: the same
    /// nodes, the same evaluations and sums in the same order, so the same numbers bit for
    /// bit — only on the thread that calls this.
    pub fn consume(&mut self, model: &dyn Model, nodes: &StepNodes) {
        let n = self.n;
        let (a, b) = (nodes.a, nodes.b);
        let h = b - a;
        let key = std::ptr::from_ref(model).cast::<()>() as usize;
        let state = |k: usize| {
            let s = &nodes.states[k * (2 * n + 2)..(k + 1) * (2 * n + 2)];
            (s[0], s[1], &s[2..2 + n], &s[2 + n..])
        };
        // The interior nodes and the end in one pass of the model's row lanes when they fit
        // (radau9's three interior nodes and its end are four states): each lane is bit for
        // bit the one-state evaluation (`tests/lanes_rows.rs`), so the sums are those of
        // `step` (`tests/threaded_rows.rs`).
        let lanes = self.lane_values(model, nodes);
        let (_, _, q_end, u_end) = state(nodes.interior);
        let (out, end) = match &lanes {
            Some(v) => {
                let (out, tau) = v[nodes.interior];
                (out, (tau, tau * out.omega, self.dissipation(u_end)))
            }
            None => self.integrand(model, b, q_end, u_end),
        };
        let last = self.last.filter(|n| n.key == key);
        if h > 0.0 {
            let start = match last {
                Some(n) => n.value,
                None => {
                    let (t, _, q, u) = state(nodes.interior + 1);
                    let (tau, omega) = torque_and_rate_at(model, model.info().hub_at(t), q, u);
                    (tau, tau * omega, self.dissipation(u))
                }
            };
            let mut sums = [0.0; 5];
            accumulate(&mut sums, nodes.w_end * h, start);
            for k in 0..nodes.interior {
                let (t, w, q, u) = state(k);
                let (tau, omega) = match &lanes {
                    Some(v) => (v[k].1, v[k].0.omega),
                    None => torque_and_rate_at(model, model.info().hub_at(t), q, u),
                };
                accumulate(&mut sums, w * h, (tau, tau * omega, self.dissipation(u)));
            }
            accumulate(&mut sums, nodes.w_end * h, end);
            self.add_sums(sums);
            self.before = Some(Node {
                key,
                t: a,
                value: start,
            });
        }
        self.finish_step(key, b, end, out);
    }

    /// Outputs and torque at the step's interior nodes and its end (states 0..=interior of
    /// `nodes`), from one pass of the model's row lanes; `None` when the model has none or
    /// the nodes do not fit in [`LANES`] (they are then evaluated one by one).
    fn lane_values(&self, model: &dyn Model, nodes: &StepNodes) -> Option<[(Outputs, f64); LANES]> {
        let rows = model.capabilities().row_lanes?;
        let count = nodes.interior + 1;
        if count > LANES || model.info().motion == Motion::Free {
            return None;
        }
        let n = self.n;
        let width = 2 * n + 2;
        // Unused lanes repeat the end node (evaluated, not read).
        let at = |l: usize| &nodes.states[l.min(count - 1) * width..][..width];
        let hub: [HubState; LANES] = std::array::from_fn(|l| model.info().hub_at(at(l)[0]));
        let mut q = vec![Lanes::ZERO; n];
        let mut u = vec![Lanes::ZERO; n];
        for l in 0..LANES {
            let s = at(l);
            for j in 0..n {
                q[j].0[l] = s[2 + j];
                u[j].0[l] = s[2 + n + j];
            }
        }
        let mut out = [(Outputs::default(), 0.0); LANES];
        rows.rows(&hub, &q, &u, &mut out);
        Some(out)
    }

    /// Add the step the integrator has just taken (from the time of the previous call, or
    /// t0, to `integrator.t()`), `model` the model (or piece) it was taken on.
    pub fn step(&mut self, model: &dyn Model, integrator: &dyn Integrator) {
        let (a, b) = (self.t, integrator.t());
        let h = b - a;
        let key = std::ptr::from_ref(model).cast::<()>() as usize;
        let (out, end) = self.integrand(model, b, integrator.q(), integrator.u());
        // The start node: the last step's end while the steps stay on one model (or piece).
        let last = self.last.filter(|n| n.key == key);
        let before = self.before.filter(|n| n.key == key);
        if h > 0.0 {
            let start = match last {
                Some(n) => n.value,
                None => self.integrand_at(model, integrator, a),
            };
            match (rule(integrator.name()), before) {
                (Rule::Quadratic, Some(prev)) => {
                    // ∫ over [a, b] of the quadratic through the nodes at prev.t, a and b.
                    let k = a - prev.t;
                    self.add(-h * h * h / (6.0 * k * (k + h)), prev.value);
                    self.add(h * (h + 3.0 * k) / (6.0 * k), start);
                    self.add(h * (2.0 * h + 3.0 * k) / (6.0 * (h + k)), end);
                }
                (Rule::Quadratic, None) => {
                    // The first step of a run or of a piece: Simpson.
                    let mid = self.integrand_at(model, integrator, a + 0.5 * h);
                    self.add(h / 6.0, start);
                    self.add(4.0 * h / 6.0, mid);
                    self.add(h / 6.0, end);
                }
                (Rule::Lobatto(w_end, interior), _) => {
                    let rule = (w_end, interior);
                    let ends = (start, end);
                    let mut sums = self.lobatto(model, integrator, rule, (a, b), ends);
                    if integrator.name() == "exact-linear" {
                        sums = self.bisected(model, integrator, rule, (a, b), ends, sums, 14);
                    }
                    self.add_sums(sums);
                }
            }
            self.before = Some(Node {
                key,
                t: a,
                value: start,
            });
        }
        self.finish_step(key, b, end, out);
    }

    /// The step's end at `b` (on the model `key`): its integrand `end` kept as the next
    /// step's start, the time, the scales and the residuals at the outputs `out`.
    fn finish_step(&mut self, key: usize, b: f64, end: Integrand, out: Outputs) {
        self.last = Some(Node {
            key,
            t: b,
            value: end,
        });
        self.t = b;
        self.steps += 1;
        self.max_e = self.max_e.max(out.energy.abs());
        self.max_h = self.max_h.max(out.momentum.abs());
        self.last_r_e = out.energy - self.e0 - self.work + self.dissipated;
        self.last_r_h = out.momentum - self.h0 - self.impulse;
        // NaN (a model without τ_req) propagates instead of being dropped by max.
        self.max_r_e = if self.last_r_e.is_nan() || self.max_r_e.is_nan() {
            f64::NAN
        } else {
            self.max_r_e.max(self.last_r_e.abs())
        };
        self.max_r_h = if self.last_r_h.is_nan() || self.max_r_h.is_nan() {
            f64::NAN
        } else {
            self.max_r_h.max(self.last_r_h.abs())
        };
    }

    /// The residuals so far.
    pub fn summary(&self) -> BalanceSummary {
        BalanceSummary {
            energy_end: self.last_r_e,
            energy_max: self.max_r_e,
            energy_scale: self.max_e.max(self.work_abs).max(self.dissipated),
            momentum_end: self.last_r_h,
            momentum_max: self.max_r_h,
            momentum_scale: self.max_h.max(self.impulse_abs),
            work: self.work,
            dissipated: self.dissipated,
            impulse: self.impulse,
            steps: self.steps,
            t: self.t,
        }
    }
}
/// One accepted step's states at the nodes of its balance rule, taken by
/// [`Gatherer::gather`] for [`Balance::consume`]: each node (t, w, q…, u…) — the interior
/// nodes, then the end, then (on the first step) the start.
#[derive(Clone, Debug, Default)]
pub struct StepNodes {
    a: f64,
    b: f64,
    w_end: f64,
    interior: usize,
    states: Vec<f64>,
}

/// The integrating thread's part of a deferred balance ([`Balance::gatherer`]): it reads the
/// dense output at the rule's nodes, which only that thread can.
#[derive(Clone, Debug)]
pub struct Gatherer {
    t: f64,
    started: bool,
    q: Vec<f64>,
    u: Vec<f64>,
}

impl Gatherer {
    /// The step the integrator has just taken, as [`Balance::step`] would read it.
    pub fn gather(&mut self, integrator: &dyn Integrator, out: &mut StepNodes) {
        let (a, b) = (self.t, integrator.t());
        let h = b - a;
        out.a = a;
        out.b = b;
        out.states.clear();
        out.interior = 0;
        out.w_end = 0.0;
        let push = |out: &mut StepNodes, t: f64, w: f64, q: &[f64], u: &[f64]| {
            out.states.push(t);
            out.states.push(w);
            out.states.extend_from_slice(q);
            out.states.extend_from_slice(u);
        };
        if h > 0.0
            && let Rule::Lobatto(w_end, interior) = rule(integrator.name())
        {
            out.w_end = w_end;
            for &(x, w) in interior {
                let t = a + x * h;
                integrator.interpolate(t, &mut self.q, &mut self.u);
                push(out, t, w, &self.q, &self.u);
            }
            out.interior = interior.len();
        }
        push(out, b, 0.0, integrator.q(), integrator.u());
        if h > 0.0 && !self.started {
            integrator.interpolate(a, &mut self.q, &mut self.u);
            push(out, a, 0.0, &self.q, &self.u);
        }
        self.started = true;
        self.t = b;
    }
}
