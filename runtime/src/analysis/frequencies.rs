//! Natural frequencies of the deformation equations at a constant hub rate Ω.
//!
//! The deformation equations linearised at spin Ω are the quadratic eigenproblem
//! `M q̈ + C q̇ + K q = 0`, with `C` the gyroscopic (Coriolis) coupling and `K` the
//! elastic plus spin stiffness. It is solved in first-order state-space form, balanced so
//! that the state matrix scales with the frequencies rather than their squares (the
//! stretch modes are three orders of magnitude stiffer than the transverse ones):
//! with `M = L Lᵀ`, `K̃ = L⁻¹ K L⁻ᵀ = V Λ Vᵀ` (symmetric part), `z = Vᵀ Lᵀ q` and
//! `x = (S z, ż)`, `S = |Λ|^½`, the state matrix is `[[0, S], [−P S⁻¹, −G′]]` with
//! `P = Vᵀ K̃ V`, `G′ = Vᵀ L⁻¹ C L⁻ᵀ V` — a similarity transform of the textbook form.
//!
//! A conservative gyroscopic system has eigenvalues in pairs ±iω (a vibration mode, reported
//! as ω/2π Hz) or ±σ (a divergent mode, reported as −σ/2π Hz and flagged, the convention of
//! the paper's Table 2), or quartets ±a ± iω (two coalesced modes in flutter, both reported
//! at ω/2π and flagged).

use std::f64::consts::PI;

use nalgebra::{Cholesky, Complex, DMatrix, DVector, Schur, SymmetricEigen};

use super::{AnalysisError, Truncation, spin_system};
use crate::SpinMatrices;
use crate::model::{HubState, Model, Motion, Order};

/// `M q̈ + C q̇ + K q = 0` over the deformation coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadraticSystem {
    /// Mass M.
    pub mass: DMatrix<f64>,
    /// Velocity matrix C (gyroscopic: Ω G).
    pub damping: DMatrix<f64>,
    /// Stiffness K (elastic plus spin stiffness).
    pub stiffness: DMatrix<f64>,
}

/// How a mode behaves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stability {
    /// A vibration at constant amplitude (eigenvalues ±iω).
    Stable,
    /// A real pair ±σ: the mode grows without oscillating (the zero-order model above the
    /// first natural frequency). Reported as −σ/2π Hz.
    Divergent,
    /// A quartet ±a ± iω with a > 0: an oscillation of growing amplitude.
    Flutter,
}

impl Stability {
    /// `stable` | `divergent` | `flutter`.
    pub fn as_str(self) -> &'static str {
        match self {
            Stability::Stable => "stable",
            Stability::Divergent => "divergent",
            Stability::Flutter => "flutter",
        }
    }
}

/// One mode of the quadratic eigenproblem.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// ω/2π in Hz for a vibration mode; −σ/2π for a divergent one (the paper's convention).
    pub frequency_hz: f64,
    /// Stable, divergent or flutter.
    pub stability: Stability,
    /// The largest real part of the mode's eigenvalues, 1/s (> 0: unstable).
    pub growth_rate: f64,
    /// Share of the mode's kinetic weight Σ M_ii |v_i|² in the transverse coordinates
    /// (0..=1); a mode with a share above ½ is called transverse-dominated.
    pub transverse_share: f64,
    /// Index (among the deformation coordinates) of the coordinate with the largest weight.
    pub dominant: usize,
}

impl Mode {
    /// True when more than half of the mode's kinetic weight is transverse.
    pub fn is_transverse(&self) -> bool {
        self.transverse_share > 0.5
    }

    /// True for divergent and flutter modes.
    pub fn is_unstable(&self) -> bool {
        self.stability != Stability::Stable
    }
}

/// Relative size of a real part (against the largest eigenvalue) treated as zero.
const REAL_PART_TOL: f64 = 1e-9;

