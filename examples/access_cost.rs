//! What one invocation's vec4 memory access costs on the adapter, per access path: a storage
//! buffer at a per-invocation index and at a workgroup-uniform one, a sampled texture, a
//! uniform buffer, workgroup memory, storage stores, and a read-only and a write-only
//! `rgba32float` storage texture (`stex_load`, `stex_store`); where the adapter has
//! `Features::SHADER_INT64`, also a storage load and store of the same 16 bytes as two 64-bit
//! words (the engine's accessors in shaders/storage_u64.wgsl), and of 32 bytes as four
//! (`vec4<u64>`, two vec4 per access); and straight-line code: loads at indices known when the
//! shader compiles (`ssbo_const`), and per-invocation loads as loops whose bodies hold 4 … 256
//! of them (`ssbo_run4` … `ssbo_run256`), for what a long loop body costs per access. On CPU
//! adapters (lavapipe) these decide the kernels' shapes (docs/PERFORMANCE.md, "What a memory
//! access costs"). It also prints the adapter's largest uniform and storage bindings.
//!
//!     cargo run --release --example access_cost
//!
//! Each kernel makes 256 accesses per invocation over 131072 invocations; the best of 4
//! dispatches is reported as CPU-core nanoseconds per invocation-vec4 (× `LP_NUM_THREADS`,
//! default 2 here: the variable lavapipe reads).
use std::time::Instant;
use wgpu::util::DeviceExt;

const N_INV: u32 = 64 * 2048;
const SRC: &str = r#"
@group(0) @binding(0) var<storage, read> buf: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> out: array<vec4<f32>>;
@group(0) @binding(2) var tex: texture_2d<f32>;
@group(0) @binding(3) var<uniform> ubo: array<vec4<f32>, 1024>;
@group(0) @binding(4) var stex_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(7) var stex_in: texture_storage_2d<rgba32float, read>;
var<workgroup> shared_v: array<vec4<f32>, 1024>;

// The k-th texel invocation `inv` reads from a 512×512 texture: the storage paths' index pattern.
fn texel(inv: u32, k: u32) -> vec2<u32> {
    let j = (inv * 17u + k * 64u) & 262143u;
    return vec2<u32>(j & 511u, j >> 9u);
}

@compute @workgroup_size(64)
fn ssbo_div(@builtin(global_invocation_id) id: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    var i = id.x * 17u;
    for (var k = 0u; k < 256u; k++) { acc += buf[(i + k * 64u) & 262143u]; }
    out[id.x] = acc;
}
@compute @workgroup_size(64)
fn ssbo_uni(@builtin(global_invocation_id) id: vec3<u32>, @builtin(workgroup_id) wg: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    var i = wg.x * 17u;
    for (var k = 0u; k < 256u; k++) { acc += buf[(i + k * 64u) & 262143u]; }
    out[id.x] = acc;
}
@compute @workgroup_size(64)
fn tex_div(@builtin(global_invocation_id) id: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < 256u; k++) { acc += textureLoad(tex, texel(id.x, k), 0); }
    out[id.x] = acc;
}
@compute @workgroup_size(64)
fn ubo_div(@builtin(global_invocation_id) id: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    var i = id.x * 17u;
    for (var k = 0u; k < 256u; k++) { acc += ubo[(i + k * 64u) & 1023u]; }
    out[id.x] = acc;
}
@compute @workgroup_size(64)
fn shared_div(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) l: u32) {
    for (var k = 0u; k < 16u; k++) { shared_v[l * 16u + k] = buf[id.x * 16u + k]; }
    workgroupBarrier();
    var acc = vec4<f32>(0.0);
    var i = l * 17u;
    for (var k = 0u; k < 256u; k++) { acc += shared_v[(i + k * 64u) & 1023u]; }
    out[id.x] = acc;
}
@compute @workgroup_size(64)
fn store_div(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = vec4<f32>(f32(id.x));
    for (var k = 0u; k < 256u; k++) { out[(id.x + k * 64u * 2048u) & 1048575u] = v; v += vec4<f32>(1.0); }
}
@compute @workgroup_size(64)
fn stex_load(@builtin(global_invocation_id) id: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < 256u; k++) { acc += textureLoad(stex_in, texel(id.x, k)); }
    out[id.x] = acc;
}
@compute @workgroup_size(64)
fn stex_store(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = vec4<f32>(f32(id.x));
    for (var k = 0u; k < 256u; k++) {
        let j = (id.x + k * 64u * 2048u) & 1048575u;
        textureStore(stex_out, vec2<u32>(j & 1023u, j >> 10u), v);
        v += vec4<f32>(1.0);
    }
}
"#;
/// The storage paths of `SRC` through the engine's 64-bit accessors (shaders/storage_u64.wgsl,
/// prepended: `input` at binding 2, `output` at 3).
const SRC_WORDS: &str = r#"
@group(0) @binding(5) var<storage, read> input_wide: array<vec4<u64>>;
@group(0) @binding(6) var<storage, read_write> output_wide: array<vec4<u64>>;

