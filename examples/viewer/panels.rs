//! The 2D view: the left image, the coarse and refined disparity and the occlusion as flat
//! panels (examples/viewer/panels.wgsl).

use bytemuck::{Pod, Zeroable};

use crate::objects::{entry, Objects, PipelineDesc, TEXTURE, UNIFORM};

/// Keep in sync with `PanelParams` in examples/viewer/panels.wgsl (tests/viewer_render.rs checks).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct PanelParams {
    /// 0: all four panels; 1–4: one of them over the whole window.
    pub mode: u32,
    pub frame_width: u32,
    pub frame_height: u32,
    pub _pad0: u32,
    /// The disparity range the colour map spans.
    pub range_min: f32,
    pub range_max: f32,
    pub _pad1: [u32; 2],
}

/// The panel pipeline and its parameters.
pub struct Panels {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
}

impl Panels {
    pub fn new(objects: &Objects, target: wgpu::TextureFormat) -> Self {
        let shader = objects.shader("viewer.panels.shader", include_str!("panels.wgsl"));
        let layout = objects.bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer.panels.bind_group_layout"),
            entries: &[
                entry(0, UNIFORM),
                entry(1, TEXTURE),
                entry(2, TEXTURE),
                entry(3, TEXTURE),
                entry(4, TEXTURE),
            ],
        });
        let pipeline = objects.render_pipeline(&PipelineDesc {
            label: "viewer.panels.pipeline",
            shader: &shader,
            bind_group_layout: &layout,
            target,
            blend: None,
            depth_test: false,
        });
        let params = objects.uniform("viewer.panels.params", std::mem::size_of::<PanelParams>());
        Self {
            pipeline,
            layout,
            params,
        }
    }

    /// The four textures the panels show, bound once.
    pub fn bind(
        &self,
        objects: &Objects,
        [left, coarse, refined, occlusion]: [&wgpu::TextureView; 4],
    ) -> wgpu::BindGroup {
        objects.uniform_and_textures(
            "viewer.panels.bind_group",
            &self.layout,
            &self.params,
            &[left, coarse, refined, occlusion],
        )
    }

    pub fn write_params(&self, queue: &wgpu::Queue, params: &PanelParams) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, bind_group: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
