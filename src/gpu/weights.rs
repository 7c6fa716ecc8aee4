//! The network's weights on the device: one storage buffer of packed vec4, with per-layer
//! offsets, and the same vec4 as the texels of a read-only storage texture.

use super::kernels::pack::{drm_input_lanes, groups, identity_lanes, opm_input_lanes};
use super::kernels::{coop, deconv_tiled, direct, tiled, winograd};
use super::precision::Precision;
use super::resources::Resources;
use super::selection::{self, WeightLayout};
use crate::error::{Error, Result};
use crate::model::{DrmLayer, LayerId, ModelConfig};
use crate::weights::{FoldedLayer, Weights};

/// Texels per row of the weight texture: weight vec4 `i` is texel (i % this, i / this)
/// (`WEIGHT_TEXELS_PER_ROW` in shaders/weight_texels.wgsl, checked by the kernel tests). Within
/// WebGPU's default 2D texture limit of 8192; a device created with lower limits is refused at
/// upload.
pub const WEIGHT_TEXELS_PER_ROW: usize = 4096;

/// Rows of the weight texture for `vec4s` packed weights: at least one, the last zero-padded.
pub fn texel_rows(vec4s: usize) -> usize {
    vec4s.div_ceil(WEIGHT_TEXELS_PER_ROW).max(1)
}

/// Where one layer's data sits in the weights buffer, in vec4 units.
#[derive(Clone, Debug)]
pub struct LayerSlot {
    /// First bias vec4.
    pub bias_offset: u32,
    /// Channel groups of the tensor the layer reads.
    pub cin_groups: u32,
    /// Output channel groups.
    pub cout_groups: u32,
    /// First weight of each layout packed for the layer (`selection::weight_layouts`; the
    /// direct one always).
    packed: Vec<(WeightLayout, u32)>,
}

impl LayerSlot {
    /// First weight of `layout`; plans choose only layouts the selection packed (its tests
    /// check that).
    pub fn weight_offset(&self, layout: WeightLayout) -> u32 {
        self.packed
            .iter()
            .find(|(packed, _)| *packed == layout)
            .map(|&(_, offset)| offset)
            .unwrap_or_else(|| panic!("{layout:?} weights were not packed for this layer"))
    }
}

/// Uploaded weights.
pub struct DeviceWeights {
    /// All layers, packed back to back.
    pub buffer: wgpu::Buffer,
    /// The same vec4 as the texels of a read-only Rgba32Float storage texture
    /// ([`WEIGHT_TEXELS_PER_ROW`] per row), for the kernels that read weights through
    /// shaders/weight_texels.wgsl.
    pub texels: wgpu::TextureView,
    /// OPM blocks 0–5, then the head.
    pub opm: Vec<LayerSlot>,
    /// DRM conv1–conv6, then the head.
    pub drm: Vec<LayerSlot>,
    /// OPM block 0's position weights, for the position terms of plans whose block 0 runs
    /// conv3x3_tiled16_opm_input (N a positive multiple of 4).
    pub position_weights: Option<tiled::PositionWeights>,
    /// The checkpoint's settings.
    pub config: ModelConfig,
    /// `(K, B)` where the DRM's head is constant ([`Weights::constant_drm_head`]).
    pub constant_drm_head: Option<[f32; 2]>,
}