/// Every mode of `M q̈ + C q̇ + K q = 0`, ascending by [`Mode::frequency_hz`] (divergent
/// modes, negative, first). `transverse[i]` tells whether coordinate i is transverse.
///
/// # Errors
/// Matrices of mismatched sizes or with non-finite entries, a singular mass matrix, or an
/// eigenvalue iteration that does not converge.
pub fn solve(sys: &QuadraticSystem, transverse: &[bool]) -> Result<Vec<Mode>, AnalysisError> {
    let n = sys.mass.nrows();
    for (what, m) in [
        ("mass", &sys.mass),
        ("velocity", &sys.damping),
        ("stiffness", &sys.stiffness),
    ] {
        if m.nrows() != n || m.ncols() != n {
            return Err(AnalysisError::Dimension(format!(
                "the {what} matrix is {}×{}, expected {n}×{n}",
                m.nrows(),
                m.ncols()
            )));
        }
        if m.iter().any(|x| !x.is_finite()) {
            return Err(AnalysisError::Dimension(format!(
                "the {what} matrix has a non-finite entry (the linearisation point is not a valid state)"
            )));
        }
    }
    if transverse.len() != n {
        return Err(AnalysisError::Dimension(format!(
            "{} transverse flags for {n} coordinates",
            transverse.len()
        )));
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let a = state_matrix(sys)?;
    let schur = Schur::try_new(a, f64::EPSILON, 10_000 * n).ok_or_else(|| {
        AnalysisError::NoConvergence("the eigenvalue iteration (real Schur form)".to_owned())
    })?;
    let eig = schur.complex_eigenvalues();
    let scale = eig
        .iter()
        .map(|l| l.norm())
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let tol = REAL_PART_TOL * scale;

    // (eigenvalue used for the mode shape, frequency Hz, stability, growth rate)
    let mut found: Vec<(Complex<f64>, f64, Stability, f64)> = Vec::with_capacity(n);
    let mut upper: Vec<Complex<f64>> = eig.iter().copied().filter(|l| l.im > tol).collect();
    upper.sort_by(|a, b| a.im.total_cmp(&b.im));
    let mut used = vec![false; upper.len()];
    for i in 0..upper.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let l = upper[i];
        if l.re.abs() <= tol {
            found.push((l, l.im / (2.0 * PI), Stability::Stable, 0.0));
            continue;
        }
        // A flutter quartet ±a ± iω shows two upper-half eigenvalues, a + iω and −a + iω.
        let partner = (i + 1..upper.len()).find(|&j| {
            !used[j]
                && (upper[j].im - l.im).abs() <= 1e-6 * l.im
                && (upper[j].re + l.re).abs() <= 1e-6 * l.re.abs() + tol
        });
        if let Some(j) = partner {
            // Two modes that have coalesced (a Krein collision): both are reported, at the
            // same frequency, so a conservative system always shows all its modes.
            used[j] = true;
            let a = l.re.abs();
            for re in [a, -a] {
                found.push((
                    Complex::new(re, l.im),
                    l.im / (2.0 * PI),
                    Stability::Flutter,
                    a,
                ));
            }
        } else if l.re > 0.0 {
            found.push((l, l.im / (2.0 * PI), Stability::Flutter, l.re));
        } else {
            // A damped mode (not produced by kanegen's conservative models).
            found.push((l, l.im / (2.0 * PI), Stability::Stable, l.re));
        }
    }
    let mut real: Vec<f64> = eig
        .iter()
        .filter(|l| l.im.abs() <= tol)
        .map(|l| l.re)
        .collect();
    real.sort_by(|a, b| b.total_cmp(a));
    for &sigma in real.iter().take(real.len() / 2) {
        if sigma > tol {
            found.push((
                Complex::new(sigma, 0.0),
                -sigma / (2.0 * PI),
                Stability::Divergent,
                sigma,
            ));
        } else {
            found.push((Complex::new(0.0, 0.0), 0.0, Stability::Stable, 0.0));
        }
    }

    let mut modes = Vec::with_capacity(found.len());
    for (lambda, frequency_hz, stability, growth_rate) in found {
        let v = mode_shape(sys, lambda)?;
        let weights: Vec<f64> = (0..n)
            .map(|i| sys.mass[(i, i)].abs() * v[i].norm_sqr())
            .collect();
        let total: f64 = weights.iter().sum();
        let trans: f64 = weights
            .iter()
            .zip(transverse)
            .filter(|&(_, &t)| t)
            .map(|(w, _)| w)
            .sum();
        let dominant = weights
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        modes.push(Mode {
            frequency_hz,
            stability,
            growth_rate,
            transverse_share: if total > 0.0 { trans / total } else { 0.0 },
            dominant,
        });
    }
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(modes)
}

