// The 2D view: left | coarse | refined | occlusion, colour-mapped here.
// Disparities use turbo on one shared range. Keep PanelParams in sync with `PanelParams` in
// examples/viewer/panels.rs.

struct PanelParams {
    // 0: 2×2 grid; 1–4: one panel full window.
    mode: u32,
    frame_width: u32,
    frame_height: u32,
    _pad0: u32,
    range_min: f32,
    range_max: f32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> view: PanelParams;
@group(0) @binding(1) var left: texture_2d<f32>;
@group(0) @binding(2) var coarse: texture_2d<f32>;
@group(0) @binding(3) var refined: texture_2d<f32>;
@group(0) @binding(4) var occlusion: texture_2d<f32>;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    // One triangle that covers the window.
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: VertexOut;
    out.position = vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2<f32>(xy.x, 1.0 - xy.y);
    return out;
}

fn turbo(t_in: f32) -> vec3<f32> {
    let t = clamp(t_in, 0.0, 1.0);
    // The published degree-5 polynomial fit of turbo (Mikhailov, 2019), as in src/io/turbo.rs.
    let r = 0.13572138 + t * (4.61539260 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261 + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b = 0.10667330 + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    return clamp(vec3<f32>(r, g, b), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn panel_color(panel: u32, uv: vec2<f32>) -> vec3<f32> {
    let size = vec2<f32>(f32(view.frame_width), f32(view.frame_height));
    let xy = vec2<u32>(clamp(uv * size, vec2<f32>(0.0), size - 1.0));
    let span = max(view.range_max - view.range_min, 1e-6);
    switch panel {
        case 0u: {
            return textureLoad(left, xy, 0).rgb;
        }
        case 1u: {
            let d = textureLoad(coarse, xy, 0).x;
            // Invalid coarse pixels (NaN, ≤ 0) show black.
            if !(d > 0.0) {
                return vec3<f32>(0.0);
            }
            return turbo((d - view.range_min) / span);
        }
        case 2u: {
            return turbo((textureLoad(refined, xy, 0).x - view.range_min) / span);
        }
        default: {
            return vec3<f32>(textureLoad(occlusion, xy, 0).x);
        }
    }
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    var color: vec3<f32>;
    if view.mode == 0u {
        let cell = vec2<u32>(min(in.uv * 2.0, vec2<f32>(1.999)));
        color = panel_color(cell.y * 2u + cell.x, fract(in.uv * 2.0));
    } else {
        color = panel_color(view.mode - 1u, in.uv);
    }
    return vec4<f32>(color, 1.0);
}
