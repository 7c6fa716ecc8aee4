//! The cooperative-matrix 3×3 convolution (shaders/conv3x3_coop.wgsl) at tile edges 8 and 16
//! against an f64 CPU convolution of the same f16-rounded inputs and weights, on random data at
//! several channel counts and image sizes that are not multiples of the tile, bound as a plan
//! binds it (the layer's ConvParams, the weights at an offset of a larger buffer).
//! tests/precision_f16.rs runs it in whole plans, in bands too.
//!
//! Skips, saying why, where the device has no cooperative matrices; `DGOR_REQUIRE_COOP=1` makes
//! that a failure (scripts/test.sh sets it inside the Mesa 26 lavapipe chroot). An edge runs
//! where `runnable_edges` allows it: the adapter lists it as `E×E×E f16·f16→f32`, or the
//! adapter is lavapipe at 8-lane subgroups, which lists only 8×8×8 but runs 16×16 as well.
//!
//! **Tolerance.** The products of f16 values are exact in f32 (11 × 11 significant bits), so the
//! only rounding is the f32 sum of the `K = 9·cin` products and the bias, and the store: for
//! every output, |GPU − f64| ≤ (K + 2)·2⁻²⁴·(Σ|x·w| + |b|), the classic bound on a recursive
//! sum in any order, plus the output's rounding to f16 (half an f16 ulp: 2⁻¹¹ of |value|, or
//! 2⁻²⁵ below f16's normal range). LeakyReLU only scales it down. The bias is two f16 parts whose
//! sum is within 2⁻²² of it, inside the bound's |b| term.

use std::time::Instant;

use dgor_gpu::gpu::{cooperative_matrix_unavailable, list_adapters, pick_adapter};
use dgor_gpu::low_level::coop::{
    pack_halves, runnable_edges, source, workgroups, ConvParams, ENTRY_POINT,
};
use dgor_gpu::wgpu;
use dgor_gpu::wgpu::util::DeviceExt;
use dgor_gpu::{create_device, AdapterSelection, GpuContext, COOPERATIVE_MATRIX_FEATURES};
use half::f16;

const REQUIRE_ENV: &str = "DGOR_REQUIRE_COOP";

/// A device with cooperative matrices, and the subgroup size its workgroups must have.
struct Coop {
    gpu: GpuContext,
    lanes: u32,
    /// The tile edges the kernel runs at here (`runnable_edges`).
    edges: Vec<u32>,
}

fn skip(why: &str) -> Option<Coop> {
    if std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1") {
        panic!("{REQUIRE_ENV}=1 but {why}");
    }
    eprintln!("skipped: {why}");
    None
}

fn coop_device() -> Option<Coop> {
    let adapters = list_adapters();
    let Ok(index) = pick_adapter(&adapters, &AdapterSelection::Auto) else {
        return skip("no Vulkan adapter");
    };
    let adapter = &adapters[index];
    if let Some(why) = cooperative_matrix_unavailable(adapter) {
        return skip(&format!("{}: {why}", adapter.get_info().name));
    }
    let gpu = match create_device(&AdapterSelection::Auto) {
        Ok(gpu) => gpu,
        Err(e) => return skip(&format!("no device: {e}")),
    };
    if !gpu.device.features().contains(COOPERATIVE_MATRIX_FEATURES) {
        return skip(&format!(
            "{}: the device was created without cooperative matrices (the driver refused them)",
            gpu.info.name
        ));
    }
    let listed = dgor_gpu::gpu::cooperative_tile_edges(adapter);
    let edges = match runnable_edges(&gpu.info, &listed) {
        Ok(edges) => edges,
        Err(why) => return skip(&format!("{}: {why}", gpu.info.name)),
    };
    Some(Coop {
        lanes: gpu.info.subgroup_max_size,
        edges,
        gpu,
    })
}

impl Coop {
    fn runs(&self, edge: u32) -> bool {
        self.edges.contains(&edge)
    }

    fn pipeline(&self, edge: u32) -> wgpu::ComputePipeline {
        let device = &self.gpu.device;
        let src = source(edge).expect("a tile edge of the shader");
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&format!("dgor.coop.conv3x3_{edge}")),
            source: wgpu::ShaderSource::Wgsl(src.into()),
        });
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&format!("dgor.coop.conv3x3_{edge}")),
            layout: None,
            module: &module,
            entry_point: Some(ENTRY_POINT),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &[("LANES", f64::from(self.lanes))],
                ..Default::default()
            },
            cache: None,
        })
    }
}

/// A layer's random inputs, as the GPU gets them (f16 input and weights, f32 bias).
struct Layer {
    width: usize,
    height: usize,
    cin: usize,
    cout: usize,
    input: Vec<f16>,
    weights: Vec<f32>,
    bias: Vec<f32>,
}

