//! Band layouts: bands and halos, Winograd chunks, buffer sizes and the limits they respect.

use super::*;
use crate::model::drm_layers;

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
        drm: drm_layers(),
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
        assert_eq!(windowed, ["dgor.frame.packed", "dgor.drm.conv6"]);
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
    let err =
        BandLayout::new(frame, false, &opm(false), small, Default::default(), 4096).unwrap_err();
    assert!(
        matches!(&err, Error::DeviceLimit(m) if m.contains("dgor.frame.packed")),
        "{err}"
    );
}
