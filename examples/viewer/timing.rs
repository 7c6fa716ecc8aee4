//! GPU time of each frame's refinement and rendering, from timestamps around them in the one
//! command encoder, read back a few frames later so the frame loop never waits for them.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

use crate::objects::Objects;

/// Timestamps of a frame: before the refinement, after it (the render pass begins), and after
/// the render pass.
const QUERIES: u32 = 3;
const BYTES: u64 = QUERIES as u64 * 8;

const FREE: u8 = 0;
const RECORDED: u8 = 1;
const MAPPING: u8 = 2;
const MAPPED: u8 = 3;

/// One staging buffer and where it is in its round trip.
struct Readback {
    buffer: wgpu::Buffer,
    state: Arc<AtomicU8>,
    refined: bool,
}

/// A frame time: the mean of the last few frames for the screen, the mean over the run for the
/// exit report. The first frame is left out of both: it builds the Refiner's plan, and lavapipe
/// compiles shader variants on first use.
#[derive(Clone, Copy, Debug, Default)]
pub struct Times {
    recent: [f32; 8],
    filled: usize,
    next: usize,
    seen_first: bool,
    sum_ms: f64,
    samples: u64,
}

impl Times {
    pub fn add(&mut self, ms: f32) {
        if !std::mem::replace(&mut self.seen_first, true) {
            return;
        }
        self.recent[self.next] = ms;
        self.next = (self.next + 1) % self.recent.len();
        self.filled = (self.filled + 1).min(self.recent.len());
        self.sum_ms += ms as f64;
        self.samples += 1;
    }

    /// The mean of the last frames.
    pub fn ms(&self) -> Option<f32> {
        (self.filled > 0)
            .then(|| self.recent[..self.filled].iter().sum::<f32>() / self.filled as f32)
    }

    /// The mean over the run, and how many frames it covers.
    pub fn mean_ms(&self) -> Option<(f64, u64)> {
        (self.samples > 0).then(|| (self.sum_ms / self.samples as f64, self.samples))
    }
}

/// GPU timestamps around refine and render; absent where the device has no
/// `Features::TIMESTAMP_QUERY`.
pub struct FrameTimer {
    queries: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    readbacks: [Readback; 3],
    recorded: Option<usize>,
    period_ns: f32,
    pub refine: Times,
    pub render: Times,
}

impl FrameTimer {
    pub fn new(objects: &Objects, queue: &wgpu::Queue) -> Option<Self> {
        if !objects
            .device()
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            return None;
        }
        let queries = objects.query_set(&wgpu::QuerySetDescriptor {
            label: Some("viewer.timing.queries"),
            ty: wgpu::QueryType::Timestamp,
            count: QUERIES,
        });
        let resolved = objects.buffer(&wgpu::BufferDescriptor {
            label: Some("viewer.timing.resolved"),
            size: BYTES,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = |label| Readback {
            buffer: objects.buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: BYTES,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            state: Arc::new(AtomicU8::new(FREE)),
            refined: false,
        };
        Some(Self {
            queries,
            resolved,
            readbacks: [
                readback("viewer.timing.readback0"),
                readback("viewer.timing.readback1"),
                readback("viewer.timing.readback2"),
            ],
            recorded: None,
            period_ns: queue.get_timestamp_period(),
            refine: Times::default(),
            render: Times::default(),
        })
    }

    /// The first timestamp, before anything of the frame is recorded.
    pub fn begin(&self, encoder: &mut wgpu::CommandEncoder) {
        // An empty pass, only for its timestamp: the Refiner's passes are its own.
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("viewer.timing.begin"),
            timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                query_set: &self.queries,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: None,
            }),
        });
    }

    /// The render pass's timestamps: the refinement ends where it begins.
    pub fn render_pass_writes(&self) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(1),
            end_of_pass_write_index: Some(2),
        }
    }

    /// Copies the timestamps to a free staging buffer; with none free (the GPU is more than
    /// three frames behind) this frame goes untimed.
    pub fn end(&mut self, encoder: &mut wgpu::CommandEncoder, refined: bool) {
        self.recorded = None;
        encoder.resolve_query_set(&self.queries, 0..QUERIES, &self.resolved, 0);
        let free = self
            .readbacks
            .iter()
            .position(|r| r.state.load(Ordering::Acquire) == FREE);
        if let Some(i) = free {
            let r = &mut self.readbacks[i];
            encoder.copy_buffer_to_buffer(&self.resolved, 0, &r.buffer, 0, BYTES);
            r.state.store(RECORDED, Ordering::Release);
            r.refined = refined;
            self.recorded = Some(i);
        }
    }

    /// After the frame's submission: asks for the staging buffer to be mapped when it is done.
    pub fn submitted(&mut self) {
        let Some(i) = self.recorded.take() else {
            return;
        };
        let r = &self.readbacks[i];
        r.state.store(MAPPING, Ordering::Release);
        let state = r.state.clone();
        r.buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |result| {
                state.store(
                    if result.is_ok() { MAPPED } else { FREE },
                    Ordering::Release,
                );
            });
    }

    /// Reads every staging buffer whose frame has finished, without waiting for any.
    pub fn collect(&mut self, device: &wgpu::Device) {
        // Runs the map callbacks of finished submissions; an error here shows up again in the
        // next submission, where the frame loop reports it.
        let _ = device.poll(wgpu::PollType::Poll);
        for r in &mut self.readbacks {
            if r.state.load(Ordering::Acquire) != MAPPED {
                continue;
            }
            let ticks: [u64; QUERIES as usize] = match r.buffer.slice(..).get_mapped_range() {
                Ok(bytes) => bytemuck::pod_read_unaligned(&bytes),
                Err(_) => [0; QUERIES as usize],
            };
            r.buffer.unmap();
            r.state.store(FREE, Ordering::Release);
            let ms = |a: u64, b: u64| b.saturating_sub(a) as f32 * self.period_ns * 1e-6;
            if r.refined {
                self.refine.add(ms(ticks[0], ticks[1]));
            }
            self.render.add(ms(ticks[1], ticks[2]));
        }
    }
}
