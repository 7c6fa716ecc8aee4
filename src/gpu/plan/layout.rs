//! How a frame is cut up for the device: the canvases, the OPM's row bands with their halos, and
//! the Winograd chunks. Pure arithmetic on the device's limits and the layers' shapes, so it is
//! tested without a GPU (ARCHITECTURE.md "Bands").

use std::ops::Range;

use super::windows::{FrameWindows, WindowInputs, WindowLimits};
use super::BandOptions;
use crate::frame::Size;
use crate::gpu::kernels::reduce::{PARTIAL_BYTES, STATS_BYTES};
use crate::gpu::kernels::winograd::{GEMM_TILES, TILE as WINOGRAD_TILE, XI_COUNT};
use crate::model::{canvas_size, LayerSpec};
use crate::{Error, Result};

/// Bytes per vec4 channel group of one pixel.
pub(crate) const GROUP_BYTES: u64 = 16;
/// Upper bound on each of the Winograd scratch buffers V and M (the binding limit applies too).
/// Every chunk of tile rows costs three dispatches, and each dispatch ~1 µs of host CPU in
/// wgpu's encode and finish, so the scratch is as large as lavapipe's 128 MiB bindings: at
/// 1280×1024 a frame is 206 dispatches instead of 608 with 32 MiB (docs/PERFORMANCE.md), for
/// 190 MiB more device memory. Embedders short of memory cap the chunks with
/// `BandOptions::max_winograd_tile_rows`.
pub const WINOGRAD_SCRATCH_BYTES: u64 = 128 << 20;

/// The device limits a layout respects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct DeviceLimits {
    /// Largest storage binding in bytes (no larger than a buffer).
    pub max_binding: u64,
    /// Largest buffer in bytes.
    pub max_buffer: u64,
    /// Alignment of a storage binding's offset in bytes.
    pub offset_alignment: u64,
    /// Workgroups per dispatch dimension.
    pub max_workgroups: usize,
    /// Largest side of a 2-D texture.
    pub max_texture_side: usize,
}

impl DeviceLimits {
    /// The limits of a device that matter to a plan.
    pub fn of(limits: &wgpu::Limits) -> Self {
        Self {
            max_binding: limits
                .max_storage_buffer_binding_size
                .min(limits.max_buffer_size),
            max_buffer: limits.max_buffer_size,
            offset_alignment: limits.min_storage_buffer_offset_alignment as u64,
            max_workgroups: limits.max_compute_workgroups_per_dimension as usize,
            max_texture_side: limits.max_texture_dimension_2d as usize,
        }
    }
}

/// What the layout needs to know of one OPM layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct OpmShape {
    /// Input channel groups of 4.
    pub cin_groups: u32,
    /// Output channel groups of 4.
    pub cout_groups: u32,
    /// The layer runs as Winograd in this plan.
    pub winograd: bool,
}

/// What the layout needs to know of the network.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct NetworkShape {
    /// The OPM's layers: blocks, then the head.
    pub opm: Vec<OpmShape>,
    /// The DRM's layers (`model::drm_layers`).
    pub drm: Vec<LayerSpec>,
    /// Position channels per axis.
    pub position_per_axis: usize,
}

/// One device buffer of a plan: its size and its largest binding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BufferNeed {
    /// The buffer's label.
    pub label: &'static str,
    /// Its bytes.
    pub bytes: u64,
    /// Bytes of its largest binding (a window of the rows, or the whole buffer).
    pub largest_binding: u64,
}

/// The Winograd chunking of one plan: V and M hold one chunk of tile rows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct WinogradLayout {
    /// Tiles per tile row of the network canvas.
    pub tiles_x: usize,
    /// Tile rows per chunk for each OPM layer; 0 where the layer does not run as Winograd.
    pub chunk_tile_rows: Vec<usize>,
    /// Bytes of the V scratch buffer (0 when no layer runs as Winograd).
    pub v_bytes: u64,
    /// Bytes of the M scratch buffer.
    pub m_bytes: u64,
}

