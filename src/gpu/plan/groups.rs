//! The plan's own bind groups, one per (kernel layout, buffers) pair a dispatch uses, named by
//! [`GroupId`] so a dispatch says which it binds and the lookup cannot fail.

use super::buffers::PlanBuffers;
use crate::gpu::gpu_frame::RefinedTextures;
use crate::gpu::kernels::{Kernels, PARAMS_BINDING_SIZE};
use crate::gpu::resources::Resources;
use crate::gpu::weights::DeviceWeights;

/// One of the two OPM band buffers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Band {
    /// `dgor.opm.band_a` (block 0 writes it).
    A,
    /// `dgor.opm.band_b`.
    B,
}

impl Band {
    /// The band buffer OPM layer `layer` (≥ 1) reads; it writes the other one.
    pub fn read_by(layer: usize) -> Self {
        if layer % 2 == 1 {
            Band::A
        } else {
            Band::B
        }
    }
}

/// Which of the plan's bind groups a dispatch uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GroupId {
    /// The position-table kernel.
    Position,
    /// OPM block 0: the packed frame and the position tables into band A.
    OpmInput,
    /// An OPM block reading this band and writing the other.
    OpmFrom(Band),
    /// Winograd input transform of this band into V.
    WinogradInput(Band),
    /// Winograd GEMM, V into M.
    WinogradGemm,
    /// Winograd output transform of M into this band.
    WinogradOutput(Band),
    /// The OPM head: the last band into lane M of the packed frame.
    OpmHead,
    /// DRM layer `0..7` (conv1 … conv6, head).
    Drm(usize),
    /// Half mode: the packed canvas into its 2×2 means.
    Downsample,
    /// Fusion into the output textures.
    Fuse,
}

/// The DRM layers' (input, output, extra) buffers in order conv1 … head; `extra` is the skip
/// tensor of conv5, only a filler for conv6 and the position table otherwise.
fn drm_bindings(buffers: &PlanBuffers) -> [[&wgpu::Buffer; 3]; 7] {
    let drm = &buffers.drm;
    let position = &buffers.position;
    [
        [buffers.network_frame(), &drm.conv1, position],
        [&drm.conv1, &drm.pre, position],
        [&drm.pre, &drm.conv3, position],
        [&drm.conv3, &drm.low, position],
        [&drm.low, &drm.post, &drm.pre],
        [&drm.post, &drm.up, &drm.pre],
        [&drm.up, &drm.scale_shift, position],
    ]
}

/// Every bind group of a plan.
pub(super) struct PlanBindGroups {
    position: wgpu::BindGroup,
    opm_input: wgpu::BindGroup,
    a_to_b: wgpu::BindGroup,
    b_to_a: wgpu::BindGroup,
    winograd_input_a: wgpu::BindGroup,
    winograd_input_b: wgpu::BindGroup,
    winograd_gemm: wgpu::BindGroup,
    winograd_output_a: wgpu::BindGroup,
    winograd_output_b: wgpu::BindGroup,
    opm_head: wgpu::BindGroup,
    drm: [wgpu::BindGroup; 7],
    downsample: Option<wgpu::BindGroup>,
    fuse: wgpu::BindGroup,
}

/// The params uniform at binding 0, bound at a dynamic offset.
pub(super) fn params_entry(params: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: params,
            offset: 0,
            size: wgpu::BufferSize::new(PARAMS_BINDING_SIZE),
        }),
    }
}

/// Builds bind groups of the params uniform followed by buffers at bindings 1, 2, ….
struct GroupBuilder<'a> {
    res: &'a Resources,
    params: &'a wgpu::Buffer,
}

impl GroupBuilder<'_> {
    fn buffers(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let mut entries = vec![params_entry(self.params)];
        entries.extend(
            buffers
                .iter()
                .zip(1..)
                .map(|(buffer, binding)| wgpu::BindGroupEntry {
                    binding,
                    resource: buffer.as_entire_binding(),
                }),
        );
        self.res.bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// A layer kernel's group: weights, input, output, extra (conv3x3.wgsl's binding order).
    fn layer(
        &self,
        label: &str,
        kernels: &Kernels,
        weights: &DeviceWeights,
        [input, output, extra]: [&wgpu::Buffer; 3],
    ) -> wgpu::BindGroup {
        let layout = &kernels.layouts.layer;
        self.buffers(label, layout, &[&weights.buffer, input, output, extra])
    }
}

