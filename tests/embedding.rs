//! The GPU-resident path: frames that live on the GPU, encoded into the host's encoder.
//!
//! Checks: same result as the CPU path (≤ 1e-5), no allocation after the first frame,
//! texture and buffer inputs agree, two Refiners share a device, a size change re-plans, a
//! device without the optional features refines (and refuses 64-bit storage words).

mod common;

use common::random_frame::{max_abs_diff, random_tolerance, RandomFrame, DEFAULT_ULPS};
use common::{gpu, report};
use dgor_gpu::low_level::read_f32;
use dgor_gpu::{
    DepthAlignment, DepthKind, Error, ModelConfig, Refiner, RefinerOptions, StorageWords, Weights,
};
use dgor_gpu::{GpuFrame, GpuMap, RefinedTextures, Size};
use wgpu::util::DeviceExt;

/// What a host would hold: its own textures and buffers with the frame on them.
struct HostFrame {
    left: wgpu::TextureView,
    disparity_texture: wgpu::TextureView,
    depth_texture: wgpu::TextureView,
    disparity_buffer: wgpu::Buffer,
    depth_buffer: wgpu::Buffer,
}

fn texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    w: usize,
    h: usize,
    format: wgpu::TextureFormat,
    bytes: &[u8],
    bpp: usize,
) -> wgpu::TextureView {
    let t = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("host.texture"),
        size: wgpu::Extent3d {
            width: w as u32,
            height: h as u32,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        t.as_image_copy(),
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some((w * bpp) as u32),
            rows_per_image: Some(h as u32),
        },
        t.size(),
    );
    t.create_view(&Default::default())
}

impl HostFrame {
    /// Uploads the frame as a host would; the image as 8-bit RGBA, or as f32 RGBA.
    fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        data: &RandomFrame,
        eight_bit: bool,
    ) -> Self {
        let (w, h) = (data.width, data.height);
        let rgba: Vec<f32> = data
            .rgb
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 1.0])
            .collect();
        let rgba8: Vec<u8> = rgba.iter().map(|v| (v * 255.0).round() as u8).collect();
        let left = if eight_bit {
            texture(
                device,
                queue,
                w,
                h,
                wgpu::TextureFormat::Rgba8Unorm,
                &rgba8,
                4,
            )
        } else {
            texture(
                device,
                queue,
                w,
                h,
                wgpu::TextureFormat::Rgba32Float,
                bytemuck::cast_slice(&rgba),
                16,
            )
        };
        let buffer = |label: &str, values: &[f32]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(values),
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let r32 = wgpu::TextureFormat::R32Float;
        Self {
            left,
            disparity_texture: texture(
                device,
                queue,
                w,
                h,
                r32,
                bytemuck::cast_slice(&data.disparity),
                4,
            ),
            depth_texture: texture(
                device,
                queue,
                w,
                h,
                r32,
                bytemuck::cast_slice(&data.depth),
                4,
            ),
            disparity_buffer: buffer("host.disparity", &data.disparity),
            depth_buffer: buffer("host.depth", &data.depth),
        }
    }

    fn gpu_frame(&self, data: &RandomFrame, textures: bool) -> GpuFrame<'_> {
        let (disparity, depth) = if textures {
            (
                GpuMap::Texture(&self.disparity_texture),
                GpuMap::Texture(&self.depth_texture),
            )
        } else {
            (
                GpuMap::Buffer(&self.disparity_buffer),
                GpuMap::Buffer(&self.depth_buffer),
            )
        };
        GpuFrame {
            width: data.width as u32,
            height: data.height as u32,
            left: &self.left,
            disparity,
            depth,
            depth_kind: DepthKind::Depth,
        }
    }
}

/// Reads an R32Float output texture back (test-side; the library's path does the same).
fn read_texture(device: &wgpu::Device, queue: &wgpu::Queue, t: &wgpu::Texture) -> Vec<f32> {
    let (w, h) = (t.width() as usize, t.height() as usize);
    let pitch = (w * 4).next_multiple_of(256);
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test.staging"),
        size: (pitch * h) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut e = device.create_command_encoder(&Default::default());
    e.copy_texture_to_buffer(
        t.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(pitch as u32),
                rows_per_image: Some(h as u32),
            },
        },
        t.size(),
    );
    queue.submit([e.finish()]);
    let all = read_f32(device, &staging, pitch / 4 * h).unwrap();
    all.chunks_exact(pitch / 4)
        .flat_map(|r| &r[..w])
        .copied()
        .collect()
}

