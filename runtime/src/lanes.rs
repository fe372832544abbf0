//! Several states evaluated at once: [`Lanes`], `LANES` f64 values operated on lane by
//! lane, so that one pass of a generated program evaluates it at `LANES` states.
//!
//! Each operation is the scalar IEEE operation applied to every lane, in the program's
//! order: lane l of a result is bit for bit what the scalar program gives at state l (the
//! compiler turns the lane loops into packed instructions, two or four values at a time).
//! What uses it: the CSV rows of `kanegen simulate` ([`crate::rows`], [`crate::RowLanes`]),
//! whose polynomials were half the process's work on the Kane 1987 beam.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// How many states one pass evaluates: four (two packed instructions of two on the
/// baseline x86-64, one of four with AVX).
pub const LANES: usize = 4;
const _: () = assert!(
    LANES == 4,
    "the operations below are written out for four lanes"
);

/// `LANES` f64 values, one per state; arithmetic lane by lane.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Lanes(pub [f64; LANES]);

impl Lanes {
    /// Every lane 0.
    pub const ZERO: Lanes = Lanes([0.0; LANES]);

    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Lanes {
        Lanes([x; LANES])
    }

    /// Lane l of `states[l][k]`: entry k of each of the states, packed.
    #[inline]
    pub fn gather(states: [&[f64]; LANES], k: usize) -> Lanes {
        Lanes(states.map(|s| s[k]))
    }

    /// `f64::sin` of every lane.
    #[inline]
    pub fn sin(self) -> Lanes {
        Lanes(self.0.map(f64::sin))
    }

    /// `f64::cos` of every lane.
    #[inline]
    pub fn cos(self) -> Lanes {
        Lanes(self.0.map(f64::cos))
    }

    /// `f64::sqrt` of every lane.
    #[inline(always)]
    pub fn sqrt(self) -> Lanes {
        Lanes(self.0.map(f64::sqrt))
    }

    /// `f64::powi` of every lane.
    #[inline]
    pub fn powi(self, n: i32) -> Lanes {
        Lanes(self.0.map(|x| x.powi(n)))
    }
}

