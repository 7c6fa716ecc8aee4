//! Row windows of the whole-canvas buffers (the packed frame, the DRM activations, K/B): which
//! rows each dispatch binds, so that no binding exceeds the device's limit however large the
//! frame (ARCHITECTURE.md "Bands"). Pure arithmetic, tested without a GPU.
//!
//! A buffer that fits one binding is bound whole. A buffer
//! that does not is bound a window at a time: the stage that reads or writes it runs as several
//! dispatches over consecutive output rows, each binding the rows it touches (widened down to an
//! offset the device can bind at) and told that window's first row (`in_row0`, `out_buf_row0`,
//! `row0`). Every output is computed by the same arithmetic from the same values, so windowed
//! output is bit-identical to whole-buffer output.

use std::ops::Range;

use super::layout::GROUP_BYTES;
use crate::frame::Size;

/// A row-major tensor: `rows` rows of `row_bytes` bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Tensor {
    /// Rows.
    pub rows: usize,
    /// Bytes of one row.
    pub row_bytes: u64,
}

impl Tensor {
    /// A tensor of `size` pixels with `groups` vec4 channel groups each.
    pub fn new(size: (usize, usize), groups: u32) -> Self {
        Self {
            rows: size.1,
            row_bytes: size.0 as u64 * groups as u64 * GROUP_BYTES,
        }
    }

    /// Bytes of the whole tensor.
    pub fn bytes(&self) -> u64 {
        self.rows as u64 * self.row_bytes
    }

    /// Rows between two bindable offsets (`alignment` is a power of two).
    fn row_step(&self, alignment: u64) -> usize {
        let alignment = alignment.max(1);
        (alignment / gcd(alignment, self.row_bytes.max(1))) as usize
    }

    /// The rows a dispatch binds to reach rows `needed`: the whole tensor when it fits `limit`,
    /// else `needed` widened down to the nearest row a binding may start at.
    fn window(&self, needed: &Range<usize>, limits: &WindowLimits) -> Range<usize> {
        if self.bytes() <= limits.max_binding {
            return 0..self.rows;
        }
        let step = self.row_step(limits.alignment);
        needed.start / step * step..needed.end
    }

    /// Bytes a binding of `rows` covers.
    pub fn binding_bytes(&self, rows: &Range<usize>) -> u64 {
        rows.len() as u64 * self.row_bytes
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The limits windows respect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct WindowLimits {
    /// Largest binding in bytes.
    pub max_binding: u64,
    /// Alignment of a storage binding's offset in bytes.
    pub alignment: u64,
}

/// One dispatch of a stage split by rows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Chunk {
    /// Output rows it computes.
    pub rows: Range<usize>,
    /// Rows of its input buffer it binds.
    pub input: Range<usize>,
    /// Rows of its output buffer it binds (and of conv5's skip tensor, which has its shape).
    pub output: Range<usize>,
}

/// How the DRM's seven layers map rows: a 3×3 convolution of stride 1 or 2, or the 4×4
/// stride-2 transposed convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DrmOp {
    Conv(usize),
    Deconv,
}

/// The rows of the input that output rows `out` of `op` read, clipped to `in_rows`.
fn input_rows(op: DrmOp, out: &Range<usize>, in_rows: usize) -> Range<usize> {
    match op {
        DrmOp::Conv(stride) => {
            (out.start * stride).saturating_sub(1)..((out.end - 1) * stride + 2).min(in_rows)
        }
        // Output y reads input rows (y + 1) / 2 and the one above (deconv4x4.wgsl `taps`).
        DrmOp::Deconv => out.start.div_ceil(2).saturating_sub(1)..(out.end / 2 + 1).min(in_rows),
    }
}

/// Consecutive chunks of `per_chunk` rows covering `0..total`.
fn split(total: usize, per_chunk: usize) -> impl Iterator<Item = Range<usize>> {
    (0..total)
        .step_by(per_chunk.max(1))
        .map(move |start| start..(start + per_chunk).min(total))
}