fn run_gpu(
    refiner: &mut Refiner,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    frame: &GpuFrame<'_>,
) -> [Vec<f32>; 3] {
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("host.frame"),
    });
    let RefinedTextures {
        disparity,
        occlusion,
        inverse_depth,
    } = refiner.encode(&mut encoder, frame).expect("encode");
    let outputs = [
        disparity.texture.clone(),
        occlusion.texture.clone(),
        inverse_depth.texture.clone(),
    ];
    queue.submit([encoder.finish()]);
    outputs.map(|t| read_texture(device, queue, &t))
}

#[test]
fn gpu_resident_path_matches_cpu_path_and_allocates_nothing_after_the_first_frame() {
    let Some(ctx) = gpu() else { return };
    // Both checkpoint formats: the depth-aligning one reads the maps in six more passes.
    for depth_alignment in [DepthAlignment::None, DepthAlignment::RobustAffine] {
        let config = ModelConfig {
            depth_alignment,
            ..ModelConfig::default()
        };
        gpu_resident_path_case(ctx, config);
    }
}

fn gpu_resident_path_case(ctx: &dgor_gpu::gpu::GpuContext, config: ModelConfig) {
    let (device, queue) = (&ctx.device, &ctx.queue);
    let weights = Weights::random(config.clone(), 42);
    let mut refiner = Refiner::new(device, queue, &weights, RefinerOptions::default()).unwrap();
    // Pixel values already quantised to 8 bits, so the Rgba8Unorm texture holds them exactly.
    let mut data = RandomFrame::new(45, 38, 42).with_correlated_depth(0.02, 0.1, 42);
    data.rgb
        .iter_mut()
        .for_each(|v| *v = (*v * 255.0).round() / 255.0);
    let cpu_path = refiner.refine(&data.frame(DepthKind::Depth)).unwrap();
    let host = HostFrame::new(device, queue, &data, false);

    for textures in [false, true] {
        let frame = host.gpu_frame(&data, textures);
        let first = run_gpu(&mut refiner, device, queue, &frame);
        let created = refiner.resources_created();
        for _ in 0..3 {
            let again = run_gpu(&mut refiner, device, queue, &frame);
            assert_eq!(again, first, "replayed frames must be identical");
        }
        assert_eq!(
            refiner.resources_created(),
            created,
            "frames after the first created GPU objects"
        );
        let names = ["refined disparity", "occlusion", "refined inverse depth"];
        let cpu = [
            &cpu_path.refined_disparity,
            &cpu_path.occlusion,
            &cpu_path.refined_inverse_depth,
        ];
        for ((name, gpu_values), cpu_values) in names.iter().zip(&first).zip(cpu) {
            let e = max_abs_diff(gpu_values, cpu_values);
            report(&format!(
                "GPU-resident ({}, alignment {}) vs CPU path, {name}: max|err| {e:.2e} (tol 1e-5)",
                if textures { "textures" } else { "buffers" },
                config.depth_alignment.as_str()
            ));
            assert!(e <= 1e-5, "{name}: {e:e}");
        }
    }

    // The CPU path, too, allocates nothing after its first frame at a size.
    let before = refiner.resources_created();
    refiner.refine(&data.frame(DepthKind::Depth)).unwrap();
    assert_eq!(
        refiner.resources_created(),
        before,
        "CPU path allocated on a repeated frame"
    );
}

#[test]
fn size_changes_replan_and_two_refiners_share_a_device() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 5);
    let mut a = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let mut b = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let small = RandomFrame::new(13, 9, 1);
    let large = RandomFrame::new(30, 21, 2);
    let a_small = a.refine(&small.frame(DepthKind::Depth)).unwrap();
    let b_large = b.refine(&large.frame(DepthKind::Depth)).unwrap();
    let a_large = a.refine(&large.frame(DepthKind::Depth)).unwrap();
    assert_eq!(
        a.plan().map(|p| p.size),
        Some(Size::new(30, 21)),
        "a size change builds a new plan"
    );
    assert_eq!(a_large, b_large, "two Refiners on one device agree");
    assert_eq!(a.refine(&small.frame(DepthKind::Depth)).unwrap(), a_small);
}

