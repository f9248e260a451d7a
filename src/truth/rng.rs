//! A small counter-based random source for the truth's Monte Carlo.
//!
//! Why counter-based: every pixel's samples must be the same whatever the
//! thread or tile that draws them (so a render is reproducible across core
//! counts), and two seeds must give independent streams (the noise estimate
//! compares two renders). A SplitMix64 stream seeded from (seed, pixel)
//! does both with no state shared between threads and no crate.

pub struct Rng {
    state: u64,
    /// Values handed out before the stream's own (a stratified point), last first.
    preset: [f64; 2],
    pending: u8,
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream of pixel (or other key) `key` under `seed`.
    pub fn new(seed: u64, key: u64) -> Rng {
        Rng {
            state: mix(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ mix(key.wrapping_add(0x632b_e59b_d9b4_e019))),
            preset: [0.0; 2],
            pending: 0,
        }
    }

    /// The stream of `key` under `seed` whose first two [`Rng::next_f64`]
    /// values are `point` (a stratified sample for the first lobe drawn).
    pub fn with_point(seed: u64, key: u64, point: [f64; 2]) -> Rng {
        Rng { preset: [point[1], point[0]], pending: 2, ..Rng::new(seed, key) }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix(self.state)
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        if self.pending > 0 {
            self.pending -= 1;
            return self.preset[self.pending as usize];
        }
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Radical inverse of `i` in `base` (van der Corput): Halton's coordinates.
pub fn radical_inverse(mut i: u64, base: u64) -> f64 {
    let (mut inv, mut f) = (0.0, 1.0 / base as f64);
    while i > 0 {
        inv += (i % base) as f64 * f;
        i /= base;
        f /= base as f64;
    }
    inv
}

/// Sample `j` of a Halton (2, 3) sequence under a Cranley–Patterson
/// rotation by `shift`: every prefix is stratified over the unit square,
/// and each rotation is uniformly random, so two independently rotated
/// sequences give two independent unbiased estimates (randomised QMC).
pub fn halton_point(j: u64, shift: [f64; 2]) -> [f64; 2] {
    [(radical_inverse(j, 2) + shift[0]).fract(), (radical_inverse(j, 3) + shift[1]).fract()]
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

    #[test]
    fn halton_prefixes_are_stratified_and_the_preset_comes_first() {
        assert_eq!((radical_inverse(1, 2), radical_inverse(2, 2), radical_inverse(3, 2)), (0.5, 0.25, 0.75));
        assert!((radical_inverse(5, 3) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-12);
        // 64 points of the rotated sequence spread evenly over the quadrants.
        let shift = [0.3, 0.7];
        let mut cells = [0u32; 4];
        for j in 0..64 {
            let p = halton_point(j, shift);
            cells[(p[0] * 2.0) as usize * 2 + (p[1] * 2.0) as usize] += 1;
        }
        // Each gets 16 ± 3; independent random points stray by ±7 (2σ), and a constant point fails.
        assert!(cells.iter().all(|&c| (13..=19).contains(&c)), "{cells:?}");
        let mut r = Rng::with_point(1, 2, [0.25, 0.5]);
        assert_eq!((r.next_f64(), r.next_f64()), (0.25, 0.5));
        assert_ne!(r.next_f64(), 0.25);
    }
}
