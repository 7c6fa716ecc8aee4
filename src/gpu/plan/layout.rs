//! How a frame is cut up for the device: the canvases, the OPM's row bands with their halos, and
//! the Winograd chunks. Pure arithmetic on the device's limits and the layers' shapes, so it is
//! tested without a GPU (ARCHITECTURE.md "Bands").

use std::ops::Range;

use super::windows::{FrameWindows, WindowInputs, WindowLimits};
use super::BandOptions;
use crate::frame::Size;
use crate::gpu::kernels::reduce::{PARTIAL_BYTES, STATS_BYTES};
use crate::gpu::kernels::winograd::{GEMM_TILES, TILE as WINOGRAD_TILE, XI_COUNT};
use crate::model::canvas_size;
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
    /// Output channel groups of DRM conv1 … conv6 and the head.
    pub drm_cout_groups: [u32; 7],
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
        if partial_count > limits.max_workgroups
            || canvas.height.div_ceil(8) > limits.max_workgroups
        {
            return Err(too_large(
                "exceeds the workgroups-per-dimension limit".into(),
            ));
        }
        let side = limits.max_texture_side;
        if frame.width > side || frame.height > side {
            return Err(too_large(format!(
                "textures are limited to {side} pixels per side"
            )));
        }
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
                drm_cout_groups: shape.drm_cout_groups,
                opm_input_rows: &opm_input_rows,
            },
            &window_limits,
        )
        .map_err(too_large)?;
        let band_bytes = band_buffer_rows as u64 * row_bytes;
        let whole = |label, bytes| BufferNeed {
            label,
            bytes,
            largest_binding: bytes,
        };
        let mut buffers = vec![
            whole("dgor.reduce.partials", partial_count as u64 * PARTIAL_BYTES),
            whole("dgor.reduce.stats", STATS_BYTES),
            whole("dgor.position.tables", position_bytes(shape, network)),
            whole("dgor.opm.band_a", band_bytes),
            whole("dgor.opm.band_b", band_bytes),
            whole("dgor.opm.winograd_v", winograd.v_bytes),
            whole("dgor.opm.winograd_m", winograd.m_bytes),
        ];
        if half_resolution {
            buffers.push(whole("dgor.frame.half", network.pixels() * 2 * GROUP_BYTES));
        }
        buffers.extend(windows.largest_bindings(half_resolution).into_iter().map(
            |(label, bytes, largest_binding)| BufferNeed {
                label,
                bytes,
                largest_binding,
            },
        ));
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
mod tests {
    use super::*;

    /// The default model: OPM 13 → 16 → 32 → 64 → 128 → 64 → 16 channels, then the head;
    /// DRM 12 channels, 6 after conv6, K/B.
    fn opm(winograd: bool) -> NetworkShape {
        let channels = [(4, 4), (4, 8), (8, 16), (16, 32), (32, 16), (16, 4), (4, 1)];
        let opm = channels
            .iter()
            .enumerate()
            .map(|(layer, &(cin_groups, cout_groups))| OpmShape {
                cin_groups,
                cout_groups,
                winograd: winograd && (1..=4).contains(&layer),
            })
            .collect();
        NetworkShape {
            opm,
            drm_cout_groups: [3, 3, 3, 3, 3, 2, 1],
            position_per_axis: 4,
        }
    }

    /// lavapipe: 128 MiB bindings, buffers capped by wgpu at 2 GiB − 1 on Mesa; the common
    /// 256-byte offset alignment (the strictest windows see).
    fn lavapipe() -> DeviceLimits {
        DeviceLimits {
            max_binding: 128 << 20,
            max_buffer: i32::MAX as u64,
            offset_alignment: 256,
            max_workgroups: 65535,
            max_texture_side: 16384,
        }
    }

    fn layout(width: usize, height: usize, options: BandOptions) -> Result<BandLayout> {
        let frame = Size { width, height };
        BandLayout::new(frame, false, &opm(true), lavapipe(), options, 4096)
    }

    #[test]
    fn a_small_frame_is_one_band_of_the_whole_canvas() {
        let l = layout(37, 50, BandOptions::default()).unwrap();
        assert_eq!((l.canvas.width, l.canvas.height), (40, 52));
        assert_eq!(l.network, l.canvas);
        assert_eq!((l.halo, l.band_rows, l.band_count), (6, 52, 1));
        assert_eq!(l.band_buffer_rows, 52);
        assert_eq!(l.row_bytes, 40 * 32 * 16);
        assert_eq!(l.layer_rows(0, 0), 0..52);
    }

