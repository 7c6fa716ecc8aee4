//! How the subgroup convolution families (tiled, tiled deconvolution, Winograd), which read their
//! storage through shaders/storage_f32.wgsl or storage_u64.wgsl, move their vec4s: as four
//! 32-bit floats or as two 64-bit words of the same bytes, chosen per device when the kernels
//! are compiled.

use crate::{Error, Result};

/// The word size of the subgroup kernels' storage accesses (conv3x3_tiled(_head).wgsl,
/// deconv4x4_tiled.wgsl, winograd_*.wgsl; the direct kernels always use `vec4<f32>`). The
/// buffers, their layout and every result are the same either way (the 64-bit words are the
/// vec4's bytes, bitcast back exactly); what changes is the code the driver generates for each
/// access.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum StorageWords {
    /// [`StorageWords::U64`] on CPU adapters (lavapipe) that offer `Features::SHADER_INT64`,
    /// where it was measured faster (docs/PERFORMANCE.md, "64-bit storage words"); else
    /// [`StorageWords::F32`].
    #[default]
    Auto,
    /// `array<vec4<f32>>` accesses (shaders/storage_f32.wgsl).
    F32,
    /// `array<vec2<u64>>` accesses of the same bytes (shaders/storage_u64.wgsl): on lavapipe
    /// each lane's access costs per component, so two 64-bit components cost less than four
    /// 32-bit ones. Needs `Features::SHADER_INT64`.
    U64,
}

impl StorageWords {
    /// The word size the kernels use on `device` (never `Auto`), or why the device cannot use
    /// the one asked for.
    pub(crate) fn resolve(self, device: &wgpu::Device) -> Result<Self> {
        let int64 = device.features().contains(wgpu::Features::SHADER_INT64);
        let cpu = device.adapter_info().device_type == wgpu::DeviceType::Cpu;
        match self {
            Self::Auto if int64 && cpu => Ok(Self::U64),
            Self::Auto => Ok(Self::F32),
            Self::U64 if !int64 => Err(Error::DeviceLimit(
                "StorageWords::U64 needs a device with Features::SHADER_INT64".into(),
            )),
            other => Ok(other),
        }
    }
}

/// Which activation bindings of a convolution dispatch hold f16 (shaders/storage_f16.wgsl): the
/// input (binding 2), the output (3) and the extra tensor (4). Each one set adds its define
/// (`INPUT_F16`, `OUTPUT_F16`, `EXTRA_F16`) to the module and halves that tensor's bytes per
/// channel group (8 instead of 16). [`Halves::NONE`] is the f32 engine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Halves {
    /// Binding 2 is f16.
    pub input: bool,
    /// Binding 3 is f16.
    pub output: bool,
    /// Binding 4 is f16.
    pub extra: bool,
}

impl Halves {
    /// Every binding in f32.
    pub const NONE: Self = Self {
        input: false,
        output: false,
        extra: false,
    };

    /// Every activation binding may be f16 (what a storage-prelude family accepts).
    pub const ALL: Self = Self {
        input: true,
        output: true,
        extra: true,
    };

    /// Only the input in f16.
    pub const INPUT: Self = Self {
        input: true,
        output: false,
        extra: false,
    };

    /// Only the output in f16.
    pub const OUTPUT: Self = Self {
        input: false,
        output: true,
        extra: false,
    };

    /// The input and the output in f16 (a layer between two f16 layers).
    pub const INPUT_OUTPUT: Self = Self {
        input: true,
        output: true,
        extra: false,
    };

    /// No binding is f16.
    pub fn is_none(self) -> bool {
        self == Self::NONE
    }

    /// Every binding `self` puts in f16, `other` allows.
    pub fn within(self, other: Self) -> bool {
        (!self.input || other.input)
            && (!self.output || other.output)
            && (!self.extra || other.extra)
    }

    /// The shader defines, in binding order.
    pub fn defines(self) -> impl Iterator<Item = &'static str> {
        [
            (self.input, "INPUT_F16"),
            (self.output, "OUTPUT_F16"),
            (self.extra, "EXTRA_F16"),
        ]
        .into_iter()
        .filter_map(|(on, define)| on.then_some(define))
    }
}
