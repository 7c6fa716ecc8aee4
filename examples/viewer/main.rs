//! A real-time viewer: plays a frame sequence through the GPU-resident API and shows the refined
//! depth as a 3D surface, or the left image, the coarse and refined disparity and the occlusion
//! as flat panels.
//!
//! `cargo run --release --example viewer -- [--3d] [--left-dir L --disp-dir D --depth-dir Z]
//! [--size WxH] [--frames N] [--focal F --baseline B | --q-matrix FILE]` (`--help` lists them;
//! a bad value is an error with exit code 2).
//!
//! Without folders it plays a built-in animated scene (a tool sweeping over tissue). Keys:
//! Tab 3D ↔ panels, 1–4 one panel, 0 all four; in 3D a left drag orbits, a right drag pans, the
//! wheel zooms, R resets the camera, C shows the laparoscope's own view, G switches refined ↔
//! coarse geometry, U the shading of untrusted pixels, L the lighting; Space pause/resume,
//! N next frame while paused, Esc quit.
//!
//! Where each part of a host goes:
//! - main.rs (this file): the window, the device and surface the host owns, the event loop.
//! - renderer.rs: one frame — upload, `Refiner::encode` into the host's command encoder, and the
//!   render pass that samples the Refiner's output textures, in one submission.
//! - mesh.rs / mesh.wgsl: the 3D surface, reprojected from the disparity texture in the vertex
//!   shader; camera.rs: the camera model (as `--ply`) and the orbit camera.
//! - panels.rs / panels.wgsl, overlay.rs / overlay.wgsl: the flat view and the on-screen text.
//! - timing.rs: GPU timestamps around refine and render; objects.rs: counts every GPU object.
//! - scene.rs, source.rs: where frames come from; args.rs: the command line.

mod args;
mod camera;
mod mesh;
mod objects;
mod overlay;
mod panels;
mod renderer;
mod scene;
mod source;
mod timing;

use std::fmt::Write as _;
use std::sync::Arc;
use std::time::Instant;

use dgor_gpu::pointcloud::Reprojection;
use dgor_gpu::Weights;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use args::{reprojection, Args};
use camera::OrbitCamera;
use overlay::{Line, LINES};
use renderer::{Geometry, Renderer, Settings};
use scene::CpuFrame;
use source::{folder_source, Source};
use timing::Times;

/// The window and what draws into it.
struct Gpu {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    adapter: String,
}

impl Gpu {
    fn new(
        window: Arc<Window>,
        weights: &Weights,
        size: (usize, usize),
        reprojection: &Reprojection,
    ) -> Result<Self, String> {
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
        // The features the engine runs faster with (timestamps also time the frame here).
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("viewer.device"),
            required_features: adapter.features() & dgor_gpu::OPTIONAL_FEATURES,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| e.to_string())?;
        let inner = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, inner.width.max(1), inner.height.max(1))
            .ok_or("the surface is not supported by the adapter")?;
        // The shaders write display-ready colours; prefer a non-sRGB format so they show as is.
        let caps = surface.get_capabilities(&adapter);
        if let Some(format) = caps.formats.iter().copied().find(|f| !f.is_srgb()) {
            config.format = format;
        }
        surface.configure(&device, &config);
        let renderer = Renderer::new(
            &device,
            &queue,
            weights,
            size,
            reprojection,
            config.format,
            (config.width, config.height),
        )?;
        Ok(Self {
            window,
            surface,
            device,
            queue,
            config,
            renderer,
            adapter: adapter.get_info().name,
        })
    }

    /// Refines the uploaded frame (when `refine`) and draws it, in one submission.
    fn draw(
        &mut self,
        refine: bool,
        settings: &Settings,
        camera: &OrbitCamera,
        text: &[Line; LINES],
    ) -> Result<(), String> {
        self.renderer.collect_timings();
        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            _ => {
                // Lost or outdated: reconfigure and skip this frame.
                self.surface.configure(&self.device, &self.config);
                return Ok(());
            }
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("viewer.frame"),
            });
        // The surface hands out a new texture each frame, so its view is made each frame; it is
        // the one object the frame loop creates (wgpu's own examples do the same).
        let target = surface_texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor {
                label: Some("viewer.surface_view"),
                ..Default::default()
            });
        self.renderer
            .encode(&mut encoder, &target, refine, settings, camera, text)?;
        self.queue.submit([encoder.finish()]);
        self.renderer.submitted();
        self.window.pre_present_notify();
        self.queue.present(surface_texture);
        Ok(())
    }
}

/// The mouse, for the orbit camera.
#[derive(Default)]
struct Mouse {
    position: Option<(f32, f32)>,
    orbiting: bool,
    panning: bool,
}

/// Whether the frame loop creates GPU objects: the count after the first frame, and what
/// frames after it (resizes aside) added.
#[derive(Default)]
struct AllocationCheck {
    after_first_frame: Option<u64>,
    on_resize: u64,
    later: u64,
}