// Two vec4 (32 bytes) as four 64-bit words per access; the cost is per two invocation-vec4s.
@compute @workgroup_size(64)
fn ssbo_u64x4_div(@builtin(global_invocation_id) id: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    var i = id.x * 17u;
    for (var k = 0u; k < 128u; k++) {
        let w = input_wide[(i + k * 64u) & 131071u];
        acc += words_to_vec4(w.xy) + words_to_vec4(w.zw);
    }
    store_output(id.x, acc);
}
@compute @workgroup_size(64)
fn store_u64x4(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = vec4<f32>(f32(id.x));
    for (var k = 0u; k < 128u; k++) {
        let a = vec4_to_words(v);
        let b = vec4_to_words(v + vec4<f32>(1.0));
        output_wide[(id.x + k * 64u * 2048u) & 524287u] = vec4<u64>(a, b);
        v += vec4<f32>(2.0);
    }
}
@compute @workgroup_size(64)
fn ssbo_u64_div(@builtin(global_invocation_id) id: vec3<u32>) {
    var acc = vec4<f32>(0.0);
    var i = id.x * 17u;
    for (var k = 0u; k < 256u; k++) { acc += load_input((i + k * 64u) & 262143u); }
    store_output(id.x, acc);
}
@compute @workgroup_size(64)
fn store_u64(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = vec4<f32>(f32(id.x));
    for (var k = 0u; k < 256u; k++) { store_output((id.x + k * 64u * 2048u) & 1048575u, v); v += vec4<f32>(1.0); }
}
"#;

/// Straight-line loads (no loop) at constant indices, and 256 loads at a per-invocation offset
/// as loops of `n` straight-line loads (`ssbo_run{n}`): whether lavapipe turns a load whose index
/// is known at compile time into one load per subgroup, and what a longer loop body costs. All
/// read `buf` (binding 0) as `SRC` does.
fn straight_line_source() -> String {
    let mut constant = String::new();
    for k in 0..256u32 {
        let c = (k * 64 * 17 + k) & 262143;
        constant.push_str(&format!("    acc += buf[{c}u];\n"));
    }
    let mut src = format!(
        "@group(0) @binding(0) var<storage, read> buf: array<vec4<f32>>;\n\
         @group(0) @binding(1) var<storage, read_write> out: array<vec4<f32>>;\n\
         @compute @workgroup_size(64)\n\
         fn ssbo_const(@builtin(global_invocation_id) id: vec3<u32>) {{\n\
         \x20   var acc = vec4<f32>(f32(id.x));\n{constant}    out[id.x] = acc;\n}}\n"
    );
    for n in RUNS {
        let mut body = String::new();
        for k in 0..n {
            body.push_str(&format!(
                "        acc += buf[(i + {}u) & 262143u];\n",
                k * 64
            ));
        }
        src.push_str(&format!(
            "@compute @workgroup_size(64)\n\
             fn ssbo_run{n}(@builtin(global_invocation_id) id: vec3<u32>) {{\n\
             \x20   var acc = vec4<f32>(0.0);\n\
             \x20   for (var r = 0u; r < {}u; r++) {{\n\
             \x20       let i = id.x * 17u + r * {}u;\n{body}    }}\n    out[id.x] = acc;\n}}\n",
            256 / n,
            n * 64
        ));
    }
    src
}

/// Loop bodies of `straight_line_source`'s `ssbo_run{n}` entry points.
const RUNS: [u32; 6] = [4, 16, 32, 64, 128, 256];

