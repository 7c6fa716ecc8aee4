//! A real-time viewer: plays a frame sequence through the GPU-resident API and shows the left
//! image, the coarse and refined disparity (turbo, one shared range) and the occlusion.
//!
//! `cargo run --release --example viewer -- [--left-dir L --disp-dir D --depth-dir Z] [--size WxH] [--frames N]`
//! (`--help` lists them; a bad value is an error with exit code 2).
//!
//! Without folders it plays a built-in animated scene (a tool sweeping over tissue). Keys:
//! Space pause/resume, N next frame while paused, 1–4 one panel, 0 all four, Esc quit.
//! The viewer owns its device and surface, as a host application does; the Refiner borrows them
//! and encodes into the same command encoder as the render pass.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use dgor_gpu::gpu::{GpuFrame, GpuMap};
use dgor_gpu::{DepthKind, Refiner, RefinerOptions, Size, Weights};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// Keep in sync with `ViewParams` in examples/viewer.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ViewParams {
    mode: u32,
    frame_width: u32,
    frame_height: u32,
    glyph_count: u32,
    range_min: f32,
    range_max: f32,
    _pad: [u32; 2],
    glyphs: [u32; 16],
}

/// One frame on the CPU, before upload.
struct CpuFrame {
    rgba: Vec<u8>,
    disparity: Vec<f32>,
    depth: Vec<f32>,
}

/// Where frames come from.
enum Source {
    /// The built-in animated scene.
    Synthetic { width: usize, height: usize },
    /// The user's folders, paired by file stem: (left, disparity, depth).
    Folders {
        width: usize,
        height: usize,
        files: Vec<(PathBuf, PathBuf, PathBuf)>,
    },
}

impl Source {
    fn size(&self) -> (usize, usize) {
        match self {
            Source::Synthetic { width, height } | Source::Folders { width, height, .. } => {
                (*width, *height)
            }
        }
    }

    fn frame(&self, index: usize) -> Result<CpuFrame, String> {
        match self {
            Source::Synthetic { width, height } => Ok(synthetic_frame(*width, *height, index)),
            Source::Folders {
                files,
                width,
                height,
            } => {
                let (l, d, z) = &files[index % files.len()];
                let limits = dgor_gpu::io::Limits::default();
                let left = dgor_gpu::io::left::read_left(l, &limits).map_err(|e| e.to_string())?;
                let options = dgor_gpu::io::map::MapOptions {
                    limits,
                    ..Default::default()
                };
                let disparity =
                    dgor_gpu::io::map::read_map(d, &options).map_err(|e| e.to_string())?;
                let depth = dgor_gpu::io::map::read_map(z, &options).map_err(|e| e.to_string())?;
                for (what, w, h) in [
                    ("left", left.width, left.height),
                    ("disparity", disparity.width, disparity.height),
                    ("depth", depth.width, depth.height),
                ] {
                    if (w, h) != (*width, *height) {
                        return Err(format!(
                            "{what} of frame {index} is {w}×{h}, the sequence is {width}×{height}"
                        ));
                    }
                }
                let rgba = left
                    .rgb
                    .chunks_exact(3)
                    .flat_map(|p| [p[0], p[1], p[2], 1.0])
                    .map(|v| (v * 255.0).round() as u8)
                    .collect();
                Ok(CpuFrame {
                    rgba,
                    disparity: disparity.values,
                    depth: depth.values,
                })
            }
        }
    }

    fn len(&self) -> Option<usize> {
        match self {
            Source::Synthetic { .. } => None,
            Source::Folders { files, .. } => Some(files.len()),
        }
    }
}