struct App {
    source: Source,
    weights: Weights,
    reprojection: Reprojection,
    cpu_frame: CpuFrame,
    camera: OrbitCamera,
    gpu: Option<Gpu>,
    settings: Settings,
    mouse: Mouse,
    frame_index: usize,
    paused: bool,
    step: bool,
    last_present: Option<Instant>,
    interval: Times,
    text: [Line; LINES],
    title: String,
    max_frames: Option<usize>,
    shown: usize,
    allocations: AllocationCheck,
    error: Option<String>,
}

impl App {
    fn redraw(&mut self) -> Result<(), String> {
        let Some(gpu) = self.gpu.as_mut() else {
            return Ok(());
        };
        let advance = !self.paused || self.step || self.last_present.is_none();
        if advance {
            self.source.frame(self.frame_index, &mut self.cpu_frame)?;
            gpu.renderer.upload(&self.cpu_frame);
            self.frame_index += 1;
            self.step = false;
        }
        compose_text(
            &mut self.text,
            gpu.renderer.timings(),
            self.interval.ms(),
            &self.settings,
            self.paused,
        );
        gpu.draw(advance, &self.settings, &self.camera, &self.text)?;
        let (refiner, viewer) = gpu.renderer.objects_created();
        let created = refiner + viewer - self.allocations.on_resize;
        match self.allocations.after_first_frame {
            None => self.allocations.after_first_frame = Some(created),
            Some(first) if created > first + self.allocations.later => {
                eprintln!(
                    "warning: frame {} created {} GPU objects",
                    self.frame_index,
                    created - first - self.allocations.later
                );
                self.allocations.later = created - first;
            }
            Some(_) => {}
        }
        if advance {
            let now = Instant::now();
            if let Some(last) = self.last_present {
                self.interval.add((now - last).as_secs_f32() * 1e3);
            }
            self.last_present = Some(now);
            self.shown += 1;
            self.title.clear();
            let _ = write!(self.title, "dgor-gpu viewer — frame {}", self.frame_index);
            if let Some(n) = self.source.len() {
                let _ = write!(self.title, "/{n}");
            }
            let _ = write!(
                self.title,
                " — {:.1} ms/frame{}",
                self.interval.ms().unwrap_or(0.0),
                if self.paused { " — paused" } else { "" }
            );
            gpu.window.set_title(&self.title);
        }
        Ok(())
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, key: Key) {
        match key {
            Key::Named(NamedKey::Escape) => event_loop.exit(),
            Key::Named(NamedKey::Space) => self.paused = !self.paused,
            Key::Named(NamedKey::Tab) => self.settings.surface = !self.settings.surface,
            Key::Character(c) => match c.to_ascii_lowercase().as_str() {
                "n" => self.step = true,
                "r" => self.camera.reset(),
                "c" => self.camera.view_as_laparoscope(),
                "g" => {
                    self.settings.geometry = match self.settings.geometry {
                        Geometry::Refined => Geometry::Coarse,
                        Geometry::Coarse => Geometry::Refined,
                    }
                }
                "u" => self.settings.shade_untrusted = !self.settings.shade_untrusted,
                "l" => self.settings.lighting = !self.settings.lighting,
                digit @ ("0" | "1" | "2" | "3" | "4") => {
                    self.settings.surface = false;
                    self.settings.panel = digit.parse().unwrap_or(0);
                }
                _ => {}
            },
            _ => {}
        }
    }

    fn mouse_moved(&mut self, x: f32, y: f32) {
        if let Some((px, py)) = self.mouse.position {
            let (dx, dy) = (x - px, y - py);
            if self.mouse.orbiting {
                self.camera.orbit(dx, dy);
            } else if self.mouse.panning {
                let height = self.gpu.as_ref().map_or(1, |g| g.config.height);
                self.camera.pan(dx, dy, height as f32);
            }
        }
        self.mouse.position = Some((x, y));
    }

    /// What the run measured, printed at exit.
    fn report(&self) -> String {
        let mut out = String::new();
        let Some(gpu) = &self.gpu else {
            return out;
        };
        let (w, h) = self.source.size();
        let _ = write!(
            out,
            "viewer: {} frames of {w}×{h} on {}",
            self.shown, gpu.adapter
        );
        match gpu.renderer.mean_timings() {
            Some(((refine, nr), (render, nd))) => {
                let _ = write!(
                    out,
                    "; GPU time: refine {refine:.2} ms ({nr} frames), render {render:.2} ms ({nd} frames)"
                );
            }
            None => out.push_str("; no GPU timestamps on this device"),
        }
        if let Some((interval, _)) = self.interval.mean_ms() {
            let _ = write!(out, "; {interval:.1} ms between frames");
        }
        let (refiner, viewer) = gpu.renderer.objects_created();
        let _ = write!(
            out,
            "\nGPU objects: {refiner} by the Refiner, {viewer} by the viewer; created after the first frame: {}",
            self.allocations.later
        );
        if self.allocations.on_resize > 0 {
            let _ = write!(out, " (and {} on resizes)", self.allocations.on_resize);
        }
        out
    }
}

