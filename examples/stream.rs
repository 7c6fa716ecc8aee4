//! Headless stream: refines frames that already live on the GPU through the GPU-resident API
//! and reports frames/s and the CPU time spent encoding each frame.
//!
//! `cargo run --release --example stream -- [--frames N] [--size WxH]` (`--help` lists them;
//! a bad value is an error with exit code 2).

use std::time::{Duration, Instant};

use dgor_gpu::gpu::{create_device, AdapterSelection, GpuFrame, GpuMap};
use dgor_gpu::{DepthKind, Refiner, RefinerOptions, Weights};

/// What one run measured.
#[derive(Debug)]
pub struct StreamReport {
    /// Frames refined.
    pub frames: usize,
    /// Frames per second over the whole run, GPU work included.
    pub frames_per_second: f64,
    /// Median CPU time of `Refiner::encode` + `CommandEncoder::finish` per frame.
    pub encode_cpu_time: Duration,
    /// The adapter's name.
    pub adapter: String,
}

/// A host's frame resources: an Rgba8Unorm left image and R32Float maps, filled once.
struct HostTextures {
    left: wgpu::TextureView,
    disparity: wgpu::TextureView,
    depth: wgpu::TextureView,
}

fn host_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    size: (u32, u32),
    format: wgpu::TextureFormat,
    bytes: &[u8],
) -> wgpu::TextureView {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("stream.host"),
        size: wgpu::Extent3d {
            width: size.0,
            height: size.1,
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
        texture.as_image_copy(),
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(size.0 * 4),
            rows_per_image: Some(size.1),
        },
        texture.size(),
    );
    texture.create_view(&Default::default())
}

/// A synthetic scene: a tilted plane with a nearer bar (an "instrument") across it.
fn host_textures(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    width: u32,
    height: u32,
) -> HostTextures {
    let (w, h) = (width as usize, height as usize);
    let mut rgba = Vec::with_capacity(w * h * 4);
    let mut disparity = Vec::with_capacity(w * h);
    let mut depth = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
            let tool = (u - v * 0.5 - 0.3).abs() < 0.05;
            let z = if tool { 45.0 } else { 90.0 + 30.0 * v };
            let texture = 0.5 + 0.5 * (u * 40.0).sin() * (v * 30.0).cos();
            rgba.extend([
                (200.0 * texture) as u8 + 40,
                (90.0 * texture) as u8 + 30,
                80,
                255,
            ]);
            depth.push(z);
            // A stereo matcher's typical failure: no disparity left of the tool.
            let occluded = !tool && (u - v * 0.5 - 0.22).abs() < 0.03;
            disparity.push(if occluded {
                0.0
            } else {
                1035.0 * 4.4 / z * (w as f32 / 1280.0)
            });
        }
    }
    let size = (width, height);
    HostTextures {
        left: host_texture(device, queue, size, wgpu::TextureFormat::Rgba8Unorm, &rgba),
        disparity: host_texture(
            device,
            queue,
            size,
            wgpu::TextureFormat::R32Float,
            bytemuck::cast_slice(&disparity),
        ),
        depth: host_texture(
            device,
            queue,
            size,
            wgpu::TextureFormat::R32Float,
            bytemuck::cast_slice(&depth),
        ),
    }
}

/// Refines `frames` frames of `width×height` on the default adapter.
pub fn run(
    frames: usize,
    width: u32,
    height: u32,
    weights: &Weights,
) -> dgor_gpu::Result<StreamReport> {
    let ctx = create_device(&AdapterSelection::Auto)?;
    let (device, queue) = (&ctx.device, &ctx.queue);
    let mut refiner = Refiner::new(device, queue, weights, RefinerOptions::default())?;
    let host = host_textures(device, queue, width, height);
    let frame = GpuFrame {
        width,
        height,
        left: &host.left,
        disparity: GpuMap::Texture(&host.disparity),
        depth: GpuMap::Texture(&host.depth),
        depth_kind: DepthKind::Depth,
    };
    // The first frame builds the plan; it is not part of the steady state measured below.
    let mut encoder = device.create_command_encoder(&Default::default());
    refiner.encode(&mut encoder, &frame)?;
    queue.submit([encoder.finish()]);
    let _ = device.poll(wgpu::PollType::wait_indefinitely());

    let mut encode_times = Vec::with_capacity(frames);
    let start = Instant::now();
    for _ in 0..frames {
        let t = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("stream.frame"),
        });
        refiner.encode(&mut encoder, &frame)?;
        let commands = encoder.finish();
        encode_times.push(t.elapsed());
        queue.submit([commands]);
        // A viewer would render from the output textures here, in the same submission order.
    }
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| dgor_gpu::Error::Gpu {
            context: "waiting for the stream".into(),
            message: e.to_string(),
        })?;
    let elapsed = start.elapsed();
    encode_times.sort();
    Ok(StreamReport {
        frames,
        frames_per_second: frames as f64 / elapsed.as_secs_f64(),
        encode_cpu_time: encode_times.get(frames / 2).copied().unwrap_or_default(),
        adapter: ctx.info.name.clone(),
    })
}

/// The example's arguments, parsed once, up front: a bad value is an error, never a default.
#[derive(clap::Parser, Debug)]
#[command(
    name = "stream",
    about = "Refines a synthetic stream through the GPU-resident API; reports frames/s and CPU encode time"
)]
pub struct Args {
    /// Frames to time (the first, which builds the plan, comes on top).
    #[arg(long, value_name = "N", default_value = "20", value_parser = at_least_one)]
    pub frames: usize,
    /// Frame size.
    #[arg(long, value_name = "WxH", default_value = "320x256")]
    pub size: FrameSize,
}

/// A frame size given as `WxH`, both sides at least 1 (`dgor_gpu::Size`'s parser).
pub type FrameSize = dgor_gpu::Size;

fn at_least_one(text: &str) -> Result<usize, String> {
    text.parse::<usize>()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| format!("{text:?} is not a whole number ≥ 1"))
}

#[allow(dead_code)]
fn main() {
    // clap exits with code 2 on a bad argument and 0 for --help.
    let args = <Args as clap::Parser>::parse();
    let (width, height) = (args.size.width as u32, args.size.height as u32);
    let weights = Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS)
        .expect("embedded weights are valid");
    match run(args.frames, width, height, &weights) {
        Ok(r) => println!(
            "{}: {} frames of {width}×{height}: {:.2} frames/s, CPU encode {:.3} ms/frame (median)",
            r.adapter,
            r.frames,
            r.frames_per_second,
            r.encode_cpu_time.as_secs_f64() * 1e3
        ),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
