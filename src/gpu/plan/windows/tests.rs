//! Row windows: chunks cover each layer's rows, bindings fit the limit and start aligned.

use super::*;
use crate::model::drm_layers;

fn windows(width: usize, height: usize, max_binding: u64) -> Result<FrameWindows, String> {
    let size = Size { width, height };
    // One-row bands: block 0 reads 3 rows of the packed frame.
    let bands: Vec<_> = (0..height).map(|row| row..row + 1).collect();
    FrameWindows::new(
        &WindowInputs {
            frame: size,
            canvas: size,
            network: size,
            half_resolution: false,
            drm: &drm_layers(),
            opm_input_rows: &bands,
        },
        &WindowLimits {
            max_binding,
            alignment: 256,
        },
    )
}

#[test]
fn buffers_that_fit_are_bound_whole_in_one_dispatch() {
    let w = windows(40, 52, 128 << 20).unwrap();
    assert_eq!(
        w.pack,
        [Chunk {
            rows: 0..52,
            input: 0..0,
            output: 0..52
        }]
    );
    // One entry per band (52 one-row bands), each the whole canvas.
    assert_eq!(w.opm.len(), 52);
    assert!(w.opm.iter().all(|rows| *rows == (0..52)), "{:?}", w.opm);
    assert_eq!(
        w.drm[0],
        [Chunk {
            rows: 0..26,
            input: 0..52,
            output: 0..26
        }]
    );
    assert_eq!(
        w.drm[4],
        [Chunk {
            rows: 0..26,
            input: 0..13,
            output: 0..26
        }]
    );
    assert_eq!(
        w.fuse,
        [Chunk {
            rows: 0..52,
            input: 0..52,
            output: 0..52
        }]
    );
}

#[test]
fn windows_cover_the_rows_each_layer_reads_and_fit_the_limit() {
    // 64 columns: the packed canvas has 2 KiB rows; 8 KiB bindings hold 4 of them.
    let limit = 8 << 10;
    let w = windows(64, 40, limit).unwrap();
    for (_, bytes, binding) in w.largest_bindings(false, &drm_layers()) {
        assert!(
            binding <= limit.min(bytes.max(limit)),
            "{binding} > {limit}"
        );
    }
    // Packing and fusion: 4-row chunks, each bound where it starts.
    assert_eq!(w.pack.len(), 10);
    assert_eq!(
        w.pack[3],
        Chunk {
            rows: 12..16,
            input: 0..0,
            output: 12..16
        }
    );
    assert_eq!(
        w.fuse[9],
        Chunk {
            rows: 36..40,
            input: 36..40,
            output: 36..40
        }
    );
    for (layer, chunks) in w.drm.iter().enumerate() {
        let rows = w.drm_tensors[layer].rows;
        assert_eq!(chunks.first().unwrap().rows.start, 0);
        assert_eq!(chunks.last().unwrap().rows.end, rows);
        for pair in chunks.windows(2) {
            assert_eq!(pair[0].rows.end, pair[1].rows.start, "layer {layer}");
        }
        for c in chunks {
            // The output window covers the rows computed: exactly them when the tensor is
            // windowed, the whole tensor when it fits one binding.
            assert!(
                c.output.start <= c.rows.start && c.output.end >= c.rows.end,
                "{c:?}"
            );
            let tensor = &w.drm_tensors[layer];
            if tensor.bytes() > limit {
                assert_eq!(c.output.end, c.rows.end, "layer {layer}: {c:?}");
            } else {
                assert_eq!(c.output, 0..tensor.rows, "layer {layer}: {c:?}");
            }
        }
    }
    // conv1 (stride 2) output rows 1..2 read input rows 1..5, widened down to row 0
    // (256-byte offsets: rows of 2 KiB start anywhere, so no widening here).
    let conv1 = &w.drm[0];
    assert_eq!(conv1[0].rows, 0..1, "{conv1:?}");
    assert_eq!(
        conv1[1],
        Chunk {
            rows: 1..2,
            input: 1..4,
            output: 1..2
        }
    );
    // The up-sampling deconvolutions read (y + 1) / 2 and the row above it.
    let drm = drm_layers();
    let (conv1, conv5) = (&drm[0], &drm[4]);
    assert_eq!(input_rows(conv5, &(4..8), 100), 1..5);
    assert_eq!(input_rows(conv5, &(0..1), 100), 0..1);
    assert_eq!(input_rows(conv1, &(0..3), 100), 0..6);
}

#[test]
fn window_offsets_are_aligned() {
    // 4 columns × 32 B = 128-byte rows: with 256-byte alignment windows start at even rows.
    let w = windows(4, 64, 1024).unwrap();
    for c in &w.pack {
        assert_eq!(c.output.start as u64 * w.frame.row_bytes % 256, 0);
    }
    for c in &w.drm[0] {
        assert_eq!(c.input.start as u64 * w.frame.row_bytes % 256, 0, "{c:?}");
    }
}

#[test]
fn a_limit_below_one_row_is_an_error() {
    let err = windows(1024, 8, 1024).unwrap_err();
    assert!(err.contains("packing the frame"), "{err}");
}
