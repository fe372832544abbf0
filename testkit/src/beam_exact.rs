//! Exact natural frequencies of an Euler–Bernoulli cantilever carrying a point mass at its
//! free end — the independent evidence the tip-mass terms of a beam-like panel are checked
//! against (issue 25).
//!
//! With ω = λ² √(EI/(m L⁴)) (m the mass per length, L the length) and μ = M/(m L) the tip
//! mass over the beam's mass, the clamped–free beam with a point mass M at x = L has the
//! frequency equation
//!
//! 1 + cos λ cosh λ + μ λ (cos λ sinh λ − sin λ cosh λ) = 0,
//!
//! solved here by scanning λ and bisecting each sign change to rounding. Divided by cosh λ
//! (so that nothing overflows): sech λ + cos λ + μ λ (cos λ tanh λ − sin λ).

use kanegen_runtime::analysis::beam::scan_roots;

/// The frequency function divided by cosh λ (same roots).
fn characteristic(mu: f64, l: f64) -> f64 {
    1.0 / l.cosh() + l.cos() + mu * l * (l.cos() * l.tanh() - l.sin())
}

/// The first `count` roots λ₁ < λ₂ < … of the frequency equation for the mass ratio
/// `mu` ≥ 0.
///
/// # Panics
/// For a negative or non-finite `mu` (a test setup error).
/// The roots are [`scan_roots`]'s (the scan of the rotating-beam reference).
pub fn tip_mass_roots(mu: f64, count: usize) -> Vec<f64> {
    assert!(mu.is_finite() && mu >= 0.0, "mass ratio {mu}");
    // Consecutive roots are about π apart, and the first lies within 1 % below Rayleigh's
    // (3/(μ + 33/140))^{1/4}, above the step for μ up to ~10⁹: a scan in steps of 1e-3
    // cannot jump over a pair of roots.
    let roots = scan_roots(|l| characteristic(mu, l), (1e-3, 1e-3, 1e4), count);
    assert_eq!(roots.len(), count, "mass ratio {mu}: roots below 1e4");
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_tip_mass_gives_the_cantilever_roots() {
        // The classical clamped–free values (e.g. Blevins, table 8-1).
        let r = tip_mass_roots(0.0, 3);
        for (got, want) in r.iter().zip([1.8751040687, 4.6940911330, 7.8547574382]) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }

    #[test]
    fn a_heavy_tip_mass_gives_the_spring_mass_and_the_clamped_pinned_roots() {
        let mu = 1e4;
        let r = tip_mass_roots(mu, 3);
        // The mass on the beam's tip stiffness 3EI/L³, with a third (33/140) of the beam's
        // mass added (Rayleigh): λ₁⁴ = 3/(μ + 33/140), exact as μ → ∞.
        let rayleigh = (3.0 / (mu + 33.0 / 140.0)).powf(0.25);
        assert!(
            (r[0] - rayleigh).abs() < 1e-6 * rayleigh,
            "{} vs {rayleigh}",
            r[0]
        );
        // The tip then hardly moves: the next modes tend to the clamped–pinned beam's,
        // tan λ = tanh λ.
        for (got, want) in r[1..].iter().zip([3.9266023120, 7.0685827500]) {
            assert!((got - want).abs() < 1e-3, "{got} vs {want}");
        }
    }

    #[test]
    fn rayleigh_bounds_the_first_root_from_above() {
        // Rayleigh's quotient with the static deflection shape is an upper bound, close
        // for every mass ratio (within 1 % at μ = 0: 1.8751 against 1.8888).
        for mu in [0.0, 0.1, 0.5, 1.0, 2.0, 10.0] {
            let r = tip_mass_roots(mu, 1)[0];
            let bound = (3.0 / (mu + 33.0 / 140.0)).powf(0.25);
            assert!(r <= bound * (1.0 + 1e-12), "mu {mu}: {r} > {bound}");
            assert!(r > 0.99 * bound, "mu {mu}: {r} vs {bound}");
        }
        // The roots fall as the tip mass grows.
        let first: Vec<f64> = [0.0, 0.5, 1.0, 2.0]
            .iter()
            .map(|&mu| tip_mass_roots(mu, 1)[0])
            .collect();
        assert!(first.windows(2).all(|w| w[1] < w[0]), "{first:?}");
    }
}