/// The balanced state matrix (see the module docs); the textbook form
/// `[[0, I], [−M⁻¹K, −M⁻¹C]]` when M is not symmetric positive definite.
fn state_matrix(sys: &QuadraticSystem) -> Result<DMatrix<f64>, AnalysisError> {
    let n = sys.mass.nrows();
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    let msym = (&sys.mass + sys.mass.transpose()) * 0.5;
    let asym = (&sys.mass - &msym).abs().max();
    let balanced = if asym <= 1e-10 * msym.abs().max() {
        Cholesky::new(msym)
    } else {
        None
    };
    if let Some(chol) = balanced {
        let linv = chol
            .l()
            .solve_lower_triangular(&DMatrix::identity(n, n))
            .ok_or(AnalysisError::SingularMass)?;
        let kt = &linv * &sys.stiffness * linv.transpose();
        let gt = &linv * &sys.damping * linv.transpose();
        let ks = (&kt + kt.transpose()) * 0.5;
        let eig = SymmetricEigen::try_new(ks, f64::EPSILON, 10_000 * n).ok_or_else(|| {
            AnalysisError::NoConvergence("the symmetric eigenvalue iteration".to_owned())
        })?;
        let v = eig.eigenvectors;
        let p = v.transpose() * kt * &v;
        let g = v.transpose() * gt * &v;
        let pmax = p.abs().max().max(f64::MIN_POSITIVE);
        let s: Vec<f64> = (0..n)
            .map(|i| {
                let d = p[(i, i)].abs();
                if d > 1e-300 && d > 1e-14 * pmax {
                    d.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        for i in 0..n {
            a[(i, n + i)] = s[i];
            for j in 0..n {
                a[(n + i, j)] = -p[(i, j)] / s[j];
                a[(n + i, n + j)] = -g[(i, j)];
            }
        }
    } else {
        let lu = sys.mass.clone().lu();
        let mk = lu
            .solve(&sys.stiffness)
            .ok_or(AnalysisError::SingularMass)?;
        let mc = lu.solve(&sys.damping).ok_or(AnalysisError::SingularMass)?;
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for j in 0..n {
                a[(n + i, j)] = -mk[(i, j)];
                a[(n + i, n + j)] = -mc[(i, j)];
            }
        }
    }
    Ok(a)
}

/// The null vector of `λ² M + λ C + K` by inverse iteration (normalised, complex).
fn mode_shape(
    sys: &QuadraticSystem,
    lambda: Complex<f64>,
) -> Result<DVector<Complex<f64>>, AnalysisError> {
    let n = sys.mass.nrows();
    let scale = lambda.norm().max(1.0);
    for attempt in 0..4 {
        // An exactly singular pivot (the eigenvalue hit to the last bit) is moved off by a
        // relative 1e-13, 1e-11, …: inverse iteration only needs to be near the eigenvalue.
        let l = if attempt == 0 {
            lambda
        } else {
            lambda + Complex::new(scale * 10f64.powi(-15 + 2 * attempt), 0.0)
        };
        let q = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            l * l * sys.mass[(i, j)] + l * sys.damping[(i, j)] + sys.stiffness[(i, j)]
        });
        let lu = q.lu();
        let mut x = DVector::<Complex<f64>>::from_fn(n, |i, _| {
            Complex::new(1.0 + 0.1 * (i as f64).sin(), 0.05 * i as f64)
        });
        let mut ok = true;
        for _ in 0..3 {
            match lu.solve(&x) {
                Some(y) => {
                    let norm = y.norm();
                    if !(norm.is_finite() && norm > 0.0) {
                        ok = false;
                        break;
                    }
                    x = y / Complex::new(norm, 0.0);
                }
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            return Ok(x);
        }
    }
    Err(AnalysisError::NoConvergence(format!(
        "the mode-shape search for the eigenvalue {lambda}"
    )))
}

/// A linearisation of a model's deformation equations at a constant spin.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Model name.
    pub model: String,
    /// The model's order of approximation.
    pub order: Order,
    /// Spin Ω, rad/s.
    pub omega: f64,
    /// `M q̈ + C q̇ + K q = 0` about the linearisation point.
    pub system: QuadraticSystem,
    /// Names of the deformation coordinates.
    pub coordinates: Vec<String>,
    /// Whether each deformation coordinate is transverse.
    pub transverse: Vec<bool>,
    /// The deformation coordinates at the linearisation point (zero, or the steady
    /// deformed state for full order).
    pub equilibrium: Vec<f64>,
    /// Newton iterations spent on the steady state (0 for zero and first order).
    pub newton_iterations: usize,
}

