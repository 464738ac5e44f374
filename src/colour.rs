//! Colour science in one place: the sRGB transfer curve (pictures are sRGB-encoded, shadows are
//! linear irradiance), luminance of linear RGB, CIE L*a*b* (D65) and the CIEDE2000 colour
//! difference. Every stage that decodes, encodes or compares colour calls these, so the curve
//! and the constants exist once.
//!
//! Constants: the sRGB curve and primaries of IEC 61966-2-1 (linear segment below 0.04045 encoded
//! / 0.0031308 linear), Rec. 709 luminance weights, the D65 white of the sRGB standard, and the
//! CIEDE2000 formula of Sharma, Wu and Dalal (2005), whose published test pairs the tests check.

/// sRGB-encoded value in [0, 1] → linear light in [0, 1].
pub fn srgb_to_linear(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light in [0, 1] → sRGB-encoded value in [0, 1].
pub fn linear_to_srgb(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// How a picture's 8-bit values map to linear light: the sRGB curve (pictures as cameras and
/// screens encode them) or a plain power `v^γ` (`Gamma(1.0)`: values taken as linear light).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transfer {
    Srgb,
    Gamma(f64),
}

impl Transfer {
    /// Encoded value in [0, 1] → linear light.
    pub fn decode(self, v: f64) -> f64 {
        match self {
            Transfer::Srgb => srgb_to_linear(v),
            Transfer::Gamma(g) => v.clamp(0.0, 1.0).powf(g),
        }
    }

    /// Linear light → encoded value in [0, 1] (the inverse of [`Transfer::decode`]).
    pub fn encode(self, v: f64) -> f64 {
        match self {
            Transfer::Srgb => linear_to_srgb(v),
            Transfer::Gamma(g) => v.clamp(0.0, 1.0).powf(1.0 / g),
        }
    }
}

impl std::str::FromStr for Transfer {
    type Err = String;

    /// `srgb` or a positive number γ (`1` = values are linear light), as `--gamma` takes it.
    fn from_str(text: &str) -> Result<Transfer, String> {
        let t = text.trim();
        if t.eq_ignore_ascii_case("srgb") {
            return Ok(Transfer::Srgb);
        }
        match t.parse::<f64>() {
            Ok(g) if g.is_finite() && g > 0.0 && g <= 10.0 => Ok(Transfer::Gamma(g)),
            _ => Err(format!(
                "{text:?} is neither srgb nor a number in (0, 10] (1 = values are linear light)"
            )),
        }
    }
}

impl std::fmt::Display for Transfer {
    /// `srgb`, or the power as a plain number (`1`, `2.2`): what [`str::parse`] reads back.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Transfer::Srgb => f.write_str("srgb"),
            Transfer::Gamma(g) => write!(f, "{g}"),
        }
    }
}

/// The slope d(encoded)/d(linear) of the sRGB curve at linear light `v` (the weight of an error
/// measured in encoded values, linearised at `v`): 12.92 on the linear segment, falling to
/// about 0.44 at white.
pub fn linear_to_srgb_slope(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92
    } else {
        1.055 / 2.4 * v.powf(1.0 / 2.4 - 1.0)
    }
}

/// The slope dL*/dY of [`lightness`] at relative luminance `y` (L* from 0 to 100): about 903
/// below y = 0.008856, 116/3 ≈ 38.7 at white.
pub fn lightness_slope(y: f64) -> f64 {
    const D: f64 = 6.0 / 29.0;
    let y = y.max(0.0);
    if y > D * D * D {
        116.0 / 3.0 * y.powf(-2.0 / 3.0)
    } else {
        116.0 / (3.0 * D * D)
    }
}

/// Luminance (relative, Y of CIE XYZ) of linear sRGB primaries, Rec. 709 weights.
pub fn luminance(rgb: [f64; 3]) -> f64 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// Linear sRGB → CIE XYZ (D65, Y of white = 1).
pub fn linear_to_xyz(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb;
    [
        0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b,
        0.212_672_9 * r + 0.715_152_2 * g + 0.072_175_0 * b,
        0.019_333_9 * r + 0.119_192_0 * g + 0.950_304_1 * b,
    ]
}

/// D65 white of the sRGB standard, Y = 1.
const WHITE: [f64; 3] = [0.950_47, 1.0, 1.088_83];

/// CIE L* of a relative luminance Y in [0, 1] (0 = black, 100 = white).
pub fn lightness(y: f64) -> f64 {
    116.0 * lab_f(y.max(0.0)) - 16.0
}

fn lab_f(t: f64) -> f64 {
    const D: f64 = 6.0 / 29.0;
    if t > D * D * D {
        t.cbrt()
    } else {
        t / (3.0 * D * D) + 4.0 / 29.0
    }
}

/// Linear sRGB → CIE L*a*b* under D65.
pub fn linear_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    let xyz = linear_to_xyz(rgb);
    let f = [0, 1, 2].map(|i| lab_f(xyz[i] / WHITE[i]));
    [
        116.0 * f[1] - 16.0,
        500.0 * (f[0] - f[1]),
        200.0 * (f[1] - f[2]),
    ]
}

