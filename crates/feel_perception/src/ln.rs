//! Natural logarithms of many values at once, bit for bit those of
//! `libm::log` (FreeBSD's `e_log.c`): the positive normal finite values take
//! its argument reduction and polynomial as straight-line arithmetic the
//! compiler vectorises, the others (0, subnormals, negatives, infinities,
//! NaN) its own code.

// e_log.c's constants, by their bits.

const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);

/// `libm::log` of a positive normal finite `x`, without its branches (for
/// `x = 1` the arithmetic gives its +0 too).
#[inline(always)]
fn ln_normal(x: f64) -> f64 {
    let bits = x.to_bits();
    // High word, shifted so that the exponent of [√2/2, √2) is 0x3ff.
    let high = (bits >> 32) + (0x3ff0_0000 - 0x3fe6_a09e);
    // Within ±1100: an i32, whose conversion vectorises.
    let k = (high >> 20) as i32 - 0x3ff;
    let high = (high & 0x000f_ffff) + 0x3fe6_a09e;
    let x = f64::from_bits((high << 32) | (bits & 0xffff_ffff));
    let f = x - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    let dk = k as f64;
    s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI
}

/// True unless `x` is positive, normal and finite.
#[inline(always)]
fn special(x: f64) -> bool {
    let high = (x.to_bits() >> 32) as u32;
    high.wrapping_sub(0x0010_0000) >= 0x7ff0_0000 - 0x0010_0000
}

/// `out[i] = libm::log(values[i])`, bit for bit; `out` is resized to fit.
/// Eight values at a time through [`ln_lanes`] (the last few padded with
/// 1). With the `avx2` feature, built for AVX2 and AVX-512 as well and
/// chosen at run time: the same operations on each value.
#[cfg_attr(feature = "avx2", multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2")))]
pub fn ln_into(values: &[f64], out: &mut Vec<f64>) {
    ln_into_baseline(values, out);
}

/// `libm::log` of each of `N` values, bit for bit: e_log.c's reduction and
/// polynomial for the positive normal finite ones, libm itself for the
/// others. Inlined, so that a caller built for AVX2 or AVX-512 runs it `N`
/// wide.
#[inline(always)]
pub fn ln_lanes<const N: usize>(values: &[f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for (o, &x) in out.iter_mut().zip(values) {
        *o = ln_normal(x);
    }
    if values.iter().any(|&x| special(x)) {
        for (o, &x) in out.iter_mut().zip(values) {
            if special(x) {
                *o = libm::log(x);
            }
        }
    }
    out
}

#[inline(always)]
fn ln_into_baseline(values: &[f64], out: &mut Vec<f64>) {
    out.clear();
    let mut chunks = values.chunks_exact(8);
    for chunk in &mut chunks {
        out.extend_from_slice(&ln_lanes::<8>(chunk.try_into().expect("chunks of 8")));
    }
    let rest = chunks.remainder();
    if !rest.is_empty() {
        let mut lanes = [1.0; 8];
        lanes[..rest.len()].copy_from_slice(rest);
        out.extend_from_slice(&ln_lanes(&lanes)[..rest.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Both builds (the one this machine runs, and the baseline one) give
    /// libm's bits.
    fn same(values: &[f64]) -> Result<(), TestCaseError> {
        let (mut out, mut baseline) = (Vec::new(), Vec::new());
        ln_into(values, &mut out);
        ln_into_baseline(values, &mut baseline);
        for ((&x, &y), &b) in values.iter().zip(&out).zip(&baseline) {
            prop_assert_eq!(y.to_bits(), libm::log(x).to_bits(), "ln({:e}) = {:e}", x, y);
            prop_assert_eq!(b.to_bits(), libm::log(x).to_bits(), "baseline ln({:e}) = {:e}", x, b);
        }
        Ok(())
    }

    #[test]
    fn special_and_edge_values_match_libm() {
        let edges = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            5e-324,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            std::f64::consts::SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
            f64::from_bits(1.0f64.to_bits() - 1),
            f64::from_bits(1.0f64.to_bits() + 1),
            f64::from_bits(0x3fe6_a09e_0000_0000),
            f64::from_bits(0x3fe6_a09d_ffff_ffff),
            1e-300,
            1e300,
            0.5,
            2.0,
        ];
        same(&edges).unwrap();
    }

    #[test]
    fn a_million_spread_values_match_libm() {
        // Bit patterns spread over every exponent, positive and negative.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let values: Vec<f64> = (0..1_000_000)
            .map(|_| {
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                f64::from_bits(state)
            })
            .collect();
        same(&values).unwrap();
    }

    proptest! {
        #[test]
        fn every_double_matches_libm(bits in proptest::collection::vec(any::<u64>(), 1..64)) {
            let values: Vec<f64> = bits.iter().map(|&b| f64::from_bits(b)).collect();
            same(&values)?;
        }

        #[test]
        fn probabilities_match_libm(values in proptest::collection::vec(0.0..=1.0f64, 1..64)) {
            same(&values)?;
        }
    }
}