#[test]
fn refiner_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Refiner>();
}

#[test]
fn mismatched_gpu_inputs_are_errors() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 5);
    let mut refiner =
        Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let data = RandomFrame::new(8, 8, 3);
    let host = HostFrame::new(&ctx.device, &ctx.queue, &data, true);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let mixed = GpuFrame {
        disparity: GpuMap::Texture(&host.disparity_texture),
        ..host.gpu_frame(&data, false)
    };
    let err = refiner
        .encode(&mut encoder, &mixed)
        .expect_err("mixed inputs rejected");
    assert!(err.to_string().contains("both be textures"), "{err}");
    let wrong_size = GpuFrame {
        width: 9,
        ..host.gpu_frame(&data, true)
    };
    let err = refiner
        .encode(&mut encoder, &wrong_size)
        .expect_err("wrong size rejected");
    assert!(err.to_string().contains("texture is 8×8"), "{err}");
}

/// Viewers hold 8-bit textures. Unorm-to-float conversion may differ from `k/255` in the last
/// bit, so this path is held to the engine's tolerance (≤ 1e-4 occlusion, and
/// `random_frame::random_tolerance` on the disparity), not 1e-5.
#[test]
fn rgba8_left_texture_matches_cpu_path_within_engine_tolerance() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 42);
    let mut refiner =
        Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let mut data = RandomFrame::new(45, 38, 42);
    data.rgb
        .iter_mut()
        .for_each(|v| *v = (*v * 255.0).round() / 255.0);
    let cpu_path = refiner.refine(&data.frame(DepthKind::Depth)).unwrap();
    let host = HostFrame::new(&ctx.device, &ctx.queue, &data, true);
    let [disparity, occlusion, _] = run_gpu(
        &mut refiner,
        &ctx.device,
        &ctx.queue,
        &host.gpu_frame(&data, true),
    );
    let e_disp = max_abs_diff(&disparity, &cpu_path.refined_disparity);
    let e_occ = max_abs_diff(&occlusion, &cpu_path.occlusion);
    let tol_disp = random_tolerance(&cpu_path.refined_disparity, DEFAULT_ULPS);
    report(&format!("Rgba8Unorm left texture vs CPU path: disparity {e_disp:.2e} (tol {tol_disp:.1e}), occlusion {e_occ:.2e} (tol 1e-4)"));
    assert!(
        e_disp <= tol_disp && e_occ <= 1e-4,
        "disparity {e_disp:e}, occlusion {e_occ:e}"
    );
}

/// A frame over the adapter's limits is refused with a device error before anything of its
/// size is created — never a panic in wgpu's default error handler — and sets no stats; the
/// Refiner then refines an ordinary frame as before.
#[test]
fn a_frame_over_the_device_limits_is_an_error_not_a_panic() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 5);
    let mut refiner =
        Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let side = ctx.device.limits().max_texture_dimension_2d as usize;
    let too_wide = RandomFrame::new(side + 1, 2, 7);
    let err = refiner
        .refine(&too_wide.frame(DepthKind::Depth))
        .expect_err("a frame wider than the texture limit is refused");
    assert!(
        matches!(&err, Error::DeviceLimit(m) if m.contains("pixels per side")),
        "expected a device-limit error, got: {err}"
    );
    assert!(refiner.last_stats().is_none(), "a failed frame set stats");
    let small = RandomFrame::new(13, 9, 1);
    refiner.refine(&small.frame(DepthKind::Depth)).unwrap();
    assert!(refiner.last_stats().is_some(), "a refined frame sets stats");
}

