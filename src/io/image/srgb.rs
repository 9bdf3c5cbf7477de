//! The sRGB transfer functions (IEC 61966-2-1), used to read and write
//! display-referred 8/16-bit files (PNG).

/// The sRGB EOTF (IEC 61966-2-1): encoded value `c` in `[0, 1]` → linear
/// value:
///
/// `c ≤ 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055)^2.4`
///
/// Computed in `f64`. Values outside `[0, 1]` follow the same formula
/// (negative values stay on the linear segment).
pub fn srgb_to_linear(c: f32) -> f32 {
    let c = f64::from(c);
    let l = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    l as f32
}

/// The sRGB OETF (inverse of [`srgb_to_linear`]): linear value `l` →
/// encoded value:
///
/// `l ≤ 0.0031308 ? 12.92·l : 1.055·l^(1/2.4) − 0.055`
///
/// Computed in `f64`; no clamping (see [`encode_srgb8`] for that).
pub fn linear_to_srgb(l: f32) -> f32 {
    let l = f64::from(l);
    let c = if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    c as f32
}

/// Linear value → 8-bit sRGB code: clamp to `[0, 1]` (NaN → 0), apply
/// [`linear_to_srgb`], scale by 255 and round to nearest.
pub fn encode_srgb8(l: f32) -> u8 {
    let l = if l.is_nan() { 0.0 } else { l.clamp(0.0, 1.0) };
    let code = (f64::from(linear_to_srgb(l)) * 255.0).round();
    code.clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_all_8bit_codes_round_trip() {
        for code in 0..=255u8 {
            let linear = srgb_to_linear(f32::from(code) / 255.0);
            assert_eq!(encode_srgb8(linear), code, "code {code}");
            let back = linear_to_srgb(linear) * 255.0;
            assert!((back - f32::from(code)).abs() < 1e-3, "code {code}: {back}");
        }
    }

    #[test]
    fn srgb_formulas_and_clamping() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-7);
        assert!((srgb_to_linear(0.04045) - 0.04045 / 12.92).abs() < 1e-9);
        let expected = ((0.5f64 + 0.055) / 1.055).powf(2.4) as f32;
        assert_eq!(srgb_to_linear(0.5), expected);
        assert!((linear_to_srgb(0.0031308) - 0.0031308 * 12.92).abs() < 1e-7);
        assert!((linear_to_srgb(0.18) - 0.461_356).abs() < 1e-5);
        assert_eq!(encode_srgb8(-1.0), 0);
        assert_eq!(encode_srgb8(f32::NAN), 0);
        assert_eq!(encode_srgb8(7.5), 255);
        assert_eq!(encode_srgb8(f32::INFINITY), 255);
    }
}
