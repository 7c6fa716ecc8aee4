// The robust affine fit of docs/MODEL.md §2 step 3b, shared by the depth alignment
// (reduce.wgsl) and the fill alignment of §4.4 (fill_fit.wgsl). A fit is the vec4
// (a, c, σ, state) in the centred coordinates s − 1 ≈ a·(d − 1) + c: state 0 = no fit yet
// (the next pass weights every pixel 1), 1 = fitted, 2 = given up (no alignment). Keep the
// constants in sync with src/preprocess.rs (the kernel tests check them).

const ALIGN_CAUCHY_WIDTH: f32 = 1.0;
const ALIGN_SIGMA_FLOOR: f32 = 0.01;
const ALIGN_MIN_PIXELS: f32 = 16.0;
const ALIGN_MIN_VARIANCE: f32 = 1e-8;

// The weighted moments (w, w·d, w·s, w·d²) and (w·d·s, w·s², 0, 0) of one qualifying pixel
// whose normalised values are s and d, under the previous `fit`; zero once it has given up.
fn fit_moments(s_norm: f32, d_norm: f32, fit: vec4<f32>) -> array<vec4<f32>, 2> {
    var out = array<vec4<f32>, 2>(vec4<f32>(0.0), vec4<f32>(0.0));
    if fit.w == 2.0 {
        return out;
    }
    let s = s_norm - 1.0;
    let d = d_norm - 1.0;
    var w = 1.0;
    if fit.w == 1.0 {
        let r = (s - fit.x * d - fit.y) / (ALIGN_CAUCHY_WIDTH * fit.z);
        w = 1.0 / (1.0 + r * r);
    }
    out[0] = vec4<f32>(w, w * d, w * s, w * d * d);
    out[1] = vec4<f32>(w * d * s, w * s * s, 0.0, 0.0);
    return out;
}

// The next fit from the moments `m`, `n` summed over the frame and the previous `fit`.
fn solve_fit(m: vec4<f32>, n: vec4<f32>, fit: vec4<f32>) -> vec4<f32> {
    let given_up = vec4<f32>(1.0, 0.0, 0.0, 2.0);
    if fit.w == 2.0 {
        return fit;
    }
    // The first fit weights every pixel 1, so its Σw is the pixel count.
    if fit.w == 0.0 && m.x < ALIGN_MIN_PIXELS {
        return given_up;
    }
    let md = m.y / m.x;
    let ms = m.z / m.x;
    let vd = m.w / m.x - md * md;
    let cds = n.x / m.x - md * ms;
    let vs = n.y / m.x - ms * ms;
    if !(vd > ALIGN_MIN_VARIANCE) {
        return given_up;
    }
    let a = cds / vd;
    let c = ms - a * md;
    let sigma = max(sqrt(max(vs - a * cds, 0.0)), ALIGN_SIGMA_FLOOR);
    return vec4<f32>(a, c, sigma, 1.0);
}