/// A host whose device has none of `OPTIONAL_FEATURES` still refines (direct kernels, vec4<f32>
/// storage words), matching the CPU reference; asking such a device for 64-bit storage words is
/// a device-limit error when the Refiner is created, not a shader-compilation panic.
#[test]
fn a_device_without_the_optional_features_refines_and_refuses_u64_words() {
    if gpu().is_none() {
        return;
    }
    let adapters = dgor_gpu::gpu::list_adapters();
    let index = dgor_gpu::gpu::pick_adapter(&adapters, &dgor_gpu::AdapterSelection::Auto)
        .expect("the adapter the other tests use");
    let adapter = &adapters[index];
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("host.device.bare"),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .expect("a device with no optional features");
    assert!(device.features().is_empty());
    let weights = Weights::random(ModelConfig::default(), 11);
    let u64_words = RefinerOptions {
        storage_words: StorageWords::U64,
        ..Default::default()
    };
    let err = Refiner::new(&device, &queue, &weights, u64_words)
        .err()
        .expect("u64 words need SHADER_INT64");
    assert!(
        matches!(&err, Error::DeviceLimit(m) if m.contains("SHADER_INT64")),
        "expected a device-limit error, got: {err}"
    );
    let mut refiner = Refiner::new(&device, &queue, &weights, RefinerOptions::default()).unwrap();
    let data = RandomFrame::new(21, 13, 11);
    let frame = data.frame(DepthKind::Depth);
    let out = refiner.refine(&frame).unwrap();
    let plan = refiner.plan().unwrap();
    assert_eq!(plan.storage_words, StorageWords::F32);
    assert_eq!(plan.conv_algorithm, dgor_gpu::ConvAlgorithm::Direct);
    let reference = dgor_gpu::cpu::refine(&weights, &frame).unwrap();
    let err_d = max_abs_diff(&out.refined_disparity, &reference.refined_disparity);
    // 32 ulps of the largest value: the direct kernels' tolerance in tests/variants.rs.
    let tol = random_tolerance(&reference.refined_disparity, 32.0);
    report(&format!(
        "bare device: {:?} with {:?} words, disparity {err_d:.2e} from the CPU reference (tolerance {tol:.2e})",
        plan.conv_algorithm, plan.storage_words
    ));
    assert!(err_d <= tol, "{err_d:e} > {tol:e}");
}

/// A left texture the shaders cannot sample as colour code values is one clear `InvalidInput`
/// naming the accepted formats, before wgpu sees it: an integer format (which wgpu would
/// reject with a multi-line validation error naming an internal bind group), an sRGB format
/// (which it would accept and linearise silently), a depth format, a multisampled texture.
#[test]
fn left_textures_of_the_wrong_kind_are_clear_errors() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 5);
    let mut refiner =
        Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let data = RandomFrame::new(8, 8, 3);
    let host = HostFrame::new(&ctx.device, &ctx.queue, &data, true);
    let left = |format: wgpu::TextureFormat, samples: u32| {
        let usage = if samples > 1 {
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT
        } else {
            wgpu::TextureUsages::TEXTURE_BINDING
        };
        ctx.device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("host.left.wrong_kind"),
                size: wgpu::Extent3d {
                    width: 8,
                    height: 8,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
            .create_view(&Default::default())
    };
    for (format, samples, expected) in [
        (
            wgpu::TextureFormat::Rgba8Uint,
            1,
            "cannot sample as float colour",
        ),
        (
            wgpu::TextureFormat::Rgba8UnormSrgb,
            1,
            "sRGB formats are refused",
        ),
        (
            wgpu::TextureFormat::Bgra8UnormSrgb,
            1,
            "sRGB formats are refused",
        ),
        (
            wgpu::TextureFormat::Depth32Float,
            1,
            "cannot sample as float colour",
        ),
        (wgpu::TextureFormat::Rgba8Unorm, 4, "single-sampled 2-D"),
    ] {
        let view = left(format, samples);
        let frame = GpuFrame {
            left: &view,
            ..host.gpu_frame(&data, true)
        };
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        let err = refiner
            .encode(&mut encoder, &frame)
            .expect_err("a wrong left format is refused");
        let text = err.to_string();
        assert!(
            matches!(err, dgor_gpu::Error::InvalidInput(_)),
            "{format:?}: {text}"
        );
        assert!(text.contains(expected), "{format:?}: {text}");
        assert!(
            !text.contains('\n') && !text.contains("dgor.bg"),
            "{format:?}: one line, no internal labels: {text}"
        );
        if !text.contains("single-sampled") {
            assert!(
                text.contains("Rgba8Unorm"),
                "{format:?} names the accepted formats: {text}"
            );
        }
    }
    // The formats a host usually has all pass.
    for format in dgor_gpu::gpu::LEFT_FORMATS {
        let view = left(format, 1);
        let frame = GpuFrame {
            left: &view,
            ..host.gpu_frame(&data, true)
        };
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        refiner
            .encode(&mut encoder, &frame)
            .unwrap_or_else(|e| panic!("{format:?} is accepted: {e}"));
    }
}