/// The overlay: refine and render GPU time, the frame interval, and the view.
fn compose_text(
    text: &mut [Line; LINES],
    timings: Option<(Option<f32>, Option<f32>)>,
    interval: Option<f32>,
    settings: &Settings,
    paused: bool,
) {
    let ms = |line: &mut Line, label: &str, value: Option<f32>| {
        line.clear();
        let _ = match value {
            Some(v) => write!(line, "{label} {v:6.1} MS"),
            None => write!(line, "{label}    - MS"),
        };
    };
    let (refine, render) = timings.unwrap_or((None, None));
    ms(&mut text[0], "REFINE", refine);
    ms(&mut text[1], "RENDER", render);
    ms(&mut text[2], "FRAME ", interval);
    let line = &mut text[3];
    line.clear();
    let _ = match (settings.surface, settings.geometry) {
        (true, Geometry::Refined) => write!(line, "3D REFINED"),
        (true, Geometry::Coarse) => write!(line, "3D COARSE"),
        (false, _) => write!(line, "PANELS"),
    };
    if paused {
        let _ = write!(line, " PAUSED");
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
            .and_then(|window| {
                Gpu::new(Arc::new(window), &self.weights, (w, h), &self.reprojection)
            });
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
                    let before = gpu.renderer.objects_created().1;
                    gpu.renderer.resize((gpu.config.width, gpu.config.height));
                    self.allocations.on_resize += gpu.renderer.objects_created().1 - before;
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
            } => self.key(event_loop, logical_key),
            WindowEvent::MouseInput { state, button, .. } => {
                let pressed = state == ElementState::Pressed;
                match button {
                    MouseButton::Left => self.mouse.orbiting = pressed,
                    MouseButton::Right | MouseButton::Middle => self.mouse.panning = pressed,
                    _ => {}
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.mouse_moved(position.x as f32, position.y as f32)
            }
            WindowEvent::CursorLeft { .. } => self.mouse.position = None,
            WindowEvent::MouseWheel { delta, .. } => self.camera.zoom(match delta {
                MouseScrollDelta::LineDelta(_, lines) => lines,
                MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
            }),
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

/// The median of a frame's valid disparities: where the orbit camera's pivot goes.
fn median_disparity(disparity: &[f32]) -> f32 {
    let mut valid: Vec<f32> = disparity
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    valid.sort_by(f32::total_cmp);
    valid.get(valid.len() / 2).copied().unwrap_or(1.0)
}

fn fail(code: i32, message: impl std::fmt::Display) -> ! {
    eprintln!("error: {message}");
    std::process::exit(code)
}

fn main() {
    // Before any Vulkan instance exists: Mesa's shader cache does not tell llvmpipe's vector
    // widths apart (dgor_gpu::lavapipe).
    dgor_gpu::lavapipe::isolate_shader_cache();
    // clap exits with code 2 on a bad argument and 0 for --help.
    let args = <Args as clap::Parser>::parse();
    let source = match (&args.left_dir, &args.disp_dir, &args.depth_dir) {
        (Some(l), Some(d), Some(z)) => folder_source(l, d, z).unwrap_or_else(|e| fail(2, e)),
        _ => Source::Synthetic {
            width: args.size.width,
            height: args.size.height,
        },
    };
    let size = source.size();
    let reprojection = reprojection(&args, size).unwrap_or_else(|e| fail(2, e));
    let weights = match &args.weights {
        Some(p) => Weights::from_file(p),
        None => Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS),
    }
    .unwrap_or_else(|e| fail(2, e));
    let mut cpu_frame = CpuFrame::default();
    source
        .frame(0, &mut cpu_frame)
        .unwrap_or_else(|e| fail(1, e));
    let camera = OrbitCamera::new(&reprojection, size, median_disparity(&cpu_frame.disparity))
        .starting_at(
            args.yaw.to_radians(),
            args.pitch.to_radians(),
            args.distance,
        );
    let event_loop =
        EventLoop::new().unwrap_or_else(|e| fail(1, format!("cannot open a window: {e}")));
    let mut app = App {
        source,
        weights,
        reprojection,
        cpu_frame,
        camera,
        gpu: None,
        settings: Settings {
            surface: args.three_d,
            ..Settings::default()
        },
        mouse: Mouse::default(),
        frame_index: 0,
        paused: false,
        step: false,
        last_present: None,
        interval: Times::default(),
        text: [Line::default(); LINES],
        title: String::new(),
        max_frames: args.frames,
        shown: 0,
        allocations: AllocationCheck::default(),
        error: None,
    };
    if let Err(e) = event_loop.run_app(&mut app) {
        fail(1, e);
    }
    if let Some(e) = app.error.take() {
        fail(1, e);
    }
    println!("{}", app.report());
}
