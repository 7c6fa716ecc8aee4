//! One frame of the viewer, windowless: upload, the Refiner encoding into the host's command
//! encoder, and the render pass that samples its output textures, timed and counted. The
//! window (main.rs) and the offscreen test (tests/viewer_render.rs) both drive this.

use dgor_gpu::pointcloud::Reprojection;
use dgor_gpu::{DepthKind, GpuFrame, GpuMap, Refiner, RefinerOptions, Weights};

use crate::camera::{q_columns, OrbitCamera};
use crate::mesh::{Mesh, MeshParams, LIGHTING, SHADE_UNTRUSTED};
use crate::objects::{Objects, DEPTH_FORMAT};
use crate::overlay::{Line, Overlay, LINES};
use crate::panels::{PanelParams, Panels};
use crate::scene::CpuFrame;
use crate::timing::FrameTimer;

/// What the 3D view builds its surface from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    Refined,
    Coarse,
}

/// Which view is on screen and how it is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// The 3D surface, or the flat panels.
    pub surface: bool,
    /// 0: all four panels; 1–4: one.
    pub panel: u32,
    pub geometry: Geometry,
    pub shade_untrusted: bool,
    pub lighting: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            surface: false,
            panel: 0,
            geometry: Geometry::Refined,
            shade_untrusted: true,
            lighting: true,
        }
    }
}

/// Triangles whose corners' disparities differ by more than this ratio span a depth edge.
pub const MAX_DISPARITY_RATIO: f32 = 1.1;

/// The background behind the surface.
pub const CLEAR: wgpu::Color = wgpu::Color {
    r: 0.06,
    g: 0.07,
    b: 0.09,
    a: 1.0,
};

/// A texture the host uploads one input into, and its view.
pub struct Input {
    texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl Input {
    /// A `w×h` texture of `format` (4 bytes per texel) that [`Input::write`] fills.
    pub fn new(
        objects: &Objects,
        label: &str,
        (w, h): (usize, usize),
        format: wgpu::TextureFormat,
    ) -> Self {
        let texture = objects.texture(&wgpu::TextureDescriptor {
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
        });
        let view = objects.view(&texture, label);
        Self { texture, view }
    }

    /// Uploads the whole texture, row-major, 4 bytes per texel.
    pub fn write(&self, queue: &wgpu::Queue, bytes: &[u8]) {
        queue.write_texture(
            self.texture.as_image_copy(),
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(self.texture.width() * 4),
                rows_per_image: Some(self.texture.height()),
            },
            self.texture.size(),
        );
    }
}

/// The bind groups of the Refiner's output textures, made on the first frame (when the
/// Refiner has planned and its outputs exist) and kept: a frame only picks one.
struct Bound {
    refined_surface: wgpu::BindGroup,
    coarse_surface: wgpu::BindGroup,
    panels: wgpu::BindGroup,
}

/// Everything a frame needs on the GPU, made once.
pub struct Renderer {
    objects: Objects,
    queue: wgpu::Queue,
    refiner: Refiner,
    size: (usize, usize),
    left: Input,
    disparity: Input,
    depth: Input,
    mesh: Mesh,
    panels: Panels,
    overlay: Overlay,
    timer: Option<FrameTimer>,
    depth_buffer: wgpu::TextureView,
    target_size: (u32, u32),
    bound: Option<Bound>,
    q: [[f32; 4]; 4],
    range: (f32, f32),
}