    #[test]
    fn bands_come_from_the_binding_limit_less_the_halos() {
        // 1280 columns × 128 channels × 4 bytes = 640 KiB a row: 204 rows fit 128 MiB, less 12.
        let l = layout(1280, 1024, BandOptions::default()).unwrap();
        assert_eq!(
            (l.band_rows, l.band_count, l.band_buffer_rows),
            (192, 6, 204)
        );
        assert_eq!(l.band(5), 960..1024);
    }

    #[test]
    fn each_layer_computes_its_band_widened_by_the_halo_ahead_of_it() {
        let options = BandOptions {
            max_band_rows: Some(8),
            ..Default::default()
        };
        let l = layout(20, 40, options).unwrap();
        assert_eq!((l.band_rows, l.band_count), (8, 5));
        assert_eq!(l.layer_rows(2, 0), 10..30);
        assert_eq!(l.layer_rows(2, 5), 15..25);
        assert_eq!(l.layer_rows(2, 6), 16..24);
        // Clipped at the canvas border, never padded at band edges.
        assert_eq!(l.layer_rows(0, 0), 0..14);
        assert_eq!(l.layer_rows(4, 3), 29..40);
    }

    #[test]
    fn winograd_chunks_cover_the_rows_in_order() {
        let options = BandOptions {
            max_winograd_tile_rows: Some(2),
            ..Default::default()
        };
        let l = layout(64, 30, options).unwrap();
        assert_eq!(l.winograd.chunk_tile_rows, [0, 2, 2, 2, 2, 0, 0]);
        // Two tile rows of 6 output rows each.
        assert_eq!(l.winograd_chunks(1, 0..32), [0..12, 12..24, 24..32]);
        assert_eq!(l.winograd_chunks(3, 3..17), [3..15, 15..17]);
        // V holds the widest input (128 channels: 32 groups) of one chunk, M the widest output;
        // ⌈64 / 6⌉ = 11 tiles per tile row.
        let tiles = (2 * 11usize).next_multiple_of(256) as u64;
        assert_eq!(l.winograd.v_bytes, 64 * 16 * 32 * tiles);
        assert_eq!(l.winograd.m_bytes, 64 * 16 * 32 * tiles);
        let direct = BandLayout::new(
            Size {
                width: 64,
                height: 30,
            },
            false,
            &opm(false),
            lavapipe(),
            BandOptions::default(),
            4096,
        )
        .unwrap();
        assert_eq!((direct.winograd.v_bytes, direct.winograd.m_bytes), (0, 0));
    }

    #[test]
    fn half_resolution_runs_on_the_canvas_of_the_half_canvas() {
        let frame = Size {
            width: 37,
            height: 50,
        };
        let l = BandLayout::new(
            frame,
            true,
            &opm(true),
            lavapipe(),
            Default::default(),
            4096,
        )
        .unwrap();
        assert_eq!((l.canvas.width, l.canvas.height), (40, 52));
        assert_eq!((l.network.width, l.network.height), (20, 28));
    }

    #[test]
    fn frames_beyond_the_device_limits_are_device_errors() {
        let tiny = DeviceLimits {
            max_binding: 1 << 16,
            ..lavapipe()
        };
        let frame = Size {
            width: 640,
            height: 512,
        };
        let err =
            BandLayout::new(frame, false, &opm(false), tiny, Default::default(), 4096).unwrap_err();
        assert!(
            matches!(&err, Error::DeviceLimit(m) if m.contains("one OPM row band")),
            "{err}"
        );
        let err = layout(16385, 1, BandOptions::default()).unwrap_err();
        assert!(
            matches!(&err, Error::DeviceLimit(m) if m.contains("16384 pixels per side")),
            "{err}"
        );
    }

    /// The bound of ARCHITECTURE.md "Bands" for a plan: two band buffers, two Winograd scratch
    /// buffers, 144 bytes per canvas pixel and 64 KiB.
    fn memory_bound(limits: DeviceLimits, canvas: Size) -> u64 {
        let band = limits.max_binding;
        2 * band + 2 * band.min(WINOGRAD_SCRATCH_BYTES) + 144 * canvas.pixels() + (64 << 10)
    }