impl DeviceWeights {
    /// Packs and uploads a checkpoint; fails only where the weight texture would be taller
    /// than the device allows.
    /// With [`Precision::F16`] the OPM's convolution weights are rounded to f16 first (after
    /// BatchNorm was folded in f32; the biases stay f32, added once to each f32 sum).
    pub fn upload(
        res: &Resources,
        queue: &wgpu::Queue,
        weights: &Weights,
        precision: Precision,
    ) -> Result<Self> {
        let mut data: Vec<[f32; 4]> = Vec::new();
        let n = weights.config().position_channels_per_axis;
        let mut push = |layer: &FoldedLayer, lanes: Vec<Option<usize>>| {
            let mut packed = Vec::new();
            let mut bias_offset = 0;
            for layout in selection::weight_layouts(&layer.spec, n) {
                packed.push((layout, data.len() as u32));
                data.extend(match layout {
                    WeightLayout::Direct => direct::pack_weights(layer, &lanes),
                    WeightLayout::Tiled => tiled::pack_weights(layer, &lanes),
                    WeightLayout::TiledHead => tiled::pack_head_weights(layer, &lanes),
                    WeightLayout::DeconvTiled => deconv_tiled::pack_weights(layer, &lanes),
                    WeightLayout::Winograd => winograd::pack_weights(layer, &lanes),
                    WeightLayout::Coop => coop::pack_weights(layer),
                });
                if layout == WeightLayout::Direct {
                    bias_offset = data.len() as u32;
                    data.extend(direct::pack_bias(layer));
                }
            }
            LayerSlot {
                bias_offset,
                cin_groups: (lanes.len() / 4) as u32,
                cout_groups: groups(layer.spec.cout) as u32,
                packed,
            }
        };
        let rounded: Vec<FoldedLayer>;
        let opm_layers = match precision {
            Precision::F32 => weights.opm(),
            Precision::F16 => {
                rounded = weights.opm().iter().map(rounded_to_f16).collect();
                &rounded
            }
        };
        // The lanes of the tensor each layer reads: the packed frame's for OPM block 0 and DRM
        // conv1, the previous layer's channels otherwise.
        let opm = opm_layers
            .iter()
            .map(|l| match l.spec.id {
                LayerId::OpmBlock(0) => push(l, opm_input_lanes(n)),
                _ => push(l, identity_lanes(l.spec.cin)),
            })
            .collect();
        let drm = weights
            .drm()
            .iter()
            .map(|l| match l.spec.id {
                LayerId::Drm(DrmLayer::Conv1) => push(l, drm_input_lanes()),
                _ => push(l, identity_lanes(l.spec.cin)),
            })
            .collect();
        let buffer = res.buffer_init(
            "dgor.weights",
            bytemuck::cast_slice(&data),
            wgpu::BufferUsages::STORAGE,
        );
        let texels = upload_texels(res, queue, data)?;
        let position_weights =
            (n > 0 && n % 4 == 0).then(|| tiled::PositionWeights::of(&opm_layers[0], n));
        Ok(Self {
            buffer,
            texels,
            opm,
            drm,
            position_weights,
            config: weights.config().clone(),
            constant_drm_head: weights.constant_drm_head(),
        })
    }
}

/// `layer` with each weight rounded to the nearest f16 (ties to even); the bias as it is.
fn rounded_to_f16(layer: &FoldedLayer) -> FoldedLayer {
    FoldedLayer {
        spec: layer.spec.clone(),
        weight: layer
            .weight
            .iter()
            .map(|&w| half::f16::from_f32(w).to_f32())
            .collect(),
        bias: layer.bias.clone(),
    }
}

/// The weight texture: `texels` (the packed weights) row by row, the last row zero-padded.
fn upload_texels(
    res: &Resources,
    queue: &wgpu::Queue,
    mut texels: Vec<[f32; 4]>,
) -> Result<wgpu::TextureView> {
    let rows = texel_rows(texels.len());
    let limit = res.device().limits().max_texture_dimension_2d as usize;
    if rows.max(WEIGHT_TEXELS_PER_ROW) > limit {
        return Err(Error::DeviceLimit(format!(
            "the packed weights need a texture of {rows} rows of {WEIGHT_TEXELS_PER_ROW} texels, \
             the device allows {limit} per side"
        )));
    }
    texels.resize(rows * WEIGHT_TEXELS_PER_ROW, [0.0; 4]);
    let texture = res.texture_init(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("dgor.weights.texels"),
            size: wgpu::Extent3d {
                width: WEIGHT_TEXELS_PER_ROW as u32,
                height: rows as u32,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::STORAGE_BINDING,
            view_formats: &[],
        },
        bytemuck::cast_slice(&texels),
    );
    Ok(texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("dgor.weights.texels"),
        ..Default::default()
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texel_rows_hold_every_vec4() {
        assert_eq!(texel_rows(0), 1);
        assert_eq!(texel_rows(1), 1);
        assert_eq!(texel_rows(WEIGHT_TEXELS_PER_ROW), 1);
        assert_eq!(texel_rows(WEIGHT_TEXELS_PER_ROW + 1), 2);
    }
}