impl Linearization {
    /// Every mode, ascending (see [`solve`]).
    ///
    /// # Errors
    /// As [`solve`].
    pub fn modes(&self) -> Result<Vec<Mode>, AnalysisError> {
        solve(&self.system, &self.transverse)
    }

    /// The largest entry-wise difference between this linearisation and the spin matrices
    /// `view` at the same spin and truncation, relative to the largest entry of each matrix
    /// (max over M, C and K). Meaningful about the undeformed state.
    ///
    /// # Errors
    /// As [`spin_system`], or a size mismatch.
    pub fn discrepancy(
        &self,
        view: &SpinMatrices,
        truncation: Truncation,
    ) -> Result<f64, AnalysisError> {
        let other = spin_system(view, truncation, self.omega)?;
        let n = self.system.mass.nrows();
        if other.mass.nrows() != n {
            return Err(AnalysisError::Dimension(format!(
                "the spin matrices have {} coordinates, the linearisation {n}",
                other.mass.nrows()
            )));
        }
        let rel = |a: &DMatrix<f64>, b: &DMatrix<f64>| {
            let s = a.abs().max().max(b.abs().max());
            if s == 0.0 {
                0.0
            } else {
                (a - b).abs().max() / s
            }
        };
        Ok(rel(&self.system.mass, &other.mass)
            .max(rel(&self.system.damping, &other.damping))
            .max(rel(&self.system.stiffness, &other.stiffness)))
    }
}