/// Sizes of a plan's buffers, as [`BandLayout::new`] computed them.
struct BufferSizes<'a> {
    partial_count: usize,
    position: u64,
    band: u64,
    winograd: &'a WinogradLayout,
    half_frame: Option<u64>,
    /// The windowed buffers: (label, bytes, largest binding).
    windows: Vec<(&'static str, u64, u64)>,
}

/// Every storage buffer of a plan with its largest binding (the whole buffer but for the
/// windowed ones).
fn buffer_needs(sizes: BufferSizes<'_>) -> Vec<BufferNeed> {
    let whole = |label, bytes| BufferNeed {
        label,
        bytes,
        largest_binding: bytes,
    };
    let mut buffers = vec![
        whole(
            "dgor.reduce.partials",
            sizes.partial_count as u64 * PARTIAL_BYTES,
        ),
        whole("dgor.reduce.stats", STATS_BYTES),
        whole("dgor.position.tables", sizes.position),
        whole("dgor.opm.band_a", sizes.band),
        whole("dgor.opm.band_b", sizes.band),
        whole("dgor.opm.winograd_v", sizes.winograd.v_bytes),
        whole("dgor.opm.winograd_m", sizes.winograd.m_bytes),
    ];
    if let Some(bytes) = sizes.half_frame {
        buffers.push(whole("dgor.frame.half", bytes));
    }
    buffers.extend(
        sizes
            .windows
            .into_iter()
            .map(|(label, bytes, largest_binding)| BufferNeed {
                label,
                bytes,
                largest_binding,
            }),
    );
    buffers
}

/// The dispatch grids and textures of a frame fit the device: the reduction's partial sums and
/// the canvas rows within the workgroups per dimension, the frame within the texture side.
fn check_grid(
    frame: Size,
    canvas: Size,
    partial_count: usize,
    limits: &DeviceLimits,
) -> std::result::Result<(), String> {
    if partial_count > limits.max_workgroups || canvas.height.div_ceil(8) > limits.max_workgroups {
        return Err("exceeds the workgroups-per-dimension limit".into());
    }
    let side = limits.max_texture_side;
    if frame.width > side || frame.height > side {
        return Err(format!("textures are limited to {side} pixels per side"));
    }
    Ok(())
}

/// Canvases, bands and chunks of one plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct BandLayout {
    /// The frame.
    pub frame: Size,
    /// The frame's canvas (multiples of 4).
    pub canvas: Size,
    /// The network runs on the canvas's 2×2 means (ARCHITECTURE.md "Half-resolution mode").
    pub half_resolution: bool,
    /// The canvas the network runs on: the canvas, or in half mode the canvas of its 2×2 means.
    pub network: Size,
    /// Rows each OPM layer but the head adds on either side of a band (one per layer after it).
    pub halo: usize,
    /// Head rows per band.
    pub band_rows: usize,
    /// Bands.
    pub band_count: usize,
    /// Rows a band buffer holds: a band and both halos, at most the canvas.
    pub band_buffer_rows: usize,
    /// Bytes of one network-canvas row of the widest OPM activation.
    pub row_bytes: u64,
    /// Workgroups of the mean reduction's first pass (one partial sum each).
    pub partial_count: usize,
    /// Workgroups of one fill-fit moments pass (docs/MODEL.md §4.4), over every fusion chunk:
    /// its chunks' partials, in chunk order.
    pub fill_partials: Vec<usize>,
    /// The Winograd chunks.
    pub winograd: WinogradLayout,
    /// The row windows of the whole-canvas buffers.
    pub windows: FrameWindows,
    /// Every storage buffer the plan creates.
    pub buffers: Vec<BufferNeed>,
}