// Written out lane by lane (not `array::from_fn`): the generated lane programs have
// thousands of these operations, and plain element expressions are what the compiler
// inlines and packs cheapest (the closures cost seconds of compile time per model).
macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                let (a, b) = (self.0, o.0);
                Lanes([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tr<f64> for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: f64) -> Lanes {
                let a = self.0;
                Lanes([a[0] $op o, a[1] $op o, a[2] $op o, a[3] $op o])
            }
        }
        impl $tr<Lanes> for f64 {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                let b = o.0;
                Lanes([self $op b[0], self $op b[1], self $op b[2], self $op b[3]])
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        let a = self.0;
        Lanes([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl From<f64> for Lanes {
    /// Every lane `x` ([`Lanes::splat`]).
    #[inline(always)]
    fn from(x: f64) -> Lanes {
        Lanes::splat(x)
    }
}

/// A number a generated program evaluates with: `f64` for one state, [`Lanes`] for
/// [`LANES`] states at once. Generated programs are written once, generic over it (numbers
/// enter as `T::from(x)`), and every operation is the scalar IEEE one in every lane, so a
/// lane is bit for bit the one-state result.
pub trait Value:
    Copy
    + From<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// `f64::powi`.
    fn powi(self, n: i32) -> Self;
    /// `f64::sin`.
    fn sin(self) -> Self;
    /// `f64::cos`.
    fn cos(self) -> Self;
}

impl Value for f64 {
    #[inline(always)]
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
    #[inline(always)]
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> f64 {
        f64::cos(self)
    }
}

impl Value for Lanes {
    #[inline(always)]
    fn powi(self, n: i32) -> Lanes {
        Lanes::powi(self, n)
    }
    #[inline(always)]
    fn sin(self) -> Lanes {
        Lanes::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Lanes {
        Lanes::cos(self)
    }
}

impl crate::linalg::Entry for Lanes {
    type Pivots = [bool; LANES];
    const ALL: [bool; LANES] = [true; LANES];
    #[inline(always)]
    fn keep(self, mut pivots: [bool; LANES]) -> Option<[bool; LANES]> {
        for (p, &d) in pivots.iter_mut().zip(&self.0) {
            if d.is_nan() || d <= 0.0 {
                *p = false;
            }
        }
        pivots.contains(&true).then_some(pivots)
    }
    #[inline(always)]
    fn inv_sqrt(self) -> Lanes {
        1.0 / self.sqrt()
    }
}

/// Overwrite `b` with M⁻¹ b in every lane where M (N × N, column-major, lower triangle
/// read) is positive definite, by [`crate::linalg`]'s Cholesky factorization and triangular
/// solves over lanes (so a lane's result is bit for bit the one-matrix solve). `m` is
/// overwritten by the factor. Lane l of the result is `false` where a pivot was not
/// positive (or NaN): that lane of `b` is then meaningless and the caller solves it another
/// way.
pub fn cholesky_solve<const N: usize>(m: &mut [Lanes], b: &mut [Lanes]) -> [bool; LANES] {
    let (cols, _) = m.as_chunks_mut::<N>();
    let c = <&mut [[Lanes; N]; N]>::try_from(&mut cols[..N]).expect("M is N × N");
    let x = <&mut [Lanes; N]>::try_from(&mut b[..N]).expect("b has N entries");
    let Some(ok) = crate::linalg::factor_columns(c) else {
        return [false; LANES];
    };
    crate::linalg::solve_columns(c, x);
    ok
}

/// [`cholesky_solve`] for an n known at run time: the fixed sizes up to 16, beyond them the
/// same operations over slices (as [`crate::linalg`] does).
pub fn cholesky_solve_n(m: &mut [Lanes], n: usize, b: &mut [Lanes]) -> [bool; LANES] {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match n {
                $($n => cholesky_solve::<$n>(m, b),)*
                _ => match crate::linalg::factor_slices(m, n) {
                    Some(ok) => {
                        crate::linalg::solve_slices(m, n, b);
                        ok
                    }
                    None => [false; LANES],
                },
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeded(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// A = B Bᵀ + shift I, column-major.
    fn spd(n: usize, shift: f64, rand: &mut impl FnMut() -> f64) -> Vec<f64> {
        let b: Vec<f64> = (0..n * n).map(|_| rand()).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i + j * n] = (0..n).map(|k| b[i + k * n] * b[j + k * n]).sum::<f64>()
                    + if i == j { shift } else { 0.0 };
            }
        }
        a
    }

    fn check<const N: usize>() {
        let mut rand = seeded(99 + N as u64);
        // Lane 2 indefinite (a negative shift well beyond B Bᵀ's small eigenvalues).
        let mats: Vec<Vec<f64>> = (0..LANES)
            .map(|l| spd(N, if l == 2 && N > 1 { -10.0 } else { 0.5 }, &mut rand))
            .collect();
        let rhs: Vec<Vec<f64>> = (0..LANES)
            .map(|_| (0..N).map(|_| rand()).collect())
            .collect();
        let mut m: Vec<Lanes> = (0..N * N)
            .map(|k| Lanes(std::array::from_fn(|l| mats[l][k])))
            .collect();
        let mut b: Vec<Lanes> = (0..N)
            .map(|k| Lanes(std::array::from_fn(|l| rhs[l][k])))
            .collect();
        let ok = cholesky_solve::<N>(&mut m, &mut b);
        for l in 0..LANES {
            let mut f = mats[l].clone();
            let mut x = rhs[l].clone();
            let scalar_ok = crate::linalg::cholesky_in_place(&mut f, N);
            assert_eq!(ok[l], scalar_ok, "N {N} lane {l}");
            if scalar_ok {
                crate::linalg::cholesky_solve(&f, N, &mut x);
                for k in 0..N {
                    assert_eq!(
                        b[k].0[l].to_bits(),
                        x[k].to_bits(),
                        "N {N} lane {l} entry {k}"
                    );
                }
                // And it solves: M x = rhs to rounding.
                for i in 0..N {
                    let r: f64 = (0..N).map(|j| mats[l][i + j * N] * x[j]).sum::<f64>() - rhs[l][i];
                    assert!(r.abs() < 1e-10, "N {N} lane {l} residual {r}");
                }
            }
        }
        assert!(N == 1 || !ok[2], "the indefinite lane must be reported");
        // The run-time-size entry point gives the same bits.
        let mut m2: Vec<Lanes> = (0..N * N)
            .map(|k| Lanes(std::array::from_fn(|l| mats[l][k])))
            .collect();
        let mut b2: Vec<Lanes> = (0..N)
            .map(|k| Lanes(std::array::from_fn(|l| rhs[l][k])))
            .collect();
        assert_eq!(cholesky_solve_n(&mut m2, N, &mut b2), ok);
        for k in 0..N {
            for l in (0..LANES).filter(|&l| ok[l]) {
                assert_eq!(b2[k].0[l].to_bits(), b[k].0[l].to_bits());
            }
        }
    }

    #[test]
    fn lane_cholesky_is_the_scalar_one_bit_for_bit_and_flags_indefinite_lanes() {
        check::<1>();
        check::<2>();
        check::<5>();
        check::<8>();
        check::<13>();
        check::<16>();
        check::<20>();
    }

    #[test]
    fn lane_arithmetic_is_scalar_arithmetic_per_lane() {
        let a = Lanes([1.5, -2.0, 3.25, 1e-300]);
        let b = Lanes([0.1, 7.0, -0.3, 1e10]);
        let r =
            (a * b - 2.0 * a + b / a) / 3.0 - (-a) + a.powi(3) * b.sin() - b.cos() + (b * b).sqrt();
        for l in 0..LANES {
            let (x, y) = (a.0[l], b.0[l]);
            let s = (x * y - 2.0 * x + y / x) / 3.0 - (-x) + x.powi(3) * y.sin() - y.cos()
                + (y * y).sqrt();
            assert_eq!(r.0[l].to_bits(), s.to_bits(), "lane {l}");
        }
    }
}