/// Linearise a model's deformation equations at constant spin `omega` (rad/s): zero and
/// first order about the undeformed state, full order about the steady deformed state
/// (Newton on f(q*, 0) = 0 with the generated ∂f/∂q). A free hub is held at ω = `omega`
/// (u\[0\]); its θ and ω rows and columns are left out. A prescribed hub is evaluated at
/// [`HubState::spinning`]`(omega)`.
///
/// # Errors
/// A non-finite spin, or no steady state (Newton fails: a singular stiffness, i.e. a
/// buckling/divergence speed, or no convergence).
pub fn linearize(model: &dyn Model, omega: f64) -> Result<Linearization, AnalysisError> {
    let info = model.info();
    if !omega.is_finite() {
        return Err(AnalysisError::InvalidInput(format!(
            "the spin rate {omega} is not finite"
        )));
    }
    let (name, order) = (info.name, info.order);
    let n = info.dof();
    let off = usize::from(info.motion == Motion::Free);
    let nd = n - off;
    let coordinates: Vec<String> = info.coordinates[off..]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    let hub = HubState::spinning(omega);
    let mut q = vec![0.0; n];
    let mut u = vec![0.0; n];
    if off == 1 {
        u[0] = omega;
    }
    let mut newton_iterations = 0;
    if order.is_nonlinear_in_state() {
        newton_iterations = steady_state(model, hub, &mut q, &u)?;
    }
    let (mut m, mut f, mut dq, mut du) = (
        vec![0.0; n * n],
        vec![0.0; n],
        vec![0.0; n * n],
        vec![0.0; n * n],
    );
    model.evaluate_all(hub, &q, &u, &mut m, &mut f, &mut dq, &mut du);
    let block = |full: &[f64]| DMatrix::from_fn(nd, nd, |r, c| full[(r + off) + (c + off) * n]);
    let mass = block(&m);
    let stiffness = -block(&dq);
    let damping = -block(&du);
    let transverse = coordinates.iter().map(|c| is_transverse(c)).collect();
    Ok(Linearization {
        model: name.to_owned(),
        order,
        omega,
        system: QuadraticSystem {
            mass,
            damping,
            stiffness,
        },
        coordinates,
        transverse,
        equilibrium: q[off..].to_vec(),
        newton_iterations,
    })
}

/// Newton on the deformation rows of f(Ω, q, u) = 0 (u̇ = 0, the steady deformed state).
pub(crate) fn steady_state(
    model: &dyn Model,
    hub: HubState,
    q: &mut [f64],
    u: &[f64],
) -> Result<usize, AnalysisError> {
    let (name, omega) = (model.info().name, hub.omega);
    let n = model.info().dof();
    let off = usize::from(model.info().motion == Motion::Free);
    let nd = n - off;
    let mut f = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    model.forcing(hub, q, u, &mut f);
    let r0 = f[off..].iter().map(|x| x * x).sum::<f64>().sqrt();
    if r0 == 0.0 {
        return Ok(0);
    }
    const MAX_ITER: usize = 50;
    for it in 1..=MAX_ITER {
        crate::forcing_dq(model, hub, q, u, &mut jac);
        let j = DMatrix::from_fn(nd, nd, |r, c| jac[(r + off) + (c + off) * n]);
        let rhs = DVector::from_fn(nd, |r, _| -f[r + off]);
        let delta = j.lu().solve(&rhs).ok_or_else(|| {
            AnalysisError::NoSteadyState(format!(
                "`{name}` has no steady deformed state at Ω = {omega} rad/s: the stiffness is singular (a divergence speed)"
            ))
        })?;
        for (qi, d) in q[off..].iter_mut().zip(delta.iter()) {
            *qi += d;
        }
        model.forcing(hub, q, u, &mut f);
        let r = f[off..].iter().map(|x| x * x).sum::<f64>().sqrt();
        let qn = q[off..].iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(r.is_finite() && qn.is_finite()) {
            break;
        }
        if delta.norm() <= 1e-13 * qn.max(f64::MIN_POSITIVE) || r <= 1e-13 * r0 {
            return Ok(it);
        }
    }
    Err(AnalysisError::NoSteadyState(format!(
        "`{name}`: Newton found no steady deformed state at Ω = {omega} rad/s in {MAX_ITER} iterations"
    )))
}

/// The modes of a compiled model at constant spin.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// The linearisation the modes come from.
    pub linearization: Linearization,
    /// Every mode, ascending: the hub-held modes (a free hub locked at ω = Ω).
    pub modes: Vec<Mode>,
    /// A free hub's unconstrained modes and the hub coupling of the hub-held ones
    /// (`None` for a prescribed hub).
    pub free_hub: Option<FreeHubModes>,
}