/// Tissue at 80–120 mm with a tool shaft at 45 mm sweeping across it; the stereo input misses a
/// band beside the tool, as a matcher does in the occluded region.
fn synthetic_frame(width: usize, height: usize, index: usize) -> CpuFrame {
    let phase = index as f32 * 0.08;
    let f = 1035.0 * width as f32 / 1280.0;
    let mut frame = CpuFrame {
        rgba: Vec::with_capacity(width * height * 4),
        disparity: Vec::new(),
        depth: Vec::new(),
    };
    for y in 0..height {
        for x in 0..width {
            let (u, v) = (x as f32 / width as f32, y as f32 / height as f32);
            let tool_x = 0.35 + 0.2 * phase.sin() + 0.4 * v;
            let on_tool = (u - tool_x).abs() < 0.045;
            let tissue_z = 100.0 + 20.0 * ((u * 5.0 + phase).sin() * (v * 4.0).cos());
            let z = if on_tool { 45.0 } else { tissue_z };
            let shade = 0.6 + 0.4 * ((u * 37.0).sin() * (v * 29.0 + phase).cos());
            let (r, g, b) = if on_tool {
                (0.7, 0.7, 0.75)
            } else {
                (0.85 * shade, 0.35 * shade, 0.3 * shade)
            };
            frame
                .rgba
                .extend([r, g, b, 1.0].map(|c: f32| (c * 255.0) as u8));
            frame.depth.push(z * (1.0 + 0.05 * u));
            let occluded = !on_tool
                && u > tool_x + 0.045
                && u < tool_x + 0.045 + f * 4.4 / 45.0 / width as f32;
            frame
                .disparity
                .push(if occluded { 0.0 } else { f * 4.4 / z });
        }
    }
    frame
}

/// Frame files in a folder, by stem.
fn files_by_stem(dir: &Path) -> Result<Vec<(String, PathBuf)>, String> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let path = entry.map_err(|e| e.to_string())?.path();
        if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
            if path.is_file() {
                out.push((stem.to_string(), path.clone()));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn folder_source(left: &Path, disp: &Path, depth: &Path) -> Result<Source, String> {
    let disp_files = files_by_stem(disp)?;
    let depth_files = files_by_stem(depth)?;
    let find = |list: &[(String, PathBuf)], stem: &str| {
        list.iter().find(|(s, _)| s == stem).map(|(_, p)| p.clone())
    };
    let files: Vec<_> = files_by_stem(left)?
        .into_iter()
        .filter_map(|(stem, l)| Some((l, find(&disp_files, &stem)?, find(&depth_files, &stem)?)))
        .collect();
    let Some((first, _, _)) = files.first() else {
        return Err("no frame has a left image, a disparity and a depth with the same stem".into());
    };
    let image =
        dgor_gpu::io::left::read_left(first, &Default::default()).map_err(|e| e.to_string())?;
    Ok(Source::Folders {
        width: image.width,
        height: image.height,
        files,
    })
}

struct Gpu {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    refiner: Refiner,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    left: wgpu::Texture,
    disparity: wgpu::Texture,
    depth: wgpu::Texture,
    bind_group: Option<wgpu::BindGroup>,
}

struct App {
    source: Source,
    weights: Weights,
    gpu: Option<Gpu>,
    frame_index: usize,
    paused: bool,
    step: bool,
    mode: u32,
    last_present: Option<Instant>,
    frame_ms: f32,
    max_frames: Option<usize>,
    shown: usize,
    error: Option<String>,
}

fn texture(
    device: &wgpu::Device,
    label: &str,
    w: usize,
    h: usize,
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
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
    })
}

