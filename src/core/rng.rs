//! Seeded random numbers: every random path takes an explicit seed so that
//! the same config reproduces the same artifact.
use rand::SeedableRng;

/// The project's generator: ChaCha8, portable and reproducible across
/// platforms and crate versions of the same major release.
pub type Rng = rand_chacha::ChaCha8Rng;

/// A generator for `seed`, decorrelated per `stream` (e.g. realisation,
/// thread block or case index) by hashing both into the 256-bit key.
pub fn seeded(seed: u64, stream: u64) -> Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&stream.to_le_bytes());
    key[16..24].copy_from_slice(&0x9E37_79B9_7F4A_7C15u64.to_le_bytes());
    Rng::from_seed(key)
}

/// Uniform f64 in [0, 1) from 53 random bits.
pub fn uniform(rng: &mut Rng) -> f64 {
    use rand::Rng as _;
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal deviate (Box-Muller, one of the pair).
pub fn normal(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - uniform(rng); // (0, 1]
    let u2 = uniform(rng);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproducible_and_stream_separated() {
        let a: Vec<f64> = (0..4).map({ let mut r = seeded(7, 0); move |_| uniform(&mut r) }).collect();
        let b: Vec<f64> = (0..4).map({ let mut r = seeded(7, 0); move |_| uniform(&mut r) }).collect();
        let c: Vec<f64> = (0..4).map({ let mut r = seeded(7, 1); move |_| uniform(&mut r) }).collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn normal_moments() {
        let mut r = seeded(1, 2);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| normal(&mut r)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the variance
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "var {var}");
    }
}
