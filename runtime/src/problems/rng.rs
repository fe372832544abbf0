//! The seeded random generator every test and bench uses for random states.

/// A small deterministic generator (PCG-style LCG) for random states.
pub struct Lcg(u64);

impl Lcg {
    /// A generator seeded with `seed` (the same seed gives the same sequence everywhere).
    pub fn new(seed: u64) -> Self {
        let mut g = Lcg(seed ^ 0x9e37_79b9_7f4a_7c15);
        g.next_u64();
        g
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.0
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in [−m, m).
    pub fn sym(&mut self, m: f64) -> f64 {
        m * (2.0 * self.unit() - 1.0)
    }

    /// Magnitude uniform in [lo, hi), random sign.
    pub fn signed(&mut self, lo: f64, hi: f64) -> f64 {
        let m = self.range(lo, hi);
        if self.next_u64() >> 63 == 0 { m } else { -m }
    }
}