impl Gpu {
    fn new(window: Arc<Window>, weights: &Weights, (w, h): (usize, usize)) -> Result<Self, String> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| e.to_string())?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| format!("no adapter can present to this window: {e}"))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("viewer.device"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| e.to_string())?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the surface is not supported by the adapter")?;
        // The shader writes display-ready colours; prefer a non-sRGB format so they show as is.
        let caps = surface.get_capabilities(&adapter);
        if let Some(format) = caps.formats.iter().copied().find(|f| !f.is_srgb()) {
            config.format = format;
        }
        surface.configure(&device, &config);
        let refiner = Refiner::new(&device, &queue, weights, RefinerOptions::default())
            .map_err(|e| e.to_string())?;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewer.shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("viewer.wgsl").into()),
        });
        let tex = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer.bgl"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                tex(1),
                tex(2),
                tex(3),
                tex(4),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewer.pipeline_layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewer.pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(config.format.into())],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewer.params"),
            size: std::mem::size_of::<ViewParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            left: texture(
                &device,
                "viewer.left",
                w,
                h,
                wgpu::TextureFormat::Rgba8Unorm,
            ),
            disparity: texture(
                &device,
                "viewer.disparity",
                w,
                h,
                wgpu::TextureFormat::R32Float,
            ),
            depth: texture(&device, "viewer.depth", w, h, wgpu::TextureFormat::R32Float),
            window,
            surface,
            device,
            queue,
            config,
            refiner,
            pipeline,
            layout,
            params,
            bind_group: None,
        })
    }

    fn upload(&self, frame: &CpuFrame) {
        let write = |t: &wgpu::Texture, bytes: &[u8]| {
            self.queue.write_texture(
                t.as_image_copy(),
                bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(t.width() * 4),
                    rows_per_image: Some(t.height()),
                },
                t.size(),
            )
        };
        write(&self.left, &frame.rgba);
        write(&self.disparity, bytemuck::cast_slice(&frame.disparity));
        write(&self.depth, bytemuck::cast_slice(&frame.depth));
    }

    /// Refines the uploaded frame (when `refine`) and draws it, in one submission.
    fn draw(&mut self, refine: bool, params: &ViewParams) -> Result<(), String> {
        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            other => {
                // Lost or outdated: reconfigure and skip this frame.
                self.surface.configure(&self.device, &self.config);
                return Err(format!("surface unavailable: {other:?}")).or(Ok(()));
            }
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("viewer.frame"),
            });
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let (left, disparity, depth) = (view(&self.left), view(&self.disparity), view(&self.depth));
        if refine || self.bind_group.is_none() {
            let frame = GpuFrame {
                width: self.left.width(),
                height: self.left.height(),
                left: &left,
                disparity: GpuMap::Texture(&disparity),
                depth: GpuMap::Texture(&depth),
                depth_kind: DepthKind::Depth,
            };
            let outputs = self
                .refiner
                .encode(&mut encoder, &frame)
                .map_err(|e| e.to_string())?;
            if self.bind_group.is_none() {
                self.bind_group = Some(self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("viewer.bind_group"),
                    layout: &self.layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: self.params.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&left),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::TextureView(&disparity),
                        },
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: wgpu::BindingResource::TextureView(&outputs.disparity.view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 4,
                            resource: wgpu::BindingResource::TextureView(&outputs.occlusion.view),
                        },
                    ],
                }));
            }
        }
        self.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(params));
        let target = surface_texture.texture.create_view(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("viewer.pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
            pass.draw(0..3, 0..1);
        }
        self.queue.submit([encoder.finish()]);
        self.window.pre_present_notify();
        self.queue.present(surface_texture);
        Ok(())
    }
}

/// Glyph indices for "123.4ms" (see GLYPHS in viewer.wgsl).
fn glyphs(text: &str) -> ([u32; 16], u32) {
    let mut out = [13u32; 16];
    let mut n = 0;
    for c in text.chars().take(16) {
        out[n] = match c {
            '0'..='9' => c as u32 - '0' as u32,
            '.' => 10,
            'm' => 11,
            's' => 12,
            _ => 13,
        };
        n += 1;
    }
    (out, n as u32)
}