/// The most rows per chunk (a multiple of `granule`, or all `total`) for which every chunk
/// `fits`; `None` when not even one granule does.
fn rows_per_chunk(
    total: usize,
    granule: usize,
    fits: impl Fn(&Range<usize>) -> bool,
) -> Option<usize> {
    let all_fit = |rows: usize| split(total, rows).all(|chunk| fits(&chunk));
    if total == 0 || all_fit(total) {
        return Some(total.max(1));
    }
    let granule = granule.max(1);
    // Binary search on the granules per chunk; the answer is verified, never assumed.
    let (mut lo, mut hi) = (0, total.div_ceil(granule));
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        if all_fit(mid * granule) {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    (lo > 0 && all_fit(lo * granule)).then_some(lo * granule)
}

/// The row windows of one plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct FrameWindows {
    /// The packed canvas (32 B per pixel).
    pub frame: Tensor,
    /// The packed canvas the network reads (the half-resolution one in half mode).
    pub network_frame: Tensor,
    /// The packing kernel's dispatches (`output`: the rows of the packed canvas; no input
    /// window, the host's maps are bound whole).
    pub pack: Vec<Chunk>,
    /// Per OPM band, the rows of the network's packed canvas block 0 reads and the head writes.
    pub opm: Vec<Range<usize>>,
    /// The DRM's tensors: conv1 … conv6's outputs, then K/B.
    pub drm_tensors: [Tensor; 7],
    /// Per DRM layer, its dispatches.
    pub drm: [Vec<Chunk>; 7],
    /// The fusion's dispatches (`rows`: frame rows; `input` the packed canvas's and `output` K/B's
    /// rows, the same rows). Half mode fuses in one dispatch of whole buffers.
    pub fuse: Vec<Chunk>,
}

/// What the windows are computed from.
pub(crate) struct WindowInputs<'a> {
    pub frame: Size,
    pub canvas: Size,
    pub network: Size,
    pub half_resolution: bool,
    /// Output channel groups of DRM conv1 … conv6 and the head.
    pub drm_cout_groups: [u32; 7],
    /// Per OPM band, the rows block 0 computes.
    pub opm_input_rows: &'a [Range<usize>],
}

impl FrameWindows {
    /// Windows within `limits`, or what does not fit.
    pub fn new(inputs: &WindowInputs<'_>, limits: &WindowLimits) -> Result<Self, String> {
        let WindowInputs {
            frame,
            canvas,
            network,
            half_resolution,
            drm_cout_groups: groups,
            opm_input_rows,
        } = *inputs;
        let max = limits.max_binding;
        let fits = |tensor: &Tensor, rows: &Range<usize>| tensor.binding_bytes(rows) <= max;
        let too_large = |what: &str, tensor: &Tensor, rows: usize| {
            format!(
                "{what} needs a {}-byte binding of {rows} rows, the limit is {max}",
                tensor.row_bytes * rows as u64
            )
        };
        let packed = Tensor::new((canvas.width, canvas.height), 2);
        let network_frame = Tensor::new((network.width, network.height), 2);
        let full = (network.width, network.height);
        let half = (network.width / 2, network.height / 2);
        let quarter = (network.width / 4, network.height / 4);
        let drm_tensors = [half, half, quarter, quarter, half, full, full]
            .iter()
            .zip(groups)
            .map(|(&size, groups)| Tensor::new(size, groups))
            .collect::<Vec<_>>();
        let drm_tensors: [Tensor; 7] = drm_tensors.try_into().expect("seven DRM layers");
        if half_resolution {
            // Downsampling and the upsampling fusion bind the canvases whole.
            let whole = [
                ("the packed canvas", packed),
                ("the half-resolution canvas", network_frame),
                ("K/B", drm_tensors[6]),
            ];
            if let Some((what, tensor)) = whole.iter().find(|(_, t)| t.bytes() > max) {
                return Err(format!(
                    "half-resolution mode binds {what} whole ({} bytes), the limit is {max}",
                    tensor.bytes()
                ));
            }
        }

        // Packing: chunks of canvas rows starting at bindable rows.
        let step = packed.row_step(limits.alignment);
        let per_chunk = rows_per_chunk(canvas.height, step, |rows| {
            fits(&packed, &packed.window(rows, limits))
        })
        .ok_or_else(|| too_large("packing the frame", &packed, step))?;
        let pack = split(canvas.height, per_chunk)
            .map(|rows| Chunk {
                output: packed.window(&rows, limits),
                input: 0..0,
                rows,
            })
            .collect();

        // OPM block 0 reads one row above and below what it computes; the head writes inside.
        let opm = opm_input_rows
            .iter()
            .map(|rows| {
                let needed = rows.start.saturating_sub(1)..(rows.end + 1).min(network.height);
                let window = network_frame.window(&needed, limits);
                match fits(&network_frame, &window) {
                    true => Ok(window),
                    false => Err(too_large(
                        "an OPM band of the packed canvas",
                        &network_frame,
                        window.len(),
                    )),
                }
            })
            .collect::<Result<_, _>>()?;

        let ops = [
            DrmOp::Conv(2),
            DrmOp::Conv(1),
            DrmOp::Conv(2),
            DrmOp::Conv(1),
            DrmOp::Deconv,
            DrmOp::Deconv,
            DrmOp::Conv(1),
        ];
        let mut drm: [Vec<Chunk>; 7] = Default::default();
        for (layer, op) in ops.into_iter().enumerate() {
            let input = match layer {
                0 => network_frame,
                _ => drm_tensors[layer - 1],
            };
            let output = drm_tensors[layer];
            let chunk = |rows: Range<usize>| Chunk {
                input: input.window(&input_rows(op, &rows, input.rows), limits),
                output: output.window(&rows, limits),
                rows,
            };
            let chunk_fits = |rows: &Range<usize>| {
                let c = chunk(rows.clone());
                fits(&input, &c.input) && fits(&output, &c.output)
            };
            let per_chunk = rows_per_chunk(output.rows, 1, chunk_fits)
                .ok_or_else(|| too_large(&format!("DRM layer {layer}"), &output, 1))?;
            drm[layer] = split(output.rows, per_chunk).map(chunk).collect();
        }
        // conv5's skip tensor (conv2's output) is bound over conv5's output rows.
        if drm_tensors[1] != drm_tensors[4] {
            return Err("the DRM's skip tensor and conv5 differ in shape".into());
        }

        let scale_shift = drm_tensors[6];
        let fuse = if half_resolution {
            vec![Chunk {
                rows: 0..frame.height,
                input: 0..packed.rows,
                output: 0..scale_shift.rows,
            }]
        } else {
            // One dispatch of whole buffers where both fit; else both bindings start at each
            // chunk's first row (fuse.wgsl has one `row0`), so chunks start where both can.
            let step = packed
                .row_step(limits.alignment)
                .max(scale_shift.row_step(limits.alignment));
            let per_chunk = match packed.bytes() <= max && scale_shift.bytes() <= max {
                true => frame.height,
                false => rows_per_chunk(frame.height, step, |rows| {
                    fits(&packed, rows) && fits(&scale_shift, rows)
                })
                .ok_or_else(|| too_large("the fusion", &packed, step))?,
            };
            match per_chunk >= frame.height {
                true => vec![Chunk {
                    rows: 0..frame.height,
                    input: 0..packed.rows,
                    output: 0..scale_shift.rows,
                }],
                false => split(frame.height, per_chunk)
                    .map(|rows| Chunk {
                        input: rows.clone(),
                        output: rows.clone(),
                        rows,
                    })
                    .collect(),
            }
        };
        Ok(Self {
            frame: packed,
            network_frame,
            pack,
            opm,
            drm_tensors,
            drm,
            fuse,
        })
    }

