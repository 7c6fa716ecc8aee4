//! Whether the subgroup kernels may run on a device: the subgroup sizes the adapter reports, and
//! the size and broadcasts a probe shader measures at run time.
//!
//! The tiled, Winograd and tiled transposed-convolution kernels (the "subgroup families") spread a
//! tap's weights over lanes 0–7 of a subgroup and hand them to every lane with
//! `subgroupBroadcast(w, 0u)` … `7u`. They are correct at every subgroup size of at least 8
//! lanes (ARCHITECTURE.md, "Subgroup sizes"): 8 and 16 on lavapipe, 32 on NVIDIA, 32 or 64 on
//! AMD, 8 to 32 on Intel. Below 8 (lavapipe at 128 bits runs 4 lanes) a broadcast from lane 4–7
//! reads a lane that does not exist and the result is undefined, so the plan must not pick them.
//!
//! Two facts decide, and both must hold:
//! - the adapter's reported minimum (`AdapterInfo::subgroup_min_size`) is at least 8, so that
//!   no pipeline the driver compiles can run narrower (drivers that vary the size per pipeline
//!   stay within the reported range);
//! - a probe pipeline with the kernels' workgroup shape (64 invocations, one dimension) runs at
//!   a size of at least 8 and inside the reported range, and its broadcasts from lanes 0–7 return
//!   those lanes' values. This catches a driver whose report is wrong, and lavapipe code compiled
//!   at another vector width and found in a shared shader cache (src/gpu/lavapipe.rs).

use crate::gpu::readback::read;

/// Lanes the subgroup families broadcast weights from: lanes `0..BROADCAST_LANES`.
pub const BROADCAST_LANES: u32 = 8;

/// Invocations of the probe's one workgroup: the subgroup kernels' workgroup size.
const PROBE_INVOCATIONS: u32 = 64;

/// The probe (shaders/subgroup_probe.wgsl): each invocation writes its lane id and whether
/// broadcasts from lanes 0–7 returned those lanes' ids.
pub const PROBE_SOURCE: &str = include_str!("../../shaders/subgroup_probe.wgsl");

/// What the engine knows of a device's subgroups.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Subgroups {
    /// The device was created with `Features::SUBGROUP`.
    pub feature: bool,
    /// The smallest subgroup size the adapter reports.
    pub reported_min: u32,
    /// The largest subgroup size the adapter reports.
    pub reported_max: u32,
    /// What the probe measured; `None` where it did not run (no feature, or a reported minimum
    /// below [`BROADCAST_LANES`], which already rules the subgroup families out).
    pub measured: Option<Measured>,
}

/// What the probe shader measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Measured {
    /// The subgroup size the probe ran at: the largest lane id of its 64 invocations plus one.
    pub size: u32,
    /// Every invocation's broadcasts from lanes 0–7 returned those lanes' ids.
    pub broadcasts_ok: bool,
}

/// Why the subgroup families cannot run on a device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unsupported {
    /// The device has no `Features::SUBGROUP`.
    NoFeature,
    /// The adapter reports subgroups narrower than [`BROADCAST_LANES`].
    ReportedTooNarrow(u32),
    /// The probe ran narrower than [`BROADCAST_LANES`], or outside the reported range.
    MeasuredSize(u32),
    /// The probe's broadcasts from lanes 0–7 returned wrong values.
    BroadcastsWrong,
}

impl std::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoFeature => write!(f, "the device was created without Features::SUBGROUP"),
            Self::ReportedTooNarrow(n) => write!(
                f,
                "the adapter reports subgroups of {n} lanes, below the {BROADCAST_LANES} lanes the subgroup kernels broadcast from"
            ),
            Self::MeasuredSize(n) => write!(
                f,
                "shaders run at a subgroup size of {n} lanes, below {BROADCAST_LANES} or outside the adapter's reported range"
            ),
            Self::BroadcastsWrong => write!(
                f,
                "subgroup broadcasts from lanes 0–7 returned wrong values on this device"
            ),
        }
    }
}

impl Subgroups {
    /// What `device` reports, and what the probe measures where the report allows the subgroup
    /// families (one small pipeline and one readback; a few milliseconds on a GPU).
    pub fn probe(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let info = device.adapter_info();
        let mut subgroups = Self {
            feature: device.features().contains(wgpu::Features::SUBGROUP),
            reported_min: info.subgroup_min_size,
            reported_max: info.subgroup_max_size,
            measured: None,
        };
        if subgroups.feature && subgroups.reported_min >= BROADCAST_LANES {
            subgroups.measured = Some(measure(device, queue));
        }
        subgroups
    }

    /// The same facts for a device whose subgroups had at most `lanes` lanes: what tests use to
    /// force the fallback on a device with wider subgroups.
    pub fn limited_to(self, lanes: u32) -> Self {
        Self {
            reported_min: self.reported_min.min(lanes),
            reported_max: self.reported_max.min(lanes),
            measured: self.measured.map(|m| Measured {
                size: m.size.min(lanes),
                broadcasts_ok: m.broadcasts_ok && lanes >= BROADCAST_LANES,
            }),
            ..self
        }
    }

    /// `Ok` when the subgroup families run correctly here, else why not.
    pub fn broadcast_kernels(&self) -> Result<(), Unsupported> {
        if !self.feature {
            return Err(Unsupported::NoFeature);
        }
        if self.reported_min < BROADCAST_LANES {
            return Err(Unsupported::ReportedTooNarrow(self.reported_min));
        }
        match self.measured {
            None => Err(Unsupported::MeasuredSize(0)),
            Some(m)
                if m.size < BROADCAST_LANES
                    || !(self.reported_min..=self.reported_max).contains(&m.size) =>
            {
                Err(Unsupported::MeasuredSize(m.size))
            }
            Some(m) if !m.broadcasts_ok => Err(Unsupported::BroadcastsWrong),
            Some(_) => Ok(()),
        }
    }
}

/// Runs the probe once and reads back what it wrote.
fn measure(device: &wgpu::Device, queue: &wgpu::Queue) -> Measured {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("dgor.shader.subgroup_probe"),
        source: wgpu::ShaderSource::Wgsl(PROBE_SOURCE.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("dgor.pipeline.subgroup_probe"),
        layout: None,
        module: &module,
        entry_point: Some("subgroup_probe"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bytes = u64::from(2 * PROBE_INVOCATIONS) * 4;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.buffer.subgroup_probe"),
        size: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("dgor.bg.subgroup_probe"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: output.as_entire_binding(),
        }],
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("dgor.encoder.subgroup_probe"),
    });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("dgor.pass.subgroup_probe"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.buffer.subgroup_probe_staging"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, bytes);
    queue.submit([encoder.finish()]);
    // A failed readback (a lost device) measures as size 0: the subgroup families stay off.
    let words = read::<u32>(device, &staging, 2 * PROBE_INVOCATIONS as usize).unwrap_or_default();
    from_words(&words)
}

/// The measurement from the probe's output: lane ids, then one broadcast flag per invocation.
/// An empty or short readback measures as size 0 (never usable).
fn from_words(words: &[u32]) -> Measured {
    let n = PROBE_INVOCATIONS as usize;
    if words.len() < 2 * n {
        return Measured {
            size: 0,
            broadcasts_ok: false,
        };
    }
    Measured {
        size: words[..n]
            .iter()
            .max()
            .map_or(0, |&lane| lane.saturating_add(1)),
        broadcasts_ok: words[n..2 * n].iter().all(|&ok| ok == 1),
    }
}

#[cfg(test)]
mod tests;