impl BandLayout {
    /// The layout of `frame` for OPM layers `opm` (blocks, then the head) on a device with
    /// `limits`; `pixels_per_partial` is what one workgroup of the mean reduction sums.
    pub fn new(
        frame: Size,
        half_resolution: bool,
        shape: &NetworkShape,
        limits: DeviceLimits,
        options: BandOptions,
        pixels_per_partial: u64,
    ) -> Result<Self> {
        let too_large = |what: String| {
            Error::DeviceLimit(format!(
                "frame {}×{} too large: {what}",
                frame.width, frame.height
            ))
        };
        let opm = &shape.opm[..];
        let canvas = canvas_size(frame);
        let network = if half_resolution {
            canvas_size(Size::new(canvas.width / 2, canvas.height / 2))
        } else {
            canvas
        };
        let halo = opm.len().saturating_sub(1);
        let widest = opm.iter().map(|s| s.cout_groups as u64).max().unwrap_or(1);
        let row_bytes = network.width as u64 * widest * GROUP_BYTES;
        let band_limit = limits
            .max_binding
            .min(options.max_band_bytes.unwrap_or(u64::MAX));
        let band_rows = band_rows(network.height, halo, row_bytes, band_limit, options);
        if band_rows == 0 {
            return Err(too_large(format!(
                "one OPM row band needs {} bytes, the limit is {band_limit}",
                row_bytes * (2 * halo as u64 + 1)
            )));
        }
        let band_buffer_rows = (band_rows + 2 * halo).min(network.height);
        let partial_count = frame.pixels().div_ceil(pixels_per_partial) as usize;
        check_grid(frame, canvas, partial_count, &limits).map_err(too_large)?;
        let winograd = WinogradLayout::new(network, band_buffer_rows, opm, limits, options)
            .map_err(too_large)?;
        let band_count = network.height.div_ceil(band_rows);
        let opm_input_rows: Vec<Range<usize>> = (0..band_count)
            .map(|band| {
                widen(
                    band_range(band, band_rows, network.height),
                    halo,
                    network.height,
                )
            })
            .collect();
        let window_limits = WindowLimits {
            max_binding: limits
                .max_binding
                .min(options.max_window_bytes.unwrap_or(u64::MAX)),
            alignment: limits.offset_alignment,
        };
        let windows = FrameWindows::new(
            &WindowInputs {
                frame,
                canvas,
                network,
                half_resolution,
                drm: &shape.drm,
                opm_input_rows: &opm_input_rows,
            },
            &window_limits,
        )
        .map_err(too_large)?;
        let band_bytes = band_buffer_rows as u64 * row_bytes;
        let fill_partials: Vec<usize> = windows
            .fuse
            .iter()
            .map(|c| (frame.width * c.rows.len()).div_ceil(pixels_per_partial as usize))
            .collect();
        let buffers = buffer_needs(BufferSizes {
            partial_count: partial_count.max(fill_partials.iter().sum()),
            position: position_bytes(shape, network),
            band: band_bytes,
            winograd: &winograd,
            half_frame: half_resolution.then(|| network.pixels() * 2 * GROUP_BYTES),
            windows: windows.largest_bindings(half_resolution, &shape.drm),
        });
        if let Some(b) = buffers
            .iter()
            .find(|b| b.largest_binding > limits.max_binding || b.bytes > limits.max_buffer)
        {
            return Err(too_large(format!(
                "`{}` is a {}-byte buffer with a {}-byte binding, the adapter allows {}-byte buffers and {}-byte bindings",
                b.label, b.bytes, b.largest_binding, limits.max_buffer, limits.max_binding
            )));
        }
        Ok(Self {
            frame,
            canvas,
            half_resolution,
            network,
            halo,
            band_rows,
            band_count,
            band_buffer_rows,
            row_bytes,
            partial_count,
            fill_partials,
            winograd,
            windows,
            buffers,
        })
    }

    /// The bytes `label` was planned with.
    pub fn bytes_of(&self, label: &str) -> u64 {
        self.buffers
            .iter()
            .find(|b| b.label == label)
            .map_or_else(|| panic!("no buffer {label}"), |b| b.bytes)
    }

    /// Head rows of `band`.
    pub fn band(&self, band: usize) -> Range<usize> {
        band_range(band, self.band_rows, self.network.height)
    }

    /// Rows OPM layer `layer` computes in `band`: the band widened by the halo of the layers
    /// still ahead of it, clipped to the canvas.
    pub fn layer_rows(&self, band: usize, layer: usize) -> Range<usize> {
        let by = self.halo - layer.min(self.halo);
        widen(self.band(band), by, self.network.height)
    }

