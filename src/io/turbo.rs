//! The turbo colour map (Google, 2019) as its published degree-5 polynomial fit.

/// The turbo colour of `t` in `[0, 1]` (clamped; NaN maps to 0), as 8-bit RGB.
pub fn turbo(t: f32) -> [u8; 3] {
    let x = if t.is_nan() {
        0.0
    } else {
        t.clamp(0.0, 1.0) as f64
    };
    // Coefficients of the polynomial approximation published with turbo (Mikhailov, 2019).
    let poly = |c: [f64; 6]| c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))));
    let r = poly([
        0.13572138,
        4.61539260,
        -42.66032258,
        132.13108234,
        -152.94239396,
        59.28637943,
    ]);
    let g = poly([
        0.09140261,
        2.19418839,
        4.84296658,
        -14.18503333,
        4.27729857,
        2.82956604,
    ]);
    let b = poly([
        0.10667330,
        12.64194608,
        -60.58204836,
        110.36276771,
        -89.90310912,
        27.34824973,
    ]);
    [r, g, b].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::turbo;

    #[test]
    fn low_is_dark_then_blue_middle_green_high_dark_red() {
        let [r, g, b] = turbo(0.0);
        assert!(r < 64 && g < 64 && b < 64, "{r} {g} {b}");
        let [r, g, b] = turbo(0.1);
        assert!(b > 200 && b > r && b > g, "{r} {g} {b}");
        let [r, g, b] = turbo(1.0);
        assert!(r > g && r > b && r < 160, "{r} {g} {b}");
        let [r, g, b] = turbo(0.5);
        assert!(g > 200 && g > r && g > b, "{r} {g} {b}");
        assert_eq!(turbo(f32::NAN), turbo(0.0));
        assert_eq!(turbo(2.0), turbo(1.0));
    }
}
