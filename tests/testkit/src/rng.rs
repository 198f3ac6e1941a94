//! Seeded generators: a seed in, the same sequence out on every run and machine.
//!
//! Each is named for its algorithm and keeps it exactly: the tests that draw from one were
//! tuned and measured on its sequence, so a change of algorithm would change their data.
//! None of them is for anything but tests (the simulator and the game have their own).

/// Marsaglia's xorshift64* (Vigna's multiplied variant: shifts 12, 25, 27, then times
/// 0x2545_F491_4F6C_DD1D): the tracker's geometry and track tests and the host's link tests.
#[derive(Debug, Clone)]
pub struct XorShift64Star(u64);

impl XorShift64Star {
    /// A generator whose whole sequence follows from `seed` (0, xorshift's fixed point, is taken as 1).
    pub const fn new(seed: u64) -> Self {
        XorShift64Star(if seed == 0 { 1 } else { seed })
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1), from the top 53 bits of one draw.
    pub fn uniform(&mut self) -> f64 {
        unit(self.next_u64())
    }

    /// Uniform in [a, b), from one draw.
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Standard normal (Box-Muller, cosine branch), from two draws.
    pub fn gauss(&mut self) -> f64 {
        gauss(|| self.next_u64())
    }

    /// In 0..n (`n` > 0; the remainder of one draw, so very slightly biased for large `n`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// True with probability `p` (one draw, as [`Self::uniform`] `<= p`).
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() <= p
    }
}

/// Marsaglia's xorshift64 (shifts 13, 7, 17; the state is the output): the tracker's
/// track-table unit tests and its truth-corner noise.
#[derive(Debug, Clone)]
pub struct XorShift64(u64);

impl XorShift64 {
    /// A generator whose whole sequence follows from `seed` (0, xorshift's fixed point, is taken as 1).
    pub const fn new(seed: u64) -> Self {
        XorShift64(if seed == 0 { 1 } else { seed })
    }

    /// The next 64 random bits (the new state).
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Standard normal (Box-Muller, cosine branch), from two draws.
    pub fn gauss(&mut self) -> f64 {
        gauss(|| self.next_u64())
    }

    /// In 0..n (`n` > 0; the remainder of one draw).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// Marsaglia's 32-bit xorshift (shifts 13, 17, 5; the state is the output): noise images.
#[derive(Debug, Clone)]
pub struct XorShift32(u32);

impl XorShift32 {
    /// A generator whose whole sequence follows from `seed` (0, xorshift's fixed point, is taken as 1).
    pub const fn new(seed: u32) -> Self {
        XorShift32(if seed == 0 { 1 } else { seed })
    }

    /// The next 32 random bits (the new state).
    pub fn next_u32(&mut self) -> u32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        self.0
    }
}

/// Uniform in [0, 1) from the top 53 of 64 random bits.
fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 / (1u64 << 53) as f64
}

/// Box-Muller's cosine branch on two uniforms from `next` (the first kept off zero).
fn gauss(mut next: impl FnMut() -> u64) -> f64 {
    let u1 = unit(next()).max(1e-300);
    let u2 = unit(next());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    // The first draws of each generator, as the tests' own copies produced them before
    // they moved here: a change of any constant or shift shows here first.
    #[test]
    fn sequences_are_the_ones_the_tests_were_measured_on() {
        let mut a = XorShift64Star::new(7);
        let got: Vec<u64> = (0..3).map(|_| a.next_u64()).collect();
        assert_eq!(got, XORSHIFT64STAR_7);
        let mut b = XorShift64::new(0x9E37_79B9_7F4A_7C15);
        let got: Vec<u64> = (0..3).map(|_| b.next_u64()).collect();
        assert_eq!(got, XORSHIFT64_9E37);
        let mut c = XorShift32::new(12345);
        let got: Vec<u32> = (0..3).map(|_| c.next_u32()).collect();
        assert_eq!(got, XORSHIFT32_12345);
    }

    #[test]
    fn zero_seeds_do_not_stick_at_zero() {
        assert_ne!(XorShift64Star::new(0).next_u64(), 0);
        assert_ne!(XorShift64::new(0).next_u64(), 0);
        assert_ne!(XorShift32::new(0).next_u32(), 0);
    }

    #[test]
    fn uniform_range_and_gauss_stay_in_bounds() {
        let mut r = XorShift64Star::new(3);
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            let x = r.range(-2.0, 5.0);
            assert!((-2.0..5.0).contains(&x));
            assert!(r.below(13) < 13);
            sum += r.gauss();
        }
        assert!((sum / 10_000.0).abs() < 0.05, "mean {}", sum / 10_000.0);
    }

    const XORSHIFT64STAR_7: [u64; 3] = [
        0xd1fb_af7f_728d_2eae,
        0xeda4_6c77_629d_a6ae,
        0x16df_9d6a_c76b_d322,
    ];
    const XORSHIFT64_9E37: [u64; 3] = [
        0xdc1b_77ae_0bf3_4dad,
        0x64f0_eeb9_026e_6076,
        0x7b07_ce91_e590_6136,
    ];
    const XORSHIFT32_12345: [u32; 3] = [0xc6e5_747a, 0x652a_09af, 0xa7e0_8fa0];
}
