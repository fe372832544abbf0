//! Campbell diagrams: frequencies against spin rate for the zero- and first-order
//! truncations of one model side by side (from its spin matrices), plus the model's own
//! full-order linearisation about the steady deformed state when it is a full-order model.

use std::str::FromStr;

use super::frequencies::{self, Mode};
use super::{AnalysisError, Truncation, spin_system};
use crate::SpinMatrices;
use crate::model::{Model, Motion};

/// Most spin rates one diagram evaluates.
pub const MAX_POINTS: usize = 100_000;

/// A spin range `FROM:TO:STEP` (rad/s): FROM, FROM + STEP, … up to TO.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinRange {
    /// First spin rate.
    pub from: f64,
    /// Last spin rate (included when the steps land on it).
    pub to: f64,
    /// Increment, > 0.
    pub step: f64,
}

impl FromStr for SpinRange {
    type Err = AnalysisError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(':').collect();
        let usage = || {
            AnalysisError::InvalidInput(format!(
                "the spin range `{s}` is not FROM:TO:STEP (rad/s, e.g. 0:20:0.5)"
            ))
        };
        if parts.len() != 3 {
            return Err(usage());
        }
        let num = |p: &str, what: &str| -> Result<f64, AnalysisError> {
            let v: f64 = p.trim().parse().map_err(|_| {
                AnalysisError::InvalidInput(format!(
                    "in the spin range `{s}`: {what} `{p}` is not a number"
                ))
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(AnalysisError::InvalidInput(format!(
                    "in the spin range `{s}`: {what} must be finite"
                )))
            }
        };
        let r = SpinRange {
            from: num(parts[0], "FROM")?,
            to: num(parts[1], "TO")?,
            step: num(parts[2], "STEP")?,
        };
        if r.step <= 0.0 {
            return Err(AnalysisError::InvalidInput(format!(
                "in the spin range `{s}`: STEP must be positive"
            )));
        }
        if r.to < r.from {
            return Err(AnalysisError::InvalidInput(format!(
                "in the spin range `{s}`: TO must not be below FROM"
            )));
        }
        let n = ((r.to - r.from) / r.step + 1e-9).floor() + 1.0;
        if n > MAX_POINTS as f64 {
            return Err(AnalysisError::InvalidInput(format!(
                "the spin range `{s}` has {n} points; at most {MAX_POINTS} are allowed (use a larger STEP)"
            )));
        }
        Ok(r)
    }
}

impl SpinRange {
    /// The spin rates of the range.
    pub fn values(&self) -> Vec<f64> {
        let n = ((self.to - self.from) / self.step + 1e-9).floor() as usize + 1;
        (0..n).map(|i| self.from + i as f64 * self.step).collect()
    }
}

/// One curve family of the diagram.
#[derive(Clone, Debug)]
pub struct Branch {
    /// `zero`, `first` or `full`.
    pub name: &'static str,
    /// Modes at each spin rate of [`Campbell::omegas`], ascending.
    pub modes: Vec<Vec<Mode>>,
    /// The lowest |Ω| at which a mode becomes unstable, bisected between the grid points to
    /// 1e-10 relative (the first grid point when the range starts unstable); `None` when
    /// the branch stays stable over the range.
    pub loss_of_stability: Option<f64>,
}

/// A Campbell diagram.
#[derive(Clone, Debug)]
pub struct Campbell {
    /// Model name.
    pub model: String,
    /// The spin rates, rad/s.
    pub omegas: Vec<f64>,
    /// Zero order, first order and (full-order models) full order.
    pub branches: Vec<Branch>,
}

/// Whether any mode is unstable (divergent or fluttering).
pub fn unstable(modes: &[Mode]) -> bool {
    modes.iter().any(Mode::is_unstable)
}

/// Evaluates one branch at a spin rate.
type Evaluator<'a> = dyn Fn(f64) -> Result<Vec<Mode>, AnalysisError> + 'a;

fn branch(
    name: &'static str,
    omegas: &[f64],
    eval: &Evaluator<'_>,
) -> Result<Branch, AnalysisError> {
    let modes: Vec<Vec<Mode>> = omegas.iter().map(|&w| eval(w)).collect::<Result<_, _>>()?;
    let mut loss = None;
    if let Some(i) = modes.iter().position(|m| unstable(m)) {
        if i == 0 {
            loss = Some(omegas[0]);
        } else {
            let (mut a, mut b) = (omegas[i - 1], omegas[i]);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if (b - a).abs() <= 1e-10 * b.abs().max(1e-300) || m <= a || m >= b {
                    break;
                }
                if unstable(&eval(m)?) {
                    b = m;
                } else {
                    a = m;
                }
            }
            loss = Some(b);
        }
    }
    Ok(Branch {
        name,
        modes,
        loss_of_stability: loss,
    })
}

/// The deformation-coordinate transverse flags of a compiled model.
pub fn transverse_flags(model: &dyn Model) -> Vec<bool> {
    let info = model.info();
    let off = usize::from(info.motion == Motion::Free);
    info.coordinates[off..]
        .iter()
        .map(|c| super::frequencies::is_transverse(c))
        .collect()
}

impl Campbell {
    /// The diagram of a compiled model over `range`.
    ///
    /// # Errors
    /// A model without spin matrices, or a failed eigenproblem / steady state.
    pub fn of_model(model: &dyn Model, range: &SpinRange) -> Result<Campbell, AnalysisError> {
        let info = model.info();
        let sm = model.capabilities().spin_matrices.ok_or_else(|| {
            AnalysisError::Unsupported(format!(
                "`{}` provides no spin matrices (only generated models do)",
                info.name
            ))
        })?;
        let view = sm;
        let flags = transverse_flags(model);
        let omegas = range.values();
        let mut c = Campbell::of_spin_matrices(info.name, view, &flags, &omegas)?;
        if info.order.is_nonlinear_in_state() {
            let eval = |w: f64| -> Result<Vec<Mode>, AnalysisError> {
                frequencies::spectrum(model, w).map(|s| s.modes)
            };
            c.branches
                .push(branch(info.order.as_str(), &omegas, &eval)?);
        }
        Ok(c)
    }

    /// The zero- and first-order diagram of spin matrices at the given spin rates.
    ///
    /// # Errors
    /// A failed eigenproblem.
    pub fn of_spin_matrices(
        model: &str,
        view: &SpinMatrices,
        transverse: &[bool],
        omegas: &[f64],
    ) -> Result<Campbell, AnalysisError> {
        let mut branches = Vec::new();
        for t in [Truncation::Zero, Truncation::First] {
            let eval = |w: f64| -> Result<Vec<Mode>, AnalysisError> {
                frequencies::solve(&spin_system(view, t, w)?, transverse)
            };
            branches.push(branch(t.as_str(), omegas, &eval)?);
        }
        Ok(Campbell {
            model: model.to_owned(),
            omegas: omegas.to_vec(),
            branches,
        })
    }

    /// The first `count` transverse-dominated modes of a branch at grid point `i`.
    /// The first `count` transverse-dominated modes of one spin rate.
    pub fn transverse(modes: &[Mode], count: usize) -> Vec<&Mode> {
        modes
            .iter()
            .filter(|m| m.is_transverse())
            .take(count)
            .collect()
    }
}