/// The CIEDE2000 difference of two L*a*b* colours (k_L = k_C = k_H = 1).
pub fn ciede2000(lab1: [f64; 3], lab2: [f64; 3]) -> f64 {
    use std::f64::consts::PI;
    let [l1, a1, b1] = lab1;
    let [l2, a2, b2] = lab2;
    let c_mean = ((a1.hypot(b1)) + (a2.hypot(b2))) / 2.0;
    let c7 = c_mean.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
    let (a1p, a2p) = ((1.0 + g) * a1, (1.0 + g) * a2);
    let (c1p, c2p) = (a1p.hypot(b1), a2p.hypot(b2));
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            let h = b.atan2(a);
            if h < 0.0 { h + 2.0 * PI } else { h }
        }
    };
    let (h1p, h2p) = (hue(b1, a1p), hue(b2, a2p));
    let dl = l2 - l1;
    let dc = c2p - c1p;
    let dh = if c1p * c2p == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > PI {
            d - 2.0 * PI
        } else if d < -PI {
            d + 2.0 * PI
        } else {
            d
        }
    };
    let dhh = 2.0 * (c1p * c2p).sqrt() * (dh / 2.0).sin();
    let lp = (l1 + l2) / 2.0;
    let cp = (c1p + c2p) / 2.0;
    let hp = if c1p * c2p == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= PI {
        (h1p + h2p) / 2.0
    } else if h1p + h2p < 2.0 * PI {
        (h1p + h2p + 2.0 * PI) / 2.0
    } else {
        (h1p + h2p - 2.0 * PI) / 2.0
    };
    let t = 1.0 - 0.17 * (hp - PI / 6.0).cos()
        + 0.24 * (2.0 * hp).cos()
        + 0.32 * (3.0 * hp + PI / 30.0).cos()
        - 0.20 * (4.0 * hp - 63f64.to_radians()).cos();
    let dtheta = 30f64.to_radians() * (-((hp.to_degrees() - 275.0) / 25.0).powi(2)).exp();
    let cp7 = cp.powi(7);
    let rc = 2.0 * (cp7 / (cp7 + 25f64.powi(7))).sqrt();
    let sl = 1.0 + 0.015 * (lp - 50.0).powi(2) / (20.0 + (lp - 50.0).powi(2)).sqrt();
    let sc = 1.0 + 0.045 * cp;
    let sh = 1.0 + 0.015 * cp * t;
    let rt = -(2.0 * dtheta).sin() * rc;
    ((dl / sl).powi(2) + (dc / sc).powi(2) + (dhh / sh).powi(2) + rt * (dc / sc) * (dhh / sh))
        .sqrt()
}

/// Mean CIEDE2000 difference of two linear-RGB images (pixel-interleaved `[r, g, b]`).
pub fn mean_ciede2000(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    if a.is_empty() {
        return 0.0;
    }
    a.iter()
        .zip(b)
        .map(|(&p, &q)| ciede2000(linear_to_lab(p), linear_to_lab(q)))
        .sum::<f64>()
        / a.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_curve_round_trips_and_hits_known_values() {
        for i in 0..=255 {
            let v = i as f64 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-12);
        }
        // sRGB 128 is about 21.6 % linear light; 0 and 1 are fixed points.
        assert!((srgb_to_linear(128.0 / 255.0) - 0.2158605).abs() < 1e-6);
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-15);
        for t in [Transfer::Srgb, Transfer::Gamma(1.0), Transfer::Gamma(2.2)] {
            for v in [0.0, 0.01, 0.5, 0.9, 1.0] {
                assert!((t.decode(t.encode(v)) - v).abs() < 1e-12, "{t:?} {v}");
            }
        }
        assert_eq!(Transfer::Gamma(1.0).decode(0.3), 0.3);
    }

    #[test]
    fn transfer_parses_and_prints_back_and_slopes_match_the_curves() {
        for (text, want) in [
            ("srgb", Transfer::Srgb),
            ("sRGB", Transfer::Srgb),
            ("1", Transfer::Gamma(1.0)),
            ("2.2", Transfer::Gamma(2.2)),
        ] {
            let t: Transfer = text.parse().unwrap();
            assert_eq!(t, want);
            assert_eq!(t.to_string().parse::<Transfer>().unwrap(), t);
        }
        for bad in ["", "0", "-1", "nan", "inf", "11", "linear"] {
            assert!(bad.parse::<Transfer>().is_err(), "{bad:?}");
        }
        // The slopes are the curves' derivatives (central differences away from the kinks).
        for v in [0.001, 0.01, 0.2, 0.5, 0.99] {
            let h = 1e-7;
            let d = (linear_to_srgb(v + h) - linear_to_srgb(v - h)) / (2.0 * h);
            assert!((linear_to_srgb_slope(v) - d).abs() < 1e-4 * d, "{v}");
            let d = (lightness(v + h) - lightness(v - h)) / (2.0 * h);
            assert!((lightness_slope(v) - d).abs() < 1e-4 * d, "{v}");
        }
    }

    #[test]
    fn white_is_lightness_100_and_neutral() {
        let lab = linear_to_lab([1.0, 1.0, 1.0]);
        assert!((lab[0] - 100.0).abs() < 1e-3, "{lab:?}");
        assert!(lab[1].abs() < 0.01 && lab[2].abs() < 0.01, "{lab:?}");
        assert!((lightness(0.18) - 49.496).abs() < 0.01);
    }

    #[test]
    fn ciede2000_matches_sharma_test_pairs() {
        // Pairs 1, 7, 17, 25 and 34 of Sharma, Wu and Dalal (2005), with their ΔE00.
        let pairs = [
            ([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485], 2.0425),
            ([50.0, 0.0, 0.0], [50.0, -1.0, 2.0], 2.3669),
            ([50.0, 2.5, 0.0], [73.0, 25.0, -18.0], 27.1492),
            (
                [60.2574, -34.0099, 36.2677],
                [60.4626, -34.1751, 39.4387],
                1.2644,
            ),
            (
                [2.0776, 0.0795, -1.1350],
                [0.9033, -0.0636, -0.5514],
                0.9082,
            ),
        ];
        for (a, b, want) in pairs {
            let got = ciede2000(a, b);
            assert!((got - want).abs() < 1e-4, "{a:?} {b:?}: {got} vs {want}");
            assert!((ciede2000(b, a) - got).abs() < 1e-9);
        }
    }
}