/// A free hub's modes besides the hub-held ones (docs/physics.md, "Linear plants").
#[derive(Clone, Debug, PartialEq)]
pub struct FreeHubModes {
    /// The flexible modes of the free system (hub angle and rate free, its rigid-body
    /// mode excluded), ascending: the quadratic eigenproblem over all coordinates at the
    /// relative equilibrium.
    pub unconstrained: Vec<Mode>,
    /// δ_k = ψ_kᵀ c for the hub-held modes ψ_k (mass-normalised, ψᵀ M_ee ψ = 1, of the
    /// symmetric part of the hub-held stiffness: at Ω = 0 exactly the modes of
    /// [`Spectrum::modes`], gyroscopic coupling neglected otherwise), c the hub–panel
    /// column of M; in ascending order of ψ's frequency, sign chosen δ_k ≥ 0; kg^½ m.
    pub participation: Vec<f64>,
    /// δ_k², kg m².
    pub effective_inertia: Vec<f64>,
    /// Σ δ_k² / (J_total − J): the share of the panel's inertia about the hub axis that the
    /// kept modes represent (Hablani's completeness index, → 1 as the mode set is complete).
    pub completeness: f64,
    /// J_total = M_ωω at the operating point, kg m².
    pub total_inertia: f64,
    /// The hub's own J, kg m².
    pub hub_inertia: f64,
}

/// [`linearize`] then [`solve`]; for a free hub also [`free_hub_modes`].
///
/// # Errors
/// As [`linearize`], [`solve`] and [`free_hub_modes`].
pub fn spectrum(model: &dyn Model, omega: f64) -> Result<Spectrum, AnalysisError> {
    let linearization = linearize(model, omega)?;
    let modes = linearization.modes()?;
    let free_hub = if model.info().motion == Motion::Free {
        Some(free_hub_modes(model, &linearization)?)
    } else {
        None
    };
    Ok(Spectrum {
        linearization,
        modes,
        free_hub,
    })
}

/// The unconstrained modes of a free hub at the spin of `held` (its hub-held
/// linearisation), and the participation of the hub-held modes.
///
/// The unconstrained modes solve `M ẍ + C ẋ + K x = 0` over all coordinates x = (θ, q)
/// at the relative equilibrium ([`crate::linear::OperatingPoint::steady_spin`]), with
/// M the generated mass matrix, C = −∂f/∂u, K = −(∂f/∂q − ∂(M u̇)/∂q); θ is cyclic, so one
/// mode is the rigid rotation (eigenvalue 0) and is left out.
///
/// # Errors
/// A prescribed hub, no relative equilibrium, or a failed eigenproblem.
pub fn free_hub_modes(
    model: &dyn Model,
    held: &Linearization,
) -> Result<FreeHubModes, AnalysisError> {
    let info = model.info();
    if info.motion != Motion::Free {
        return Err(AnalysisError::InvalidInput(format!(
            "`{}` has a prescribed hub: it has no unconstrained modes",
            info.name
        )));
    }
    let n = info.dof();
    let point = crate::linear::OperatingPoint::steady_spin(model, held.omega)?;
    let hub = HubState::spinning(held.omega);
    let (mut m, mut f, mut dq, mut du) = (
        vec![0.0; n * n],
        vec![0.0; n],
        vec![0.0; n * n],
        vec![0.0; n * n],
    );
    model.evaluate_all(hub, &point.q, &point.u, &mut m, &mut f, &mut dq, &mut du);
    let mass = DMatrix::from_column_slice(n, n, &m);
    let udot = mass
        .clone()
        .lu()
        .solve(&DVector::from_column_slice(&f))
        .ok_or(AnalysisError::SingularMass)?;
    let mut mv = vec![0.0; n * n];
    model.mass_v_dq(hub, &point.q, udot.as_slice(), &mut mv);
    let sys = QuadraticSystem {
        mass: mass.clone(),
        damping: -DMatrix::from_column_slice(n, n, &du),
        stiffness: DMatrix::from_fn(n, n, |r, c| mv[r + c * n] - dq[r + c * n]),
    };
    let mut flags = vec![false];
    flags.extend(held.transverse.iter().copied());
    let mut unconstrained = solve(&sys, &flags)?;
    // The rigid rotation: the mode nearest to zero.
    if let Some(rigid) = unconstrained
        .iter()
        .enumerate()
        .min_by(|a, b| {
            (a.1.frequency_hz.abs() + a.1.growth_rate.abs())
                .total_cmp(&(b.1.frequency_hz.abs() + b.1.growth_rate.abs()))
        })
        .map(|(i, _)| i)
    {
        unconstrained.remove(rigid);
    }

    // Participation of the hub-held modes: K_s ψ = λ M_ee ψ, ψᵀ M_ee ψ = 1.
    let nd = n - 1;
    let m_ee = &held.system.mass;
    let k_ee = &held.system.stiffness;
    let c = DVector::from_fn(nd, |r, _| 0.5 * (mass[(r + 1, 0)] + mass[(0, r + 1)]));
    let msym = (m_ee + m_ee.transpose()) * 0.5;
    let ksym = (k_ee + k_ee.transpose()) * 0.5;
    let chol = Cholesky::new(msym).ok_or(AnalysisError::SingularMass)?;
    let linv = chol
        .l()
        .solve_lower_triangular(&DMatrix::identity(nd, nd))
        .ok_or(AnalysisError::SingularMass)?;
    let kt = &linv * ksym * linv.transpose();
    let eig = SymmetricEigen::try_new(
        (&kt + kt.transpose()) * 0.5,
        f64::EPSILON,
        10_000 * nd.max(1),
    )
    .ok_or_else(|| AnalysisError::NoConvergence("the symmetric eigenvalue iteration".to_owned()))?;
    let mut order: Vec<usize> = (0..nd).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let psi = linv.transpose() * &eig.eigenvectors;
    let participation: Vec<f64> = order.iter().map(|&k| psi.column(k).dot(&c).abs()).collect();
    let effective_inertia: Vec<f64> = participation.iter().map(|d| d * d).collect();
    let total_inertia = mass[(0, 0)];
    let appendage = total_inertia - info.hub_inertia;
    let completeness = if appendage > 0.0 {
        effective_inertia.iter().sum::<f64>() / appendage
    } else {
        f64::NAN
    };
    Ok(FreeHubModes {
        unconstrained,
        participation,
        effective_inertia,
        completeness,
        total_inertia,
        hub_inertia: info.hub_inertia,
    })
}

