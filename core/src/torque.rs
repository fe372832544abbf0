//! The hub torque laws of a model file's `[hub.torque]` table (docs/physics.md §10), as
//! data: the generator writes one into a free-hub model, the runtime evaluates it.
//!
//! # Example
//! ```
//! use kanegen_core::TorqueLaw;
//! let law = TorqueLaw::BangBang { magnitude: 2.0, switch_time: 3.0 };
//! assert_eq!(law.value(1.0, 0.0, 0.0), 2.0);
//! assert_eq!(law.value(4.0, 0.0, 0.0), -2.0);
//! assert_eq!(law.value(7.0, 0.0, 0.0), 0.0);
//! assert_eq!(law.breakpoints(), vec![0.0, 3.0, 6.0]);
//! ```

use std::borrow::Cow;

/// A hub torque law τ(t, θ, ω), N·m.
#[derive(Clone, Debug, PartialEq)]
pub enum TorqueLaw {
    /// τ = +`magnitude` on [0, s), −`magnitude` on [s, 2s), 0 otherwise (s = `switch_time`).
    BangBang {
        /// τ0, N·m.
        magnitude: f64,
        /// s, s (> 0).
        switch_time: f64,
    },
    /// Piecewise linear through (`times`\[i\], `values`\[i\]); 0 before the first time and
    /// after the last.
    Table {
        /// Strictly increasing times, s (at least two).
        times: Cow<'static, [f64]>,
        /// Torques at those times, N·m (same length).
        values: Cow<'static, [f64]>,
    },
    /// τ = −`stiffness`·(θ − `target_angle`) − `damping`·ω.
    Pd {
        /// Target hub angle, rad.
        target_angle: f64,
        /// N·m/rad (≥ 0).
        stiffness: f64,
        /// N·m·s/rad (≥ 0).
        damping: f64,
    },
}

impl TorqueLaw {
    /// The `law` spellings of a model file, in order.
    pub const NAMES: &'static [&'static str] = &["bang_bang", "table", "pd"];

    /// The `law` spelling of this law.
    pub fn name(&self) -> &'static str {
        match self {
            TorqueLaw::BangBang { .. } => "bang_bang",
            TorqueLaw::Table { .. } => "table",
            TorqueLaw::Pd { .. } => "pd",
        }
    }

    /// τ at (t, θ, ω). At a corner the value is the right-hand limit (the piece that
    /// starts there), except after the last time of a table, where it is 0.
    pub fn value(&self, t: f64, theta: f64, omega: f64) -> f64 {
        match self {
            TorqueLaw::Pd {
                target_angle,
                stiffness,
                damping,
            } => -stiffness * (theta - target_angle) - damping * omega,
            _ => self.piece_value(self.piece_index(t), t),
        }
    }

    /// τ at t on the smooth piece that contains `inside` (any time strictly between two
    /// breakpoints): the formula of that piece, extended to t. This is what an integrator
    /// stepping between two breakpoints must see at the ends of its interval (one-sided
    /// limits), and beyond them for methods that evaluate past the step end.
    pub fn value_on_piece(&self, inside: f64, t: f64, theta: f64, omega: f64) -> f64 {
        match self {
            TorqueLaw::Pd { .. } => self.value(t, theta, omega),
            _ => self.piece_value(self.piece_index(inside), t),
        }
    }

    /// (∂τ/∂θ, ∂τ/∂ω); the time-driven laws depend on neither.
    pub fn gradient(&self) -> (f64, f64) {
        match self {
            TorqueLaw::Pd {
                stiffness, damping, ..
            } => (-stiffness, -damping),
            _ => (0.0, 0.0),
        }
    }

    /// The corners of τ(t) (where the right-hand side is not smooth), increasing.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            TorqueLaw::BangBang { switch_time, .. } => {
                vec![0.0, *switch_time, 2.0 * switch_time]
            }
            TorqueLaw::Table { times, .. } => times.to_vec(),
            TorqueLaw::Pd { .. } => Vec::new(),
        }
    }

    /// Index of the piece containing t: 0 before the first breakpoint, k after the k-th.
    fn piece_index(&self, t: f64) -> usize {
        self.breakpoints().iter().filter(|&&b| b <= t).count()
    }

    /// The formula of piece `k` at t (time-driven laws).
    fn piece_value(&self, k: usize, t: f64) -> f64 {
        match self {
            TorqueLaw::BangBang { magnitude, .. } => match k {
                1 => *magnitude,
                2 => -magnitude,
                _ => 0.0,
            },
            TorqueLaw::Table { times, values } => {
                if k == 0 || k >= times.len() {
                    return 0.0;
                }
                let (t0, t1) = (times[k - 1], times[k]);
                let (v0, v1) = (values[k - 1], values[k]);
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            }
            TorqueLaw::Pd { .. } => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_vanishes_outside() {
        let law = TorqueLaw::Table {
            times: Cow::Borrowed(&[1.0, 2.0, 4.0]),
            values: Cow::Borrowed(&[1.0, 3.0, -1.0]),
        };
        assert_eq!(law.value(0.5, 0.0, 0.0), 0.0);
        assert_eq!(law.value(1.5, 0.0, 0.0), 2.0);
        assert_eq!(law.value(3.0, 0.0, 0.0), 1.0);
        assert_eq!(law.value(4.0, 0.0, 0.0), 0.0);
        // One-sided limits at the corners.
        assert_eq!(law.value_on_piece(3.9, 4.0, 0.0, 0.0), -1.0);
        assert_eq!(law.value_on_piece(0.5, 1.0, 0.0, 0.0), 0.0);
        assert_eq!(law.value_on_piece(1.5, 1.0, 0.0, 0.0), 1.0);
    }

    #[test]
    fn bang_bang_sides_and_pd_gradient() {
        let law = TorqueLaw::BangBang {
            magnitude: 2.0,
            switch_time: 3.0,
        };
        assert_eq!(law.value(3.0, 0.0, 0.0), -2.0);
        assert_eq!(law.value_on_piece(1.0, 3.0, 0.0, 0.0), 2.0);
        assert_eq!(law.value(-1.0, 0.0, 0.0), 0.0);
        let pd = TorqueLaw::Pd {
            target_angle: 1.0,
            stiffness: 4.0,
            damping: 0.5,
        };
        assert_eq!(pd.value(0.0, 0.5, 2.0), -4.0 * -0.5 - 1.0);
        assert_eq!(pd.gradient(), (-4.0, -0.5));
        assert!(pd.breakpoints().is_empty());
    }
}
