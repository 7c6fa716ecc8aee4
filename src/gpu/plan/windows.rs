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

use super::buffers::drm_buffer_label;
use super::layout::GROUP_BYTES;
use crate::frame::Size;
use crate::gpu::kernels::pack::groups;
use crate::model::{LayerKind, LayerSpec};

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

/// The rows of the input that output rows `out` of `layer` read, clipped to `in_rows`.
fn input_rows(layer: &LayerSpec, out: &Range<usize>, in_rows: usize) -> Range<usize> {
    match layer.kind {
        LayerKind::Conv3x3 { stride } => {
            (out.start * stride).saturating_sub(1)..((out.end - 1) * stride + 2).min(in_rows)
        }
        // Output y reads input rows (y + 1) / 2 and the one above (deconv4x4.wgsl `taps`).
        LayerKind::Deconv4x4 => {
            out.start.div_ceil(2).saturating_sub(1)..(out.end / 2 + 1).min(in_rows)
        }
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
    /// The DRM's tensors: each layer's output (`model::drm_layers` order; the head's is K/B).
    pub drm_tensors: Vec<Tensor>,
    /// Per DRM layer, its dispatches.
    pub drm: Vec<Vec<Chunk>>,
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
    /// The DRM's layers (`model::drm_layers`).
    pub drm: &'a [LayerSpec],
    /// Per OPM band, the rows block 0 computes.
    pub opm_input_rows: &'a [Range<usize>],
}

/// Windows of tensors within one binding limit, and the error of one that does not fit.
struct Fitter<'a> {
    limits: &'a WindowLimits,
}

impl Fitter<'_> {
    fn fits(&self, tensor: &Tensor, rows: &Range<usize>) -> bool {
        tensor.binding_bytes(rows) <= self.limits.max_binding
    }

    fn too_large(&self, what: &str, tensor: &Tensor, rows: usize) -> String {
        format!(
            "{what} needs a {}-byte binding of {rows} rows, the limit is {}",
            tensor.row_bytes * rows as u64,
            self.limits.max_binding
        )
    }

    /// Packing: chunks of canvas rows starting at bindable rows.
    fn pack(&self, packed: &Tensor) -> Result<Vec<Chunk>, String> {
        let step = packed.row_step(self.limits.alignment);
        let per_chunk = rows_per_chunk(packed.rows, step, |rows| {
            self.fits(packed, &packed.window(rows, self.limits))
        })
        .ok_or_else(|| self.too_large("packing the frame", packed, step))?;
        Ok(split(packed.rows, per_chunk)
            .map(|rows| Chunk {
                output: packed.window(&rows, self.limits),
                input: 0..0,
                rows,
            })
            .collect())
    }

    /// OPM block 0 reads one row above and below what it computes; the head writes inside.
    fn opm(&self, frame: &Tensor, bands: &[Range<usize>]) -> Result<Vec<Range<usize>>, String> {
        bands
            .iter()
            .map(|rows| {
                let needed = rows.start.saturating_sub(1)..(rows.end + 1).min(frame.rows);
                let window = frame.window(&needed, self.limits);
                match self.fits(frame, &window) {
                    true => Ok(window),
                    false => {
                        Err(self.too_large("an OPM band of the packed canvas", frame, window.len()))
                    }
                }
            })
            .collect()
    }

    /// One DRM layer's dispatches: the most output rows per chunk whose input and output
    /// windows both fit.
    fn drm_layer(
        &self,
        layer: &LayerSpec,
        input: &Tensor,
        output: &Tensor,
    ) -> Result<Vec<Chunk>, String> {
        let chunk = |rows: Range<usize>| Chunk {
            input: input.window(&input_rows(layer, &rows, input.rows), self.limits),
            output: output.window(&rows, self.limits),
            rows,
        };
        let chunk_fits = |rows: &Range<usize>| {
            let c = chunk(rows.clone());
            self.fits(input, &c.input) && self.fits(output, &c.output)
        };
        let per_chunk = rows_per_chunk(output.rows, 1, chunk_fits)
            .ok_or_else(|| self.too_large(&format!("DRM layer {}", layer.prefix), output, 1))?;
        Ok(split(output.rows, per_chunk).map(chunk).collect())
    }

    /// The fusion: one dispatch of whole buffers where both fit; else both bindings start at
    /// each chunk's first row (fuse.wgsl has one `row0`), so chunks start where both can.
    fn fuse(&self, height: usize, packed: &Tensor, kb: &Tensor) -> Result<Vec<Chunk>, String> {
        let max = self.limits.max_binding;
        let step = packed
            .row_step(self.limits.alignment)
            .max(kb.row_step(self.limits.alignment));
        let per_chunk = match packed.bytes() <= max && kb.bytes() <= max {
            true => height,
            false => rows_per_chunk(height, step, |rows| {
                self.fits(packed, rows) && self.fits(kb, rows)
            })
            .ok_or_else(|| self.too_large("the fusion", packed, step))?,
        };
        Ok(match per_chunk >= height {
            true => vec![Chunk {
                rows: 0..height,
                input: 0..packed.rows,
                output: 0..kb.rows,
            }],
            false => split(height, per_chunk)
                .map(|rows| Chunk {
                    input: rows.clone(),
                    output: rows.clone(),
                    rows,
                })
                .collect(),
        })
    }
}

