//! A small counter-based random source for the truth's Monte Carlo.
//!
//! Why counter-based: every pixel's samples must be the same whatever the
//! thread or tile that draws them (so a render is reproducible across core
//! counts), and two seeds must give independent streams (the noise estimate
//! compares two renders). A SplitMix64 stream seeded from (seed, pixel)
//! does both with no state shared between threads and no crate.

pub struct Rng(u64);

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream of pixel (or other key) `key` under `seed`.
    pub fn new(seed: u64, key: u64) -> Rng {
        Rng(mix(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ mix(key.wrapping_add(0x632b_e59b_d9b4_e019))))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix(self.0)
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mean_and_independent_seeds() {
        let n = 20_000;
        let mut a = Rng::new(1, 5);
        let mut b = Rng::new(2, 5);
        let (mut sa, mut sab) = (0.0, 0.0);
        for _ in 0..n {
            let (x, y) = (a.next_f64(), b.next_f64());
            assert!((0.0..1.0).contains(&x));
            sa += x;
            sab += (x - 0.5) * (y - 0.5);
        }
        // Mean 1/2 within 4σ (σ = 1/√(12n)); correlation near 0 (σ = 1/(12√n)).
        assert!((sa / n as f64 - 0.5).abs() < 4.0 / (12.0 * n as f64).sqrt());
        assert!((sab / n as f64).abs() < 4.0 / (12.0 * (n as f64).sqrt()));
        // Negative control: the same seed and key repeat exactly.
        assert_eq!(Rng::new(3, 9).next_u64(), Rng::new(3, 9).next_u64());
        assert_ne!(Rng::new(3, 9).next_u64(), Rng::new(4, 9).next_u64());
    }
}