impl App {
    fn redraw(&mut self) -> Result<(), String> {
        let Some(gpu) = self.gpu.as_mut() else {
            return Ok(());
        };
        let advance = !self.paused || self.step || self.last_present.is_none();
        let mut range = (0.0f32, 1.0f32);
        if advance {
            let frame = self.source.frame(self.frame_index)?;
            let valid = frame
                .disparity
                .iter()
                .copied()
                .filter(|d| d.is_finite() && *d > 0.0);
            range = valid.fold((f32::MAX, f32::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)));
            gpu.upload(&frame);
            self.frame_index += 1;
            self.step = false;
        }
        let text = format!("{:.1}ms", self.frame_ms);
        let (glyph_ids, glyph_count) = glyphs(&text);
        let (w, h) = self.source.size();
        let params = ViewParams {
            mode: self.mode,
            frame_width: w as u32,
            frame_height: h as u32,
            glyph_count,
            range_min: range.0,
            range_max: range.1,
            _pad: [0; 2],
            glyphs: glyph_ids,
        };
        gpu.draw(advance, &params)?;
        if advance {
            let now = Instant::now();
            if let Some(last) = self.last_present {
                self.frame_ms = (now - last).as_secs_f32() * 1e3;
            }
            self.last_present = Some(now);
            self.shown += 1;
            let total = self.source.len().map_or(String::new(), |n| format!("/{n}"));
            gpu.window.set_title(&format!(
                "dgor-gpu viewer — frame {}{total} — {:.1} ms/frame{}",
                self.frame_index,
                self.frame_ms,
                if self.paused { " — paused" } else { "" }
            ));
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gpu.is_some() {
            return;
        }
        let (w, h) = self.source.size();
        let attributes = Window::default_attributes()
            .with_title("dgor-gpu viewer")
            .with_inner_size(winit::dpi::PhysicalSize::new(
                (2 * w) as u32,
                (2 * h) as u32,
            ));
        let result = event_loop
            .create_window(attributes)
            .map_err(|e| e.to_string())
            .and_then(|window| Gpu::new(Arc::new(window), &self.weights, (w, h)));
        match result {
            Ok(gpu) => self.gpu = Some(gpu),
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(gpu) = self.gpu.as_mut() {
                    gpu.config.width = size.width.max(1);
                    gpu.config.height = size.height.max(1);
                    gpu.surface.configure(&gpu.device, &gpu.config);
                }
            }
            WindowEvent::KeyboardInput {
                event:
                    KeyEvent {
                        logical_key,
                        state: ElementState::Pressed,
                        ..
                    },
                ..
            } => match logical_key {
                Key::Named(NamedKey::Escape) => event_loop.exit(),
                Key::Named(NamedKey::Space) => self.paused = !self.paused,
                Key::Character(c) => match c.as_str() {
                    "n" | "N" => self.step = true,
                    "0" | "1" | "2" | "3" | "4" => self.mode = c.parse().unwrap_or(0),
                    _ => {}
                },
                _ => {}
            },
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw() {
                    self.error = Some(e);
                    event_loop.exit();
                }
                if self.max_frames.is_some_and(|n| self.shown >= n) {
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(gpu) = &self.gpu {
            gpu.window.request_redraw();
        }
    }
}

/// The viewer's arguments, parsed once, up front: a bad value is an error, never a default.
#[derive(clap::Parser, Debug)]
#[command(
    name = "viewer",
    about = "Plays a frame sequence through DGORNet: left | coarse | refined | occlusion"
)]
struct Args {
    /// Folder of left images, paired with the other folders by file stem.
    #[arg(long, value_name = "DIR", requires_all = ["disp_dir", "depth_dir"])]
    left_dir: Option<PathBuf>,
    /// Folder of coarse disparities.
    #[arg(long, value_name = "DIR", requires_all = ["left_dir", "depth_dir"])]
    disp_dir: Option<PathBuf>,
    /// Folder of monocular depths.
    #[arg(long, value_name = "DIR", requires_all = ["left_dir", "disp_dir"])]
    depth_dir: Option<PathBuf>,
    /// Size of the built-in scene (folders bring their own).
    #[arg(
        long,
        value_name = "WxH",
        default_value = "192x160",
        conflicts_with = "left_dir",
        value_parser = scene_size
    )]
    size: Size,
    /// Quit after this many frames [default: run until Esc].
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    frames: Option<usize>,
    /// A DGORNet checkpoint (safetensors) instead of the embedded weights.
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
}

/// A frame size given as `WxH` (`dgor_gpu::Size`'s parser), each side at most 16384.
fn scene_size(text: &str) -> Result<Size, String> {
    let size: Size = text.parse().map_err(|e: dgor_gpu::Error| e.to_string())?;
    match size.width.max(size.height) <= 16384 {
        true => Ok(size),
        false => Err(format!("{text:?}: each side must be at most 16384")),
    }
}

fn at_least_one(text: &str) -> Result<usize, String> {
    text.parse::<usize>()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| format!("{text:?} is not a whole number ≥ 1"))
}

fn main() {
    // clap exits with code 2 on a bad argument and 0 for --help.
    let args = <Args as clap::Parser>::parse();
    let source = match (&args.left_dir, &args.disp_dir, &args.depth_dir) {
        (Some(l), Some(d), Some(z)) => folder_source(l, d, z).unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2)
        }),
        _ => Source::Synthetic {
            width: args.size.width,
            height: args.size.height,
        },
    };
    let max_frames = args.frames;
    let weights_path = args.weights;
    let weights = match weights_path {
        Some(p) => Weights::from_file(&p),
        None => Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS),
    }
    .unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    let event_loop = EventLoop::new().unwrap_or_else(|e| {
        eprintln!("error: cannot open a window: {e}");
        std::process::exit(1)
    });
    let mut app = App {
        source,
        weights,
        gpu: None,
        frame_index: 0,
        paused: false,
        step: false,
        mode: 0,
        last_present: None,
        frame_ms: 0.0,
        max_frames,
        shown: 0,
        error: None,
    };
    if let Err(e) = event_loop.run_app(&mut app) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
    if let Some(e) = app.error {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