fn main() {
    let threads: f64 = std::env::var("LP_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2.0);
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter =
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .unwrap();
    println!("{}", adapter.get_info().name);
    println!(
        "max uniform binding {} KiB, max storage binding {} MiB",
        adapter.limits().max_uniform_buffer_binding_size >> 10,
        adapter.limits().max_storage_buffer_binding_size >> 20
    );
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("probe"),
        required_features: adapter.features() & wgpu::Features::SHADER_INT64,
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .unwrap();
    let data: Vec<f32> = (0..262144 * 4).map(|i| (i % 7) as f32).collect();
    let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("buf"),
        contents: bytemuck::cast_slice(&data),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("out"),
        size: 1048576 * 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let ubo = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ubo"),
        contents: bytemuck::cast_slice(&data[..4096]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let tex = device.create_texture_with_data(
        &queue,
        &wgpu::TextureDescriptor {
            label: Some("tex"),
            size: wgpu::Extent3d {
                width: 512,
                height: 512,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&data),
    );
    let view = tex.create_view(&wgpu::TextureViewDescriptor {
        label: Some("tex"),
        ..Default::default()
    });
    let stex = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("stex"),
        size: wgpu::Extent3d {
            width: 1024,
            height: 1024,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::STORAGE_BINDING,
        view_formats: &[],
    });
    let stex_view = stex.create_view(&wgpu::TextureViewDescriptor {
        label: Some("stex"),
        ..Default::default()
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("probe"),
        source: wgpu::ShaderSource::Wgsl(SRC.into()),
    });
    // (module, entry point, whether it reads and writes through the 64-bit accessors)
    let mut entries: Vec<(&wgpu::ShaderModule, &str, bool)> = [
        "ssbo_div",
        "ssbo_uni",
        "tex_div",
        "ubo_div",
        "shared_div",
        "store_div",
        "stex_load",
        "stex_store",
    ]
    .map(|entry| (&module, entry, false))
    .to_vec();
    let straight = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("probe.straight"),
        source: wgpu::ShaderSource::Wgsl(straight_line_source().into()),
    });
    let run_names = RUNS.map(|n| format!("ssbo_run{n}"));
    entries.push((&straight, "ssbo_const", false));
    entries.extend(
        run_names
            .iter()
            .map(|name| (&straight, name.as_str(), false)),
    );
    let words = device
        .features()
        .contains(wgpu::Features::SHADER_INT64)
        .then(|| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("probe.u64"),
                source: wgpu::ShaderSource::Wgsl(
                    format!(
                        "{}\n{SRC_WORDS}",
                        include_str!("../shaders/storage_u64.wgsl")
                    )
                    .into(),
                ),
            })
        });
    match &words {
        Some(words) => entries.extend([
            (words, "ssbo_u64_div", true),
            (words, "store_u64", true),
            (words, "ssbo_u64x4_div", true),
            (words, "store_u64x4", true),
        ]),
        None => println!("no SHADER_INT64: the 64-bit word paths are not measured"),
    }
    for (module, entry, words) in entries {
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: None,
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        let bgl = pipeline.get_bind_group_layout(0);
        let mut entries = vec![];
        let used: &[usize] = match entry {
            "ssbo_u64_div" => &[2, 3],
            "store_u64" => &[3],
            "ssbo_u64x4_div" => &[3, 5],
            "store_u64x4" => &[6],
            "ssbo_div" | "ssbo_uni" | "ssbo_const" => &[0, 1],
            run if run.starts_with("ssbo_run") => &[0, 1],
            "tex_div" => &[1, 2],
            "ubo_div" => &[1, 3],
            "shared_div" => &[0, 1],
            "stex_load" => &[1, 7],
            "stex_store" => &[4],
            _ => &[1],
        };
        for &b in used {
            let resource = match (words, b) {
                (true, 2) | (true, 5) | (false, 0) => buf.as_entire_binding(),
                (true, _) | (false, 1) => out.as_entire_binding(),
                (false, 2) | (false, 7) => wgpu::BindingResource::TextureView(&view),
                (false, 4) => wgpu::BindingResource::TextureView(&stex_view),
                (false, _) => ubo.as_entire_binding(),
            };
            entries.push(wgpu::BindGroupEntry {
                binding: b as u32,
                resource,
            });
        }
        let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(entry),
            layout: &bgl,
            entries: &entries,
        });
        let mut best = f64::MAX;
        for _ in 0..4 {
            let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("access cost"),
            });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(entry),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bg, &[]);
                pass.dispatch_workgroups(N_INV / 64, 1, 1);
            }
            let t = Instant::now();
            queue.submit([enc.finish()]);
            device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            best = best.min(t.elapsed().as_secs_f64());
        }
        let loads = N_INV as f64 * 256.0;
        println!(
            "{entry:12} {:8.1} ms  {:6.2} core-ns per invocation-vec4 access",
            best * 1e3,
            best * 1e9 / loads * threads
        );
    }
}