impl Renderer {
    /// For frames of `size`, drawn into `target`-format colour attachments of `target_size`.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &Weights,
        size: (usize, usize),
        reprojection: &Reprojection,
        target: wgpu::TextureFormat,
        target_size: (u32, u32),
    ) -> Result<Self, String> {
        // The Refiner borrows the host's device and queue; it creates its own objects on them.
        let refiner = Refiner::new(device, queue, weights, RefinerOptions::default())
            .map_err(|e| e.to_string())?;
        let objects = Objects::new(device);
        let r32 = wgpu::TextureFormat::R32Float;
        Ok(Self {
            left: Input::new(
                &objects,
                "viewer.left",
                size,
                wgpu::TextureFormat::Rgba8Unorm,
            ),
            disparity: Input::new(&objects, "viewer.disparity", size, r32),
            depth: Input::new(&objects, "viewer.depth", size, r32),
            mesh: Mesh::new(&objects, target, size),
            panels: Panels::new(&objects, target),
            overlay: Overlay::new(&objects, target),
            timer: FrameTimer::new(&objects, queue),
            depth_buffer: depth_buffer(&objects, target_size),
            target_size,
            objects,
            queue: queue.clone(),
            refiner,
            size,
            bound: None,
            q: q_columns(reprojection),
            range: (0.0, 1.0),
        })
    }

    /// GPU objects created so far: the Refiner's and the viewer's.
    pub fn objects_created(&self) -> (u64, u64) {
        (self.refiner.resources_created(), self.objects.created())
    }

    /// The recent GPU times of refine and render, where the device has timestamps.
    pub fn timings(&self) -> Option<(Option<f32>, Option<f32>)> {
        self.timer.as_ref().map(|t| (t.refine.ms(), t.render.ms()))
    }

    /// The mean GPU times of refine and render over the run, and how many frames each covers.
    pub fn mean_timings(&self) -> Option<((f64, u64), (f64, u64))> {
        let t = self.timer.as_ref()?;
        Some((t.refine.mean_ms()?, t.render.mean_ms()?))
    }

    /// A new colour attachment size: the depth buffer follows (the one allocation outside the
    /// first frame, and only on a resize).
    pub fn resize(&mut self, target_size: (u32, u32)) {
        if target_size != self.target_size {
            self.depth_buffer = depth_buffer(&self.objects, target_size);
            self.target_size = target_size;
        }
    }

    /// Uploads a frame's inputs, as a host with frames in CPU memory does (a host whose frames
    /// are on the GPU already passes its own textures to `GpuFrame` instead).
    pub fn upload(&mut self, frame: &CpuFrame) {
        self.left.write(&self.queue, &frame.rgba);
        self.disparity
            .write(&self.queue, bytemuck::cast_slice(&frame.disparity));
        self.depth
            .write(&self.queue, bytemuck::cast_slice(&frame.depth));
        let valid = frame
            .disparity
            .iter()
            .copied()
            .filter(|d| d.is_finite() && *d > 0.0);
        self.range = valid.fold((f32::MAX, f32::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)));
    }

    /// Records one frame into `encoder`: the refinement of the uploaded inputs (when `refine`,
    /// and always on the first frame), then one render pass into `target` that reads the
    /// Refiner's output textures. The caller submits.
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        refine: bool,
        settings: &Settings,
        camera: &OrbitCamera,
        text: &[Line; LINES],
    ) -> Result<(), String> {
        let refine = refine || self.bound.is_none();
        if let Some(timer) = &self.timer {
            timer.begin(encoder);
        }
        if refine {
            let frame = GpuFrame {
                width: self.size.0 as u32,
                height: self.size.1 as u32,
                left: &self.left.view,
                disparity: GpuMap::Texture(&self.disparity.view),
                depth: GpuMap::Texture(&self.depth.view),
                depth_kind: DepthKind::Depth,
            };
            // The refinement goes into the same encoder as the render pass below: one
            // submission, and the render pass sees the results without a copy.
            let outputs = self
                .refiner
                .encode(encoder, &frame)
                .map_err(|e| e.to_string())?;
            if self.bound.is_none() {
                let (left, coarse) = (&self.left.view, &self.disparity.view);
                let (refined, occlusion) = (&outputs.disparity.view, &outputs.occlusion.view);
                self.bound = Some(Bound {
                    refined_surface: self.mesh.bind(
                        &self.objects,
                        "viewer.mesh.refined",
                        left,
                        refined,
                        occlusion,
                    ),
                    coarse_surface: self.mesh.bind(
                        &self.objects,
                        "viewer.mesh.coarse",
                        left,
                        coarse,
                        occlusion,
                    ),
                    panels: self
                        .panels
                        .bind(&self.objects, [left, coarse, refined, occlusion]),
                });
            }
        }
        let bound = self.bound.as_ref().expect("bound on the first frame");
        let (tw, th) = self.target_size;
        let flags = if settings.shade_untrusted {
            SHADE_UNTRUSTED
        } else {
            0
        } | if settings.lighting { LIGHTING } else { 0 };
        self.mesh.write_params(
            &self.queue,
            &MeshParams {
                camera_to_clip: camera
                    .camera_to_clip(tw as f32 / th.max(1) as f32)
                    .to_cols_array_2d(),
                q: self.q,
                frame_width: self.size.0 as u32,
                frame_height: self.size.1 as u32,
                max_disparity_ratio: MAX_DISPARITY_RATIO,
                flags,
            },
        );
        self.panels.write_params(
            &self.queue,
            &PanelParams {
                mode: settings.panel,
                frame_width: self.size.0 as u32,
                frame_height: self.size.1 as u32,
                _pad0: 0,
                range_min: self.range.0,
                range_max: self.range.1,
                _pad1: [0; 2],
            },
        );
        self.overlay
            .write_text(&self.queue, text, (th / 160).clamp(2, 6));
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("viewer.pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(CLEAR),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth_buffer,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: self.timer.as_ref().map(FrameTimer::render_pass_writes),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if settings.surface {
                let surface = match settings.geometry {
                    Geometry::Refined => &bound.refined_surface,
                    Geometry::Coarse => &bound.coarse_surface,
                };
                self.mesh.draw(&mut pass, surface);
            } else {
                self.panels.draw(&mut pass, &bound.panels);
            }
            self.overlay.draw(&mut pass);
        }
        if let Some(timer) = &mut self.timer {
            timer.end(encoder, refine);
        }
        Ok(())
    }

    /// After the caller submitted the frame: starts the timestamps' readback.
    pub fn submitted(&mut self) {
        if let Some(timer) = &mut self.timer {
            timer.submitted();
        }
    }

    /// Takes in the timestamps of finished frames, without waiting.
    pub fn collect_timings(&mut self) {
        if let Some(timer) = &mut self.timer {
            timer.collect(self.objects.device());
        }
    }
}

fn depth_buffer(objects: &Objects, (w, h): (u32, u32)) -> wgpu::TextureView {
    let texture = objects.texture(&wgpu::TextureDescriptor {
        label: Some("viewer.depth_buffer"),
        size: wgpu::Extent3d {
            width: w.max(1),
            height: h.max(1),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DEPTH_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    objects.view(&texture, "viewer.depth_buffer")
}
