//! The 3D view: the disparity texture reprojected into a triangle mesh in the vertex shader
//! (examples/viewer/mesh.wgsl), read where the Refiner wrote it: no readback, no copy, no vertex
//! buffer.

use bytemuck::{Pod, Zeroable};

use crate::objects::{entry, Objects, PipelineDesc, TEXTURE, UNIFORM};

/// Keep in sync with `MeshParams` in examples/viewer/mesh.wgsl (tests/viewer_render.rs checks).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MeshParams {
    pub camera_to_clip: [[f32; 4]; 4],
    pub q: [[f32; 4]; 4],
    pub frame_width: u32,
    pub frame_height: u32,
    pub max_disparity_ratio: f32,
    pub flags: u32,
}

/// `MeshParams::flags`: shade the pixels the stereo was not trusted on.
pub const SHADE_UNTRUSTED: u32 = 1;
/// `MeshParams::flags`: light the surface by its normal.
pub const LIGHTING: u32 = 2;

/// The mesh pipeline and its parameters.
pub struct Mesh {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    vertices: u32,
}

impl Mesh {
    /// The pipeline for a `target`-format colour attachment, for frames of `size`.
    pub fn new(objects: &Objects, target: wgpu::TextureFormat, (w, h): (usize, usize)) -> Self {
        let shader = objects.shader("viewer.mesh.shader", include_str!("mesh.wgsl"));
        let layout = objects.bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer.mesh.bind_group_layout"),
            entries: &[
                entry(0, UNIFORM),
                entry(1, TEXTURE),
                entry(2, TEXTURE),
                entry(3, TEXTURE),
            ],
        });
        let pipeline = objects.render_pipeline(&PipelineDesc {
            label: "viewer.mesh.pipeline",
            shader: &shader,
            bind_group_layout: &layout,
            target,
            blend: None,
            depth_test: true,
        });
        let params = objects.uniform("viewer.mesh.params", std::mem::size_of::<MeshParams>());
        // Two triangles between every four neighbouring pixels.
        let quads = w.saturating_sub(1) * h.saturating_sub(1);
        Self {
            pipeline,
            layout,
            params,
            vertices: (quads * 6) as u32,
        }
    }

    /// The textures one surface is drawn from: colour, the disparity that places it, and the
    /// occlusion that shades it. Made once per set of textures, not per frame.
    pub fn bind(
        &self,
        objects: &Objects,
        label: &str,
        left: &wgpu::TextureView,
        geometry: &wgpu::TextureView,
        occlusion: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        objects.uniform_and_textures(
            label,
            &self.layout,
            &self.params,
            &[left, geometry, occlusion],
        )
    }

    /// Sets the camera and shading for the next submission.
    pub fn write_params(&self, queue: &wgpu::Queue, params: &MeshParams) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
    }

    /// Draws one surface into a pass that has the depth attachment.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, surface: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, surface, &[]);
        pass.draw(0..self.vertices, 0..1);
    }
}