    /// The largest binding of each windowed buffer: (label, buffer bytes, largest binding).
    pub fn largest_bindings(&self, half_resolution: bool) -> Vec<(&'static str, u64, u64)> {
        let most = |tensor: &Tensor, windows: &mut dyn Iterator<Item = &Range<usize>>| {
            windows.map(|w| tensor.binding_bytes(w)).max().unwrap_or(0)
        };
        let mut frame_windows: Vec<&Range<usize>> = self.pack.iter().map(|c| &c.output).collect();
        frame_windows.extend(self.fuse.iter().map(|c| &c.input));
        if !half_resolution {
            frame_windows.extend(&self.opm);
            frame_windows.extend(self.drm[0].iter().map(|c| &c.input));
        }
        let mut list = vec![(
            "dgor.frame.packed",
            self.frame.bytes(),
            most(&self.frame, &mut frame_windows.into_iter()),
        )];
        let labels = [
            "dgor.drm.conv1",
            "dgor.drm.pre",
            "dgor.drm.conv3",
            "dgor.drm.low",
            "dgor.drm.post",
            "dgor.drm.up",
            "dgor.drm.scale_shift",
        ];
        for (layer, label) in labels.into_iter().enumerate() {
            let tensor = &self.drm_tensors[layer];
            let mut windows: Vec<&Range<usize>> =
                self.drm[layer].iter().map(|c| &c.output).collect();
            if let Some(next) = self.drm.get(layer + 1) {
                windows.extend(next.iter().map(|c| &c.input));
            }
            if layer == 1 {
                windows.extend(self.drm[4].iter().map(|c| &c.output));
            }
            if layer == 6 {
                windows.extend(self.fuse.iter().map(|c| &c.output));
            }
            list.push((
                label,
                tensor.bytes(),
                most(tensor, &mut windows.into_iter()),
            ));
        }
        list
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
                drm_cout_groups: [3, 3, 3, 3, 3, 2, 1],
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
        for (_, bytes, binding) in w.largest_bindings(false) {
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
        assert_eq!(input_rows(DrmOp::Deconv, &(4..8), 100), 1..5);
        assert_eq!(input_rows(DrmOp::Deconv, &(0..1), 100), 0..1);
        assert_eq!(input_rows(DrmOp::Conv(2), &(0..3), 100), 0..6);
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
}
