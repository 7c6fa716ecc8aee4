//! The bind groups of the kernels that read the host's input resources (reduce, pack), cached by
//! resource identity.
//!
//! The cache holds clones of the host's handles (a texture view, two textures or buffers per
//! entry), so the last [`INPUT_CACHE`] input sets a plan has seen stay alive until they are
//! evicted or the plan is dropped (when the frame size changes or the Refiner is dropped). A host
//! that reuses or rotates a few frame textures thus creates no bind group per frame.

use super::buffers::PlanBuffers;
use super::groups::{params_entry, rows};
use super::layout::BandLayout;
use crate::gpu::gpu_frame::{GpuFrame, GpuMap};
use crate::gpu::kernels::Kernels;
use crate::gpu::resources::Resources;

/// Input sets (left view, disparity, depth) whose bind groups stay cached.
const INPUT_CACHE: usize = 4;

/// Identity of a frame's input map (a cheap handle clone, compared by id).
#[derive(Clone, PartialEq, Eq)]
enum MapKey {
    Texture(wgpu::TextureView),
    Buffer(wgpu::Buffer),
}

impl From<GpuMap<'_>> for MapKey {
    fn from(map: GpuMap<'_>) -> Self {
        match map {
            GpuMap::Texture(view) => MapKey::Texture(view.clone()),
            GpuMap::Buffer(buffer) => MapKey::Buffer(buffer.clone()),
        }
    }
}

impl MapKey {
    fn resource(&self) -> wgpu::BindingResource<'_> {
        match self {
            MapKey::Texture(view) => wgpu::BindingResource::TextureView(view),
            MapKey::Buffer(buffer) => buffer.as_entire_binding(),
        }
    }
}

#[derive(Clone, PartialEq, Eq)]
struct InputKey {
    left: wgpu::TextureView,
    disparity: MapKey,
    depth: MapKey,
}

/// The reduce and pack bind groups of one input set.
pub(super) struct InputGroups {
    key: InputKey,
    /// The mean reduction's bind group.
    pub reduce: wgpu::BindGroup,
    /// The packing kernel's bind groups, one per row chunk of the packed frame.
    pub pack: Vec<wgpu::BindGroup>,
}

/// The most recently used input sets' bind groups.
#[derive(Default)]
pub(super) struct InputCache {
    entries: Vec<InputGroups>,
}

impl InputCache {
    /// The bind groups for this frame's resources, built on first sight.
    pub fn groups(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        plan: (&BandLayout, &PlanBuffers),
        params: &wgpu::Buffer,
        frame: &GpuFrame<'_>,
        textures: bool,
    ) -> &InputGroups {
        let key = InputKey {
            left: frame.left.clone(),
            disparity: frame.disparity.into(),
            depth: frame.depth.into(),
        };
        if let Some(index) = self.entries.iter().position(|g| g.key == key) {
            return &self.entries[index];
        }
        if self.entries.len() == INPUT_CACHE {
            self.entries.remove(0);
        }
        let groups = build(res, kernels, plan, params, key, textures);
        self.entries.push(groups);
        self.entries.last().expect("just pushed")
    }
}

fn build(
    res: &Resources,
    kernels: &Kernels,
    (layout, buffers): (&BandLayout, &PlanBuffers),
    params: &wgpu::Buffer,
    key: InputKey,
    textures: bool,
) -> InputGroups {
    let layouts = &kernels.layouts;
    // The maps sit at their own bindings for textures and for buffers (pack.wgsl, reduce.wgsl).
    let (reduce_layout, pack_layout, reduce_maps, pack_maps) = if textures {
        (&layouts.reduce_textures, &layouts.pack_textures, 5, 6)
    } else {
        (&layouts.reduce_buffers, &layouts.pack_buffers, 3, 4)
    };
    let entry = |binding, resource| wgpu::BindGroupEntry { binding, resource };
    let reduce = res.bind_group(&wgpu::BindGroupDescriptor {
        label: Some("dgor.bg.reduce"),
        layout: reduce_layout,
        entries: &[
            params_entry(params),
            entry(1, buffers.partials.as_entire_binding()),
            entry(2, buffers.stats.as_entire_binding()),
            entry(reduce_maps, key.disparity.resource()),
            entry(reduce_maps + 1, key.depth.resource()),
        ],
    });
    let windows = &layout.windows;
    let pack = windows
        .pack
        .iter()
        .enumerate()
        .map(|(chunk, c)| {
            res.bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("dgor.bg.pack.chunk{chunk}")),
                layout: pack_layout,
                entries: &[
                    params_entry(params),
                    entry(1, buffers.stats.as_entire_binding()),
                    entry(2, wgpu::BindingResource::TextureView(&key.left)),
                    entry(3, rows(&buffers.frame, &windows.frame, &c.output)),
                    entry(pack_maps, key.disparity.resource()),
                    entry(pack_maps + 1, key.depth.resource()),
                ],
            })
        })
        .collect();
    InputGroups { key, reduce, pack }
}