impl PlanBindGroups {
    /// Every bind group of a plan over `buffers`, `outputs` and the uploaded `params`.
    pub fn new(
        res: &Resources,
        kernels: &Kernels,
        weights: &DeviceWeights,
        buffers: &PlanBuffers,
        outputs: &RefinedTextures,
        params: &wgpu::Buffer,
    ) -> Self {
        let build = GroupBuilder { res, params };
        let layer = |label: &str, bindings: [&wgpu::Buffer; 3]| {
            build.layer(label, kernels, weights, bindings)
        };
        let (a, b, pos) = (&buffers.band_a, &buffers.band_b, &buffers.position);
        let (v, m) = (&buffers.winograd_v, &buffers.winograd_m);
        // The blocks ping-pong A → B → A …; the head reads what the last block wrote.
        let head_input = match Band::read_by(weights.opm.len() - 1) {
            Band::A => a,
            Band::B => b,
        };
        let drm_labels = ["conv1", "conv2", "conv3", "conv4", "conv5", "conv6", "head"];
        let drm = drm_bindings(buffers)
            .into_iter()
            .zip(drm_labels)
            .map(|(bindings, name)| layer(&format!("dgor.bg.drm.{name}"), bindings))
            .collect::<Vec<_>>()
            .try_into()
            .unwrap_or_else(|_| unreachable!("seven DRM layers"));
        let layouts = &kernels.layouts;
        Self {
            position: build.buffers("dgor.bg.position", &layouts.position, &[pos]),
            opm_input: layer("dgor.bg.opm.input", [buffers.network_frame(), a, pos]),
            a_to_b: layer("dgor.bg.opm.a_to_b", [a, b, pos]),
            b_to_a: layer("dgor.bg.opm.b_to_a", [b, a, pos]),
            winograd_input_a: layer("dgor.bg.opm.winograd_input_a", [a, v, pos]),
            winograd_input_b: layer("dgor.bg.opm.winograd_input_b", [b, v, pos]),
            winograd_gemm: layer("dgor.bg.opm.winograd_gemm", [v, m, pos]),
            winograd_output_a: layer("dgor.bg.opm.winograd_output_a", [m, a, pos]),
            winograd_output_b: layer("dgor.bg.opm.winograd_output_b", [m, b, pos]),
            opm_head: layer(
                "dgor.bg.opm.head",
                [head_input, buffers.network_frame(), pos],
            ),
            drm,
            downsample: buffers.half_frame.as_ref().map(|half| {
                build.buffers(
                    "dgor.bg.downsample",
                    &layouts.downsample,
                    &[&buffers.frame, half],
                )
            }),
            fuse: fuse_group(res, kernels, buffers, outputs, params),
        }
    }

    /// The bind group `id` names.
    pub fn get(&self, id: GroupId) -> &wgpu::BindGroup {
        match id {
            GroupId::Position => &self.position,
            GroupId::OpmInput => &self.opm_input,
            GroupId::OpmFrom(Band::A) => &self.a_to_b,
            GroupId::OpmFrom(Band::B) => &self.b_to_a,
            GroupId::WinogradInput(Band::A) => &self.winograd_input_a,
            GroupId::WinogradInput(Band::B) => &self.winograd_input_b,
            GroupId::WinogradGemm => &self.winograd_gemm,
            GroupId::WinogradOutput(Band::A) => &self.winograd_output_a,
            GroupId::WinogradOutput(Band::B) => &self.winograd_output_b,
            GroupId::OpmHead => &self.opm_head,
            GroupId::Drm(layer) => &self.drm[layer],
            GroupId::Downsample => self
                .downsample
                .as_ref()
                .expect("only half-resolution plans downsample"),
            GroupId::Fuse => &self.fuse,
        }
    }
}

/// Fusion reads stats, the packed frame and K/B (and in half mode the half frame, binding 7)
/// and writes the three output textures (bindings 4–6).
fn fuse_group(
    res: &Resources,
    kernels: &Kernels,
    buffers: &PlanBuffers,
    outputs: &RefinedTextures,
    params: &wgpu::Buffer,
) -> wgpu::BindGroup {
    let mut entries = vec![params_entry(params)];
    let inputs = [&buffers.stats, &buffers.frame, &buffers.drm.scale_shift];
    entries.extend(
        inputs
            .into_iter()
            .zip(1..)
            .map(|(buffer, binding)| wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            }),
    );
    entries.extend(outputs.all().into_iter().zip(4..).map(|(output, binding)| {
        wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(&output.view),
        }
    }));
    if let Some(half) = &buffers.half_frame {
        entries.push(wgpu::BindGroupEntry {
            binding: 7,
            resource: half.as_entire_binding(),
        });
    }
    let layout = if buffers.half_frame.is_some() {
        &kernels.layouts.fuse_upsampled
    } else {
        &kernels.layouts.fuse
    };
    res.bind_group(&wgpu::BindGroupDescriptor {
        label: Some("dgor.bg.fuse"),
        layout,
        entries: &entries,
    })
}