/// xorshift64*: reproducible random values in [-1, 1).
struct Random(u64);

impl Random {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40;
        bits as f32 / (1u64 << 23) as f32 - 1.0
    }
}

impl Layer {
    fn random(width: usize, height: usize, cin: usize, cout: usize, seed: u64) -> Self {
        let mut random = Random(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
        // Unit-scale inputs and weights scaled so that outputs are of unit scale too, with
        // roughly half of them negative (the LeakyReLU side).
        let scale = 1.0 / ((9 * cin) as f32).sqrt();
        let input = (0..width * height * cin)
            .map(|_| f16::from_f32(random.next()))
            .collect();
        let weights = (0..cout * cin * 9)
            .map(|_| f16::from_f32(random.next() * scale).to_f32())
            .collect();
        let bias = (0..cout).map(|_| 0.5 * random.next()).collect();
        Self {
            width,
            height,
            cin,
            cout,
            input,
            weights,
            bias,
        }
    }

    /// The f64 convolution, `[y][x][co]`, and each output's error bound.
    fn reference(&self) -> (Vec<f64>, Vec<f64>) {
        let (w, h, cin, cout) = (self.width, self.height, self.cin, self.cout);
        let slope = f64::from(dgor_gpu::model::LEAKY_SLOPE);
        let unit = f64::powi(2.0, -24);
        let terms = (9 * cin + 2) as f64;
        let mut out = vec![0.0; w * h * cout];
        let mut bound = vec![0.0; w * h * cout];
        for y in 0..h {
            for x in 0..w {
                for co in 0..cout {
                    let b = f64::from(self.bias[co]);
                    let (mut sum, mut magnitude) = (b, b.abs());
                    for tap in 0..9 {
                        let (iy, ix) = ((y + tap / 3) as isize - 1, (x + tap % 3) as isize - 1);
                        if iy < 0 || ix < 0 || iy >= h as isize || ix >= w as isize {
                            continue;
                        }
                        let pixel = (iy as usize * w + ix as usize) * cin;
                        for ci in 0..cin {
                            let p = f64::from(self.input[pixel + ci].to_f32())
                                * f64::from(self.weights[(co * cin + ci) * 9 + tap]);
                            sum += p;
                            magnitude += p.abs();
                        }
                    }
                    let i = (y * w + x) * cout + co;
                    out[i] = if sum >= 0.0 { sum } else { slope * sum };
                    let store = (out[i].abs() * f64::powi(2.0, -11)).max(f64::powi(2.0, -25));
                    bound[i] = terms * unit * magnitude + store;
                }
            }
        }
        (out, bound)
    }
}

fn f16_bytes(values: &[f16]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Runs the layer `repeat` times in one submission and returns the output and the wall time of
/// that submission.
fn run(
    coop: &Coop,
    pipeline: &wgpu::ComputePipeline,
    edge: u32,
    layer: &Layer,
    repeat: u32,
) -> (Vec<f32>, f64) {
    let device = &coop.gpu.device;
    // The whole image in one band; rows outside it are the shader's zero padding.
    let in_row0 = 0u32;
    // The weights 3 vec4 into the buffer (as a plan packs every layer back to back).
    let weight_offset = 3u32;
    let params = ConvParams {
        in_width: layer.width as u32,
        in_height: layer.height as u32,
        in_row0,
        cin_groups: (layer.cin / 4) as u32,
        out_width: layer.width as u32,
        out_rows: layer.height as u32,
        out_row0: 0,
        cout_groups: (layer.cout / 4) as u32,
        out_buf_row0: 0,
        stride: 1,
        leaky: 1,
        weight_offset,
        ..Default::default()
    };
    assert!(layer.cin % edge as usize == 0 && layer.cout % edge as usize == 0);
    let buffer = |label: &str, contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
    };
    let uniform = buffer(
        "dgor.coop.params",
        bytemuck::bytes_of(&params),
        wgpu::BufferUsages::UNIFORM,
    );
    let mut packed = vec![f16::from_f32(f32::NAN); 8 * weight_offset as usize];
    packed.extend(pack_halves(
        &layer.weights,
        &layer.bias,
        layer.cin,
        layer.cout,
    ));
    packed.resize(packed.len().next_multiple_of(8), f16::ZERO);
    let weights = buffer(
        "dgor.coop.weights",
        &f16_bytes(&packed),
        wgpu::BufferUsages::STORAGE,
    );
    let input = buffer(
        "dgor.coop.input",
        &f16_bytes(&layer.input),
        wgpu::BufferUsages::STORAGE,
    );
    let out_len = layer.width * layer.height * layer.cout;
    let out_bytes = (out_len * 2) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.coop.output"),
        size: out_bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.coop.staging"),
        size: out_bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("dgor.coop.bind_group"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[(0, &uniform), (1, &weights), (2, &input), (3, &output)].map(
            |(binding, buffer)| wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            },
        ),
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("dgor.coop.encoder"),
    });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("dgor.coop.pass"),
            timestamp_writes: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &group, &[]);
        let [x, y, z] = workgroups(layer.width, layer.height, edge);
        for _ in 0..repeat {
            pass.dispatch_workgroups(x, y, z);
        }
    }
    encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, out_bytes);
    let start = Instant::now();
    coop.gpu.queue.submit([encoder.finish()]);
    // Two f16 per f32 word read back.
    let words = dgor_gpu::low_level::read_f32(device, &staging, out_len / 2).expect("readback");
    let values = words
        .iter()
        .flat_map(|w| {
            let bits = w.to_bits();
            [bits as u16, (bits >> 16) as u16].map(|h| f16::from_bits(h).to_f32())
        })
        .collect();
    (values, start.elapsed().as_secs_f64())
}

