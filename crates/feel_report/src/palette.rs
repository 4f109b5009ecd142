//! The colours of every figure and of `feel view`: series in the Okabe–Ito
//! palette (distinguishable with the common colour-vision deficiencies),
//! magnitudes on ColorBrewer's single-hue "Blues" (the paper's Fig. 7).

/// Okabe–Ito: orange, blue, bluish green, reddish purple, vermillion, sky blue, black.
const OKABE_ITO: [(u8, u8, u8); 7] = [
    (0xE6, 0x9F, 0x00),
    (0x00, 0x72, 0xB2),
    (0x00, 0x9E, 0x73),
    (0xCC, 0x79, 0xA7),
    (0xD5, 0x5E, 0x00),
    (0x56, 0xB4, 0xE9),
    (0x00, 0x00, 0x00),
];

/// ColorBrewer "Blues", white to dark blue.
const BLUES: [(u8, u8, u8); 9] = [
    (0xf7, 0xfb, 0xff),
    (0xde, 0xeb, 0xf7),
    (0xc6, 0xdb, 0xef),
    (0x9e, 0xca, 0xe1),
    (0x6b, 0xae, 0xd6),
    (0x42, 0x92, 0xc6),
    (0x21, 0x71, 0xb5),
    (0x08, 0x51, 0x9c),
    (0x08, 0x30, 0x6b),
];

/// The colour of series `i` (a policy by its rank, a class by its index).
pub fn series(i: usize) -> (u8, u8, u8) {
    OKABE_ITO[i % OKABE_ITO.len()]
}

/// The blue scale at `t` in [0, 1] (NaN: the lightest).
pub fn blues(t: f64) -> (u8, u8, u8) {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (BLUES.len() - 1) as f64;
    let i = (x.floor() as usize).min(BLUES.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (BLUES[i], BLUES[i + 1]);
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