    /// The chunks of output rows a Winograd layer computes `rows` in.
    pub fn winograd_chunks(&self, layer: usize, rows: Range<usize>) -> Vec<Range<usize>> {
        let per_chunk = self.winograd.chunk_tile_rows[layer] * WINOGRAD_TILE;
        assert!(per_chunk > 0, "layer {layer} does not run as Winograd");
        rows.clone()
            .step_by(per_chunk)
            .map(|start| start..(start + per_chunk).min(rows.end))
            .collect()
    }
}

/// Head rows of `band` with bands of `band_rows` rows over `rows` rows.
/// The position buffer: the row and column tables (`(Hn + Wn)·N` f32), then block 0's position
/// terms (`kernels::tiled::position_terms`: `(Hn + Wn)·3` vec4 per output group).
fn position_bytes(shape: &NetworkShape, network: Size) -> u64 {
    let lines = (network.height + network.width) as u64;
    let n = shape.position_per_axis as u64;
    let terms = match n {
        0 => 0,
        _ => lines * 3 * shape.opm[0].cout_groups as u64 * 16,
    };
    lines * n.max(1) * 4 + terms
}

/// Byte offset of block 0's position terms in the position buffer.
pub fn position_terms_offset(shape_per_axis: usize, network: Size) -> u64 {
    ((network.height + network.width) * shape_per_axis * 4) as u64
}

fn band_range(band: usize, band_rows: usize, rows: usize) -> Range<usize> {
    let start = band * band_rows;
    start..(start + band_rows).min(rows)
}

/// `rows` widened by `by` on either side, clipped to `0..limit`.
fn widen(rows: Range<usize>, by: usize, limit: usize) -> Range<usize> {
    rows.start.saturating_sub(by)..(rows.end + by).min(limit)
}

/// Head rows per band: every row when a band of the whole canvas fits `band_limit`, else what
/// fits less the two halos (0 when not even one row does), capped by `max_band_rows`.
fn band_rows(
    canvas_rows: usize,
    halo: usize,
    row_bytes: u64,
    band_limit: u64,
    options: BandOptions,
) -> usize {
    let fit = (band_limit / row_bytes) as usize;
    let rows = if fit >= canvas_rows {
        canvas_rows
    } else {
        fit.saturating_sub(2 * halo)
    };
    match options.max_band_rows {
        Some(cap) => rows.min(cap.max(1)),
        None => rows,
    }
}

impl WinogradLayout {
    /// Tile rows per chunk of each Winograd layer, and the scratch they need.
    fn new(
        network: Size,
        band_buffer_rows: usize,
        opm: &[OpmShape],
        limits: DeviceLimits,
        options: BandOptions,
    ) -> std::result::Result<Self, String> {
        let tiles_x = network.width.div_ceil(WINOGRAD_TILE);
        let scratch = limits.max_binding.min(WINOGRAD_SCRATCH_BYTES);
        let mut layout = Self {
            tiles_x,
            chunk_tile_rows: vec![0; opm.len()],
            v_bytes: 0,
            m_bytes: 0,
        };
        for (layer, shape) in opm.iter().enumerate().filter(|(_, s)| s.winograd) {
            let per_tile =
                XI_COUNT as u64 * GROUP_BYTES * shape.cin_groups.max(shape.cout_groups) as u64;
            let fit = (scratch / per_tile) as usize / GEMM_TILES * GEMM_TILES;
            let rows = (fit / tiles_x)
                .min(band_buffer_rows / WINOGRAD_TILE + 1)
                .min(options.max_winograd_tile_rows.unwrap_or(usize::MAX).max(1));
            if rows == 0 {
                return Err(format!(
                    "one Winograd tile row needs {} bytes of scratch, the limit is {scratch}",
                    per_tile * tiles_x as u64
                ));
            }
            layout.chunk_tile_rows[layer] = rows;
            let padded = (rows * tiles_x).next_multiple_of(GEMM_TILES) as u64;
            let bytes = |groups: u32| XI_COUNT as u64 * GROUP_BYTES * groups as u64 * padded;
            layout.v_bytes = layout.v_bytes.max(bytes(shape.cin_groups));
            layout.m_bytes = layout.m_bytes.max(bytes(shape.cout_groups));
        }
        Ok(layout)
    }
}

#[cfg(test)]
mod tests;