    #[test]
    fn a_4k_frame_plans_within_128_mib_bindings_and_the_memory_bound() {
        for (winograd, half) in [(true, false), (false, false)] {
            let frame = Size::new(3840, 2160);
            let l = BandLayout::new(
                frame,
                half,
                &opm(winograd),
                lavapipe(),
                BandOptions::default(),
                4096,
            )
            .unwrap_or_else(|e| panic!("winograd {winograd} half {half}: {e}"));
            let limit = lavapipe().max_binding;
            println!("3840×2160 (winograd {winograd}, half {half}), bindings ≤ {limit} B:");
            for b in &l.buffers {
                println!(
                    "  {:<24} {:>10} B  largest binding {:>10} B{}",
                    b.label,
                    b.bytes,
                    b.largest_binding,
                    if b.bytes > limit { "  (windowed)" } else { "" }
                );
                assert!(b.largest_binding <= limit, "{b:?}");
            }
            // The two over 128 MiB whole: the packed canvas and conv6's output (32 B a pixel).
            let windowed: Vec<_> = l
                .buffers
                .iter()
                .filter(|b| b.bytes > limit)
                .map(|b| b.label)
                .collect();
            assert_eq!(windowed, ["dgor.frame.packed", "dgor.drm.up"]);
            let textures = 3 * 4 * frame.pixels();
            let total = l.buffers.iter().map(|b| b.bytes).sum::<u64>() + textures;
            let bound = memory_bound(lavapipe(), l.canvas);
            println!(
                "  {} bands of {} rows; {:.1} MiB of buffers and textures, bound {:.1} MiB",
                l.band_count,
                l.band_rows,
                total as f64 / 1048576.0,
                bound as f64 / 1048576.0
            );
            assert!(total <= bound, "{total} > {bound}");
        }
        // Half-resolution mode binds the full-resolution packed frame whole (not windowed).
        let err = BandLayout::new(
            Size::new(3840, 2160),
            true,
            &opm(true),
            lavapipe(),
            BandOptions::default(),
            4096,
        )
        .unwrap_err();
        assert!(
            matches!(&err, Error::DeviceLimit(m) if m.contains("half-resolution mode binds the packed canvas whole")),
            "{err}"
        );
    }

    #[test]
    fn windowed_buffers_leave_the_bands_alone() {
        // 64 columns: 2 KiB rows of the packed frame, 16 of them a binding; 2-row bands make
        // block 0 read 2 + 2·6 + 2 rows.
        let options = BandOptions {
            max_window_bytes: Some(32 << 10),
            max_band_rows: Some(2),
            ..Default::default()
        };
        let l = layout(64, 40, options).unwrap();
        let whole = layout(
            64,
            40,
            BandOptions {
                max_band_rows: Some(2),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(
            (l.band_rows, l.band_count),
            (whole.band_rows, whole.band_count)
        );
        assert!(l.windows.pack.len() > 1 && l.windows.fuse.len() > 1);
        // A DRM layer is split exactly when its input or output exceeds one binding; the
        // quarter-resolution layers here fit whole.
        let w = &l.windows;
        for (layer, chunks) in w.drm.iter().enumerate() {
            let input = if layer == 0 {
                &w.network_frame
            } else {
                &w.drm_tensors[layer - 1]
            };
            let over = input.bytes() > 32 << 10 || w.drm_tensors[layer].bytes() > 32 << 10;
            assert_eq!(
                chunks.len() > 1,
                over,
                "DRM layer {layer}: {} chunks",
                chunks.len()
            );
        }
        assert!(w.drm.iter().any(|chunks| chunks.len() > 1));
        assert!(w.drm.iter().any(|chunks| chunks.len() == 1));
        for b in &l.buffers {
            let windowed = b.label.starts_with("dgor.drm") || b.label == "dgor.frame.packed";
            assert!(!windowed || b.largest_binding <= 32 << 10, "{b:?}");
        }
    }

    #[test]
    fn buffers_over_the_largest_buffer_are_device_errors() {
        // Bindings are windows, but each buffer is still one buffer.
        let small = DeviceLimits {
            max_binding: 1 << 20,
            max_buffer: 1 << 20,
            ..lavapipe()
        };
        let frame = Size::new(64, 4096);
        let err = BandLayout::new(frame, false, &opm(false), small, Default::default(), 4096)
            .unwrap_err();
        assert!(
            matches!(&err, Error::DeviceLimit(m) if m.contains("dgor.frame.packed")),
            "{err}"
        );
    }
}
