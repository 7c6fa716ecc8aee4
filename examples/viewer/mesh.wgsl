// The 3D view: each pair of triangles joins four neighbouring pixels, placed in the vertex shader
// from the disparity texture by the camera model's Q matrix, coloured by the left image.
// Keep MeshParams in sync with `MeshParams` in examples/viewer/mesh.rs.

struct MeshParams {
    // Left camera frame (x right, y down, z forward) → clip space.
    camera_to_clip: mat4x4<f32>,
    // OpenCV's Q: vec4(x, y, d, 1) → homogeneous point in the left camera frame.
    q: mat4x4<f32>,
    frame_width: u32,
    frame_height: u32,
    // A triangle whose corners' disparities differ by more than this ratio spans a depth edge
    // (a tool in front of tissue) and is left out rather than drawn as a wall.
    max_disparity_ratio: f32,
    // Bit 0: shade untrusted pixels; bit 1: light the surface.
    flags: u32,
}

@group(0) @binding(0) var<uniform> params: MeshParams;
@group(0) @binding(1) var left: texture_2d<f32>;
// The disparity the surface is built from: the refined output, or the coarse input.
@group(0) @binding(2) var geometry: texture_2d<f32>;
// The occlusion output, 1 − M: how little the stereo value was trusted.
@group(0) @binding(3) var occlusion: texture_2d<f32>;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec3<f32>,
    @location(1) untrusted: f32,
    // The point in the left camera's frame, for the face normal.
    @location(2) point: vec3<f32>,
}

// The corners of a pixel quad's two triangles, counter-clockwise on screen.
const CORNERS = array<vec2<u32>, 6>(
    vec2<u32>(0u, 0u), vec2<u32>(0u, 1u), vec2<u32>(1u, 0u),
    vec2<u32>(1u, 0u), vec2<u32>(0u, 1u), vec2<u32>(1u, 1u),
);

fn disparity_at(p: vec2<u32>) -> f32 {
    return textureLoad(geometry, p, 0).x;
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    let quads_per_row = params.frame_width - 1u;
    let quad = index / 6u;
    let corner = index % 6u;
    let origin = vec2<u32>(quad % quads_per_row, quad / quads_per_row);
    // Every vertex of a triangle reads the same three disparities, so all three agree on
    // whether the triangle is drawn.
    let first = corner - corner % 3u;
    let d0 = disparity_at(origin + CORNERS[first]);
    let d1 = disparity_at(origin + CORNERS[first + 1u]);
    let d2 = disparity_at(origin + CORNERS[first + 2u]);
    let lo = min(d0, min(d1, d2));
    let hi = max(d0, max(d1, d2));
    let pixel = origin + CORNERS[corner];
    let d = select(select(d2, d1, corner % 3u == 1u), d0, corner % 3u == 0u);
    let h = params.q * vec4<f32>(f32(pixel.x), f32(pixel.y), d, 1.0);
    var out: VertexOut;
    out.color = textureLoad(left, pixel, 0).rgb;
    out.untrusted = textureLoad(occlusion, pixel, 0).x;
    out.point = h.xyz / h.w;
    // `lo > 0` is false for NaN too: invalid coarse pixels leave holes.
    let drawn = lo > 0.0 && hi <= lo * params.max_disparity_ratio && h.w > 0.0;
    if drawn {
        out.position = params.camera_to_clip * vec4<f32>(out.point, 1.0);
    } else {
        // Outside the clip volume at every vertex: the triangle is culled.
        out.position = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    }
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // The face normal from the point's screen derivatives (either side: the surface is seen
    // from behind too). The light sits above and left of the laparoscope, at a slant, so that
    // the relief shows; in the camera frame y points down.
    let normal = normalize(cross(dpdy(in.point), dpdx(in.point)));
    var color = in.color;
    if (params.flags & 2u) != 0u {
        let to_light = normalize(vec3<f32>(-0.6, -0.8, -0.6));
        let lambert = abs(dot(normal, to_light));
        color *= 0.3 + 0.9 * lambert;
    }
    if (params.flags & 1u) != 0u {
        // Untrusted: tinted cyan, with diagonal hatching in screen space, so that it reads
        // without colour vision too.
        let amount = smoothstep(0.3, 0.7, in.untrusted);
        let hatch = step(0.5, fract((in.position.x + in.position.y) / 8.0));
        let tint = mix(vec3<f32>(0.0, 0.55, 0.75), vec3<f32>(0.6, 0.95, 1.0), hatch);
        color = mix(color, tint * (0.35 + 0.65 * max(max(color.r, color.g), color.b)), amount * 0.8);
    }
    return vec4<f32>(color, 1.0);
}
