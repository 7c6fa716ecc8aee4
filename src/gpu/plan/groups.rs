//! The plan's own bind groups, one per (kernel layout, buffers) pair a dispatch uses, named by
//! [`GroupId`] so a dispatch says which it binds and the lookup cannot fail.

use std::ops::Range;

use super::buffers::PlanBuffers;
use super::layout::BandLayout;
use super::windows::Tensor;
use crate::gpu::gpu_frame::RefinedTextures;
use crate::gpu::kernels::{Kernels, PARAMS_BINDING_SIZE};
use crate::gpu::resources::Resources;
use crate::gpu::weights::DeviceWeights;
use crate::model::{drm_layers, DrmLayer, LayerId};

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
    /// OPM block 0 of this band: its window of the packed frame and the position tables into
    /// band A.
    OpmInput(usize),
    /// An OPM block reading this band and writing the other.
    OpmFrom(Band),
    /// Winograd input transform of this band into V.
    WinogradInput(Band),
    /// Winograd GEMM, V into M.
    WinogradGemm,
    /// Winograd output transform of M into this band.
    WinogradOutput(Band),
    /// The OPM head of this band: the last band buffer into lane M of its window of the packed
    /// frame.
    OpmHead(usize),
    /// DRM layer `0..7` (conv1 … conv6, head), row chunk `1` (windows.rs).
    Drm(usize, usize),
    /// Half mode: the packed canvas into its 2×2 means.
    Downsample,
    /// The fill fit's moments (and, chunk 0, its solve) over fusion row chunk `0`.
    FillFit(usize),
    /// Fusion into the output textures, row chunk `0`.
    Fuse(usize),
}

/// Rows `rows` of `buffer`, a tensor shaped `tensor`: the whole buffer when they are all its
/// rows, else a window at the rows' offset.
pub(super) fn rows<'a>(
    buffer: &'a wgpu::Buffer,
    tensor: &Tensor,
    rows: &Range<usize>,
) -> wgpu::BindingResource<'a> {
    if *rows == (0..tensor.rows) {
        return buffer.as_entire_binding();
    }
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: rows.start as u64 * tensor.row_bytes,
        size: wgpu::BufferSize::new(tensor.binding_bytes(rows)),
    })
}