/// Image sizes (neither a multiple of 8 or 16 wide) and channel counts, `(w, h, cin, cout)`.
fn cases(edge: u32) -> Vec<(usize, usize, usize, usize)> {
    let mut cases = vec![
        (21, 13, 16, 16),
        (21, 13, 32, 64),
        (19, 7, 64, 128),
        (21, 5, 128, 32),
        (5, 2, 16, 16),
        (1, 1, 16, 16),
    ];
    if edge == 8 {
        cases.push((11, 6, 8, 24));
    }
    cases
}

fn check_edge(edge: u32) {
    let Some(coop) = coop_device() else {
        return;
    };
    if !coop.runs(edge) {
        skip(&format!(
            "{} runs no {edge}×{edge} tiles (it runs {:?})",
            coop.gpu.info.name, coop.edges
        ));
        return;
    }
    let scope = coop
        .gpu
        .device
        .push_error_scope(wgpu::ErrorFilter::Validation);
    let pipeline = coop.pipeline(edge);
    if let Some(e) = pollster::block_on(scope.pop()) {
        panic!("edge {edge}: the pipeline is invalid: {e}");
    }
    for (seed, &(w, h, cin, cout)) in cases(edge).iter().enumerate() {
        let layer = Layer::random(w, h, cin, cout, seed as u64 + 1);
        let (gpu, _) = run(&coop, &pipeline, edge, &layer, 1);
        let (cpu, bound) = layer.reference();
        let (mut max_err, mut max_ratio, mut worst) = (0.0f64, 0.0f64, 0);
        for (i, (&g, &c)) in gpu.iter().zip(&cpu).enumerate() {
            let err = (f64::from(g) - c).abs();
            let ratio = err / bound[i];
            if ratio > max_ratio || !err.is_finite() {
                (max_ratio, worst) = (ratio, i);
            }
            max_err = max_err.max(err);
        }
        eprintln!(
            "edge {edge}, {w}×{h}, {cin}→{cout}: max |Δ| {max_err:.3e}, at most {max_ratio:.3} of the bound \
             (largest bound {:.3e})",
            bound.iter().cloned().fold(0.0, f64::max)
        );
        assert!(
            max_ratio <= 1.0,
            "edge {edge}, {w}×{h}, {cin}→{cout}: output {worst} is {} on the GPU and {} in f64, \
             |Δ| {:.3e} above the bound {:.3e}",
            gpu[worst],
            cpu[worst],
            (f64::from(gpu[worst]) - cpu[worst]).abs(),
            bound[worst]
        );
    }
}

#[test]
fn coop_conv3x3_tile_edge_8_matches_f64() {
    check_edge(8);
}

#[test]
fn coop_conv3x3_tile_edge_16_matches_f64() {
    check_edge(16);
}

/// The speed of one 128→128 layer at 160×128 at each edge: `cargo test --release --test
/// coop_conv -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a check"]
fn coop_conv3x3_speed() {
    let Some(coop) = coop_device() else {
        return;
    };
    let layer = Layer::random(160, 128, 128, 128, 7);
    let flops = 2.0 * 9.0 * (160 * 128 * 128 * 128) as f64;
    for edge in [8, 16] {
        if !coop.runs(edge) {
            continue;
        }
        let pipeline = coop.pipeline(edge);
        run(&coop, &pipeline, edge, &layer, 1);
        let mut times: Vec<f64> = (0..3)
            .map(|_| run(&coop, &pipeline, edge, &layer, 1).1)
            .collect();
        times.sort_by(f64::total_cmp);
        eprintln!(
            "edge {edge}: median {:.1} ms, {:.2} GFLOP/s (direct-convolution FLOPs)",
            times[1] * 1e3,
            flops / times[1] / 1e9
        );
    }
}
