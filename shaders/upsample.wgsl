// Bilinear sampling of a half-resolution map at a full-resolution pixel, with half-pixel
// centres (PyTorch `align_corners=False`), clamped to the half frame: full pixel y samples half
// row y/2 − 1/4. Shared by half mode's fusion (resample.wgsl) and its fill fit (fill_fit.wgsl),
// which read their half-resolution maps from their own bindings.

// The four half-frame pixels around a full-resolution pixel and the weights between them.
struct Bilinear {
    y0: u32,
    y1: u32,
    x0: u32,
    x1: u32,
    wy: f32,
    wx: f32,
}

fn bilinear_axis(o: u32, n: u32) -> vec3<f32> {
    let f = clamp(f32(o) * 0.5 - 0.25, 0.0, f32(n - 1u));
    let i0 = floor(f);
    let i1 = min(i0 + 1.0, f32(n - 1u));
    return vec3<f32>(i0, i1, f - i0);
}

// Full-resolution pixel (x, y) over a half frame of `half_width` × `half_height` pixels.
fn bilinear_at(x: u32, y: u32, half_width: u32, half_height: u32) -> Bilinear {
    let ay = bilinear_axis(y, half_height);
    let ax = bilinear_axis(x, half_width);
    return Bilinear(u32(ay.x), u32(ay.y), u32(ax.x), u32(ax.y), ay.z, ax.z);
}

// The sample from the values at (y0, x0), (y0, x1), (y1, x0) and (y1, x1).
fn bilinear_mix(b: Bilinear, v00: vec3<f32>, v01: vec3<f32>, v10: vec3<f32>, v11: vec3<f32>) -> vec3<f32> {
    let top = mix(v00, v01, b.wx);
    let bottom = mix(v10, v11, b.wx);
    return mix(top, bottom, b.wy);
}