impl FrameWindows {
    /// Windows within `limits`, or what does not fit.
    pub fn new(inputs: &WindowInputs<'_>, limits: &WindowLimits) -> Result<Self, String> {
        let WindowInputs {
            frame,
            canvas,
            network,
            half_resolution,
            drm: drm_layers,
            opm_input_rows,
        } = *inputs;
        let fitter = Fitter { limits };
        let packed = Tensor::new((canvas.width, canvas.height), 2);
        let network_frame = Tensor::new((network.width, network.height), 2);
        let drm_tensors: Vec<Tensor> = drm_layers
            .iter()
            .map(|l| {
                let d = l.output_divisor;
                Tensor::new(
                    (network.width / d, network.height / d),
                    groups(l.cout) as u32,
                )
            })
            .collect();
        let kb = *drm_tensors.last().expect("the DRM has layers");
        if half_resolution {
            // Downsampling and the upsampling fusion bind the canvases whole.
            let whole = [
                ("the packed canvas", packed),
                ("the half-resolution canvas", network_frame),
                ("K/B", kb),
            ];
            let max = limits.max_binding;
            if let Some((what, tensor)) = whole.iter().find(|(_, t)| t.bytes() > max) {
                return Err(format!(
                    "half-resolution mode binds {what} whole ({} bytes), the limit is {max}",
                    tensor.bytes()
                ));
            }
        }
        let pack = fitter.pack(&packed)?;
        let opm = fitter.opm(&network_frame, opm_input_rows)?;
        let mut drm = Vec::with_capacity(drm_layers.len());
        for (l, layer) in drm_layers.iter().enumerate() {
            let input = match l {
                0 => &network_frame,
                _ => &drm_tensors[l - 1],
            };
            drm.push(fitter.drm_layer(layer, input, &drm_tensors[l])?);
            // A skip tensor is bound over the output rows of the layer that adds it.
            if let Some(skip) = layer.skip {
                if drm_tensors[skip.index()] != drm_tensors[l] {
                    return Err(format!(
                        "the DRM's skip into {} differs in shape",
                        layer.prefix
                    ));
                }
            }
        }
        let fuse = match half_resolution {
            true => vec![Chunk {
                rows: 0..frame.height,
                input: 0..packed.rows,
                output: 0..kb.rows,
            }],
            false => fitter.fuse(frame.height, &packed, &kb)?,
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
    /// `drm_layers` are the DRM's layers (`model::drm_layers`).
    pub fn largest_bindings(
        &self,
        half_resolution: bool,
        drm_layers: &[LayerSpec],
    ) -> Vec<(&'static str, u64, u64)> {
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
        let last = drm_layers.len() - 1;
        for (layer, spec) in drm_layers.iter().enumerate() {
            let tensor = &self.drm_tensors[layer];
            let mut windows: Vec<&Range<usize>> =
                self.drm[layer].iter().map(|c| &c.output).collect();
            if let Some(next) = self.drm.get(layer + 1) {
                windows.extend(next.iter().map(|c| &c.input));
            }
            // A skip tensor is also read over the rows of the layer that adds it.
            for (reader, r) in drm_layers.iter().enumerate() {
                if r.skip.is_some_and(|s| s.index() == layer) {
                    windows.extend(self.drm[reader].iter().map(|c| &c.output));
                }
            }
            if layer == last {
                windows.extend(self.fuse.iter().map(|c| &c.output));
            }
            list.push((
                drm_buffer_label(spec.id),
                tensor.bytes(),
                most(tensor, &mut windows.into_iter()),
            ));
        }
        list
    }
}

#[cfg(test)]
mod tests;