/// Every bind group of a plan.
pub(super) struct PlanBindGroups {
    position: wgpu::BindGroup,
    opm_input: Vec<wgpu::BindGroup>,
    a_to_b: wgpu::BindGroup,
    b_to_a: wgpu::BindGroup,
    winograd_input_a: wgpu::BindGroup,
    winograd_input_b: wgpu::BindGroup,
    winograd_gemm: wgpu::BindGroup,
    winograd_output_a: wgpu::BindGroup,
    winograd_output_b: wgpu::BindGroup,
    opm_head: Vec<wgpu::BindGroup>,
    drm: Vec<Vec<wgpu::BindGroup>>,
    downsample: Option<wgpu::BindGroup>,
    fill_fit: Vec<wgpu::BindGroup>,
    fuse: Vec<wgpu::BindGroup>,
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
        let resources = buffers.iter().map(|b| b.as_entire_binding()).collect();
        self.resources(label, layout, resources)
    }

    fn resources(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        resources: Vec<wgpu::BindingResource<'_>>,
    ) -> wgpu::BindGroup {
        let mut entries = vec![params_entry(self.params)];
        entries.extend(
            resources
                .into_iter()
                .zip(1..)
                .map(|(resource, binding)| wgpu::BindGroupEntry { binding, resource }),
        );
        self.res.bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// A layer kernel's group: weights, input, output, extra (conv3x3.wgsl's binding order),
    /// then the weights as texels.
    fn layer(
        &self,
        label: &str,
        kernels: &Kernels,
        weights: &DeviceWeights,
        [input, output, extra]: [wgpu::BindingResource<'_>; 3],
    ) -> wgpu::BindGroup {
        let layout = &kernels.layouts.layer;
        let texels = wgpu::BindingResource::TextureView(&weights.texels);
        let resources = vec![
            weights.buffer.as_entire_binding(),
            input,
            output,
            extra,
            texels,
        ];
        self.resources(label, layout, resources)
    }
}

impl PlanBindGroups {
    /// Every bind group of a plan over `buffers`, `outputs` and the uploaded `params`, with
    /// the row windows of `layout`.
    pub fn new(
        res: &Resources,
        kernels: &Kernels,
        weights: &DeviceWeights,
        layout: &BandLayout,
        buffers: &PlanBuffers,
        outputs: &RefinedTextures,
        params: &wgpu::Buffer,
    ) -> Self {
        let build = GroupBuilder { res, params };
        let layer = |label: &str, [input, output, extra]: [&wgpu::Buffer; 3]| {
            let bindings = [input, output, extra].map(|b| b.as_entire_binding());
            build.layer(label, kernels, weights, bindings)
        };
        let windows = &layout.windows;
        let (a, b, pos) = (&buffers.band_a, &buffers.band_b, &buffers.position);
        let (v, m) = (&buffers.winograd_v, &buffers.winograd_m);
        // The blocks ping-pong A → B → A …; the head reads what the last block wrote.
        let head_input = match Band::read_by(weights.opm.len() - 1) {
            Band::A => a,
            Band::B => b,
        };
        let frame = buffers.network_frame();
        // One group per band; bands with the same window (all of them, when the packed frame
        // fits one binding) share it.
        let mut opm_input: Vec<wgpu::BindGroup> = Vec::new();
        let mut opm_head: Vec<wgpu::BindGroup> = Vec::new();
        for (band, window) in windows.opm.iter().enumerate() {
            if band > 0 && windows.opm[band - 1] == *window {
                opm_input.push(opm_input[band - 1].clone());
                opm_head.push(opm_head[band - 1].clone());
                continue;
            }
            let frame_rows = || rows(frame, &windows.network_frame, window);
            let (input_label, head_label) = (
                format!("dgor.bg.opm.input.band{band}"),
                format!("dgor.bg.opm.head.band{band}"),
            );
            let input = [frame_rows(), a.as_entire_binding(), pos.as_entire_binding()];
            opm_input.push(build.layer(&input_label, kernels, weights, input));
            let head = [
                head_input.as_entire_binding(),
                frame_rows(),
                pos.as_entire_binding(),
            ];
            opm_head.push(build.layer(&head_label, kernels, weights, head));
        }
        let drm = drm_groups(&build, kernels, weights, layout, buffers);
        let layouts = &kernels.layouts;
        Self {
            position: build.buffers("dgor.bg.position", &layouts.position, &[pos]),
            opm_input,
            a_to_b: layer("dgor.bg.opm.a_to_b", [a, b, pos]),
            b_to_a: layer("dgor.bg.opm.b_to_a", [b, a, pos]),
            winograd_input_a: layer("dgor.bg.opm.winograd_input_a", [a, v, pos]),
            winograd_input_b: layer("dgor.bg.opm.winograd_input_b", [b, v, pos]),
            winograd_gemm: layer("dgor.bg.opm.winograd_gemm", [v, m, pos]),
            winograd_output_a: layer("dgor.bg.opm.winograd_output_a", [m, a, pos]),
            winograd_output_b: layer("dgor.bg.opm.winograd_output_b", [m, b, pos]),
            opm_head,
            drm,
            downsample: buffers.half_frame.as_ref().map(|half| {
                build.buffers(
                    "dgor.bg.downsample",
                    &layouts.downsample,
                    &[&buffers.frame, half],
                )
            }),
            fill_fit: windows
                .fuse
                .iter()
                .enumerate()
                .map(|(chunk, c)| fill_fit_group(res, kernels, layout, buffers, params, (chunk, c)))
                .collect(),
            fuse: windows
                .fuse
                .iter()
                .enumerate()
                .map(|(chunk, c)| {
                    fuse_group(res, kernels, layout, buffers, outputs, params, (chunk, c))
                })
                .collect(),
        }
    }

    /// The bind group `id` names.
    pub fn get(&self, id: GroupId) -> &wgpu::BindGroup {
        match id {
            GroupId::Position => &self.position,
            GroupId::OpmInput(band) => &self.opm_input[band],
            GroupId::OpmFrom(Band::A) => &self.a_to_b,
            GroupId::OpmFrom(Band::B) => &self.b_to_a,
            GroupId::WinogradInput(Band::A) => &self.winograd_input_a,
            GroupId::WinogradInput(Band::B) => &self.winograd_input_b,
            GroupId::WinogradGemm => &self.winograd_gemm,
            GroupId::WinogradOutput(Band::A) => &self.winograd_output_a,
            GroupId::WinogradOutput(Band::B) => &self.winograd_output_b,
            GroupId::OpmHead(band) => &self.opm_head[band],
            GroupId::Drm(layer, chunk) => &self.drm[layer][chunk],
            GroupId::Downsample => self
                .downsample
                .as_ref()
                .expect("only half-resolution plans downsample"),
            GroupId::FillFit(chunk) => &self.fill_fit[chunk],
            GroupId::Fuse(chunk) => &self.fuse[chunk],
        }
    }
}

/// Per DRM layer and row chunk: (input, output, extra) windows; `extra` is the skip tensor of
/// a layer that adds one (conv5: conv2's output, over conv5's output rows), else the position
/// table as a filler.
fn drm_groups(
    build: &GroupBuilder<'_>,
    kernels: &Kernels,
    weights: &DeviceWeights,
    layout: &BandLayout,
    buffers: &PlanBuffers,
) -> Vec<Vec<wgpu::BindGroup>> {
    let windows = &layout.windows;
    let drm = &buffers.drm;
    let tensors = &windows.drm_tensors;
    drm_layers()
        .iter()
        .enumerate()
        .map(|(l, spec)| {
            let LayerId::Drm(layer) = spec.id else {
                unreachable!("drm_layers lists the DRM")
            };
            let (input, input_tensor) = match l {
                0 => (buffers.network_frame(), &windows.network_frame),
                _ => (drm.output(DrmLayer::ALL[l - 1]), &tensors[l - 1]),
            };
            windows.drm[l]
                .iter()
                .enumerate()
                .map(|(chunk, c)| {
                    let extra = match spec.skip {
                        Some(skip) => rows(drm.output(skip), &tensors[skip.index()], &c.output),
                        None => buffers.position.as_entire_binding(),
                    };
                    let bindings = [
                        rows(input, input_tensor, &c.input),
                        rows(drm.output(layer), &tensors[l], &c.output),
                        extra,
                    ];
                    let label = format!("dgor.bg.drm.{}.chunk{chunk}", layer.name());
                    build.layer(&label, kernels, weights, bindings)
                })
                .collect()
        })
        .collect()
}

/// The fill fit reads the packed frame and K/B of chunk `c`'s rows (as the fusion binds them;
/// in half mode also the half frame, binding 5) and writes the partials and stats.
fn fill_fit_group(
    res: &Resources,
    kernels: &Kernels,
    layout: &BandLayout,
    buffers: &PlanBuffers,
    params: &wgpu::Buffer,
    (chunk, c): (usize, &super::windows::Chunk),
) -> wgpu::BindGroup {
    let windows = &layout.windows;
    let kb = windows.drm_tensors.last().expect("the DRM has layers");
    let mut inputs = vec![
        buffers.stats.as_entire_binding(),
        rows(&buffers.frame, &windows.frame, &c.input),
        rows(buffers.drm.scale_shift(), kb, &c.output),
        buffers.partials.as_entire_binding(),
    ];
    // Half mode: K/B above are the half-resolution ones, M comes from the half frame.
    inputs.extend(
        buffers
            .half_frame
            .as_ref()
            .map(|half| half.as_entire_binding()),
    );
    let layout = match buffers.half_frame {
        Some(_) => &kernels.layouts.fill_fit_upsampled,
        None => &kernels.layouts.fill_fit,
    };
    let entries: Vec<_> = std::iter::once(params_entry(params))
        .chain(
            inputs
                .into_iter()
                .zip(1..)
                .map(|(resource, binding)| wgpu::BindGroupEntry { binding, resource }),
        )
        .collect();
    res.bind_group(&wgpu::BindGroupDescriptor {
        label: Some(&format!("dgor.bg.fill_fit.chunk{chunk}")),
        layout,
        entries: &entries,
    })
}

/// Fusion reads stats, the packed frame and K/B (and in half mode the half frame, binding 7)
/// and writes the three output textures (bindings 4–6); chunk `c` binds its rows.
fn fuse_group(
    res: &Resources,
    kernels: &Kernels,
    layout: &BandLayout,
    buffers: &PlanBuffers,
    outputs: &RefinedTextures,
    params: &wgpu::Buffer,
    (chunk, c): (usize, &super::windows::Chunk),
) -> wgpu::BindGroup {
    let windows = &layout.windows;
    let mut entries = vec![params_entry(params)];
    let inputs = [
        buffers.stats.as_entire_binding(),
        rows(&buffers.frame, &windows.frame, &c.input),
        rows(
            buffers.drm.scale_shift(),
            windows.drm_tensors.last().expect("the DRM has layers"),
            &c.output,
        ),
    ];
    entries.extend(
        inputs
            .into_iter()
            .zip(1..)
            .map(|(resource, binding)| wgpu::BindGroupEntry { binding, resource }),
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
        label: Some(&format!("dgor.bg.fuse.chunk{chunk}")),
        layout,
        entries: &entries,
    })
}