/// The transverse flags of a spin-matrix model whose deformation coordinates are ordered
/// stretch_x, stretch_y, transverse (docs/physics.md §4) with `n_transverse` transverse ones.
pub fn transverse_last(nd: usize, n_transverse: usize) -> Vec<bool> {
    (0..nd).map(|i| i + n_transverse >= nd).collect()
}

/// Whether a coordinate name is a transverse mode's: `q_transverse_<m>_<n>`, or
/// `q_<panel>_transverse_<m>_<n>` on a `[[panel]]` (docs/physics.md §10b).
pub fn is_transverse(coordinate: &str) -> bool {
    let Some(rest) = coordinate.strip_prefix("q_") else {
        return false;
    };
    let mut parts = rest.rsplitn(3, '_');
    let (Some(n), Some(m), Some(family)) = (parts.next(), parts.next(), parts.next()) else {
        return false;
    };
    let index = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    index(n) && index(m) && (family == "transverse" || family.ends_with("_transverse"))
}

#[cfg(test)]
mod coordinate_names {
    use super::is_transverse;

    #[test]
    fn transverse_coordinates_are_told_by_their_family_whatever_the_panel_is_called() {
        for yes in [
            "q_transverse_1_1",
            "q_left_transverse_3_2",
            "q_stretch_transverse_1_1",
            "q_transverse_transverse_2_1",
        ] {
            assert!(is_transverse(yes), "{yes}");
        }
        for no in [
            "theta",
            "q_stretch_x_1_1",
            "q_transverse_stretch_x_1_1",
            "q_left_stretch_y_1_1",
            "q_transverse_1",
            "transverse_1_1",
        ] {
            assert!(!is_transverse(no), "{no}");
        }
    }
}
