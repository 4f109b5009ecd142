//! Portable random draws: only integer and IEEE-exact float operations, so a
//! seed gives the same numbers on every machine.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Which of the simulator's independent random streams.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Stream {
    /// Drawn once per session: object placement.
    Session = 0,
    /// Drawn once per contact: where the fingers land, threshold variation.
    Contact = 1,
    /// Drawn per sample: sensor noise.
    Sample = 2,
}

/// splitmix64 finaliser: a stable 64-bit mix.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A random stream for (seed, object, session, stream).
pub(crate) fn stream(seed: u64, object: usize, session: u32, which: Stream) -> Noise {
    let key = mix(mix(mix(seed) ^ object as u64) ^ u64::from(session));
    let mut rng = ChaCha8Rng::seed_from_u64(key);
    rng.set_stream(which as u64);
    Noise { rng }
}

/// A seeded source of uniform and approximately normal draws.
pub(crate) struct Noise {
    rng: ChaCha8Rng,
}

impl Noise {
    /// Uniform in [0, 1), with 53 bits of precision.
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal, approximated by the Irwin–Hall sum of twelve uniforms
    /// (bounded at ±6σ), which needs no transcendental functions.
    pub(crate) fn standard_normal(&mut self) -> f64 {
        let mut sum = 0.0;
        for _ in 0..12 {
            sum += self.uniform();
        }
        sum - 6.0
    }

    /// Normal with the given standard deviation, mean zero.
    pub(crate) fn normal(&mut self, sd: f64) -> f64 {
        sd * self.standard_normal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f64> = (0..4).map(|_| 0.0).collect();
        let mut s1 = stream(1, 2, 3, Stream::Sample);
        let mut s2 = stream(1, 2, 3, Stream::Sample);
        let mut s3 = stream(1, 2, 3, Stream::Contact);
        let x1: Vec<f64> = a.iter().map(|_| s1.uniform()).collect();
        let x2: Vec<f64> = a.iter().map(|_| s2.uniform()).collect();
        let x3: Vec<f64> = a.iter().map(|_| s3.uniform()).collect();
        assert_eq!(x1, x2);
        assert_ne!(x1, x3);
    }

    #[test]
    fn normal_has_unit_variance() {
        let mut s = stream(7, 0, 0, Stream::Sample);
        let n = 20_000;
        let draws: Vec<f64> = (0..n).map(|_| s.standard_normal()).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }
}
