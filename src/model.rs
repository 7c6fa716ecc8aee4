//! The DGORNet architecture as data: layer shapes, names and constants from docs/MODEL.md.
//!
//! The loader, the CPU reference and the GPU planner all walk these tables, so the network is
//! written down once.

use crate::frame::Size;

/// BatchNorm epsilon (docs/MODEL.md §3).
pub const BN_EPS: f64 = 1e-5;
/// LeakyReLU negative slope (docs/MODEL.md §3).
pub const LEAKY_SLOPE: f32 = 0.1;
/// The hourglass halves the resolution twice, so the canvas is a multiple of this.
pub const CANVAS_MULTIPLE: usize = 4;
/// Width of the hourglass (MSDESIS's hourglass2D with 6 input planes: 2 × 6).
pub const DRM_WIDTH: usize = 12;
/// Channels fed to the DRM: image (3), M, d, s.
pub const DRM_INPUT_CHANNELS: usize = 6;
/// OPM block widths (docs/MODEL.md §4.1).
pub const OPM_WIDTHS: [usize; 6] = [64, 128, 128, 64, 32, 16];
/// SCARED image mean used by MSDESIS, the default when a checkpoint carries none.
pub const DEFAULT_IMAGE_MEAN: [f32; 3] = [0.5339, 0.3666, 0.4537];
/// SCARED image standard deviation used by MSDESIS.
pub const DEFAULT_IMAGE_STD: [f32; 3] = [0.2006, 0.1978, 0.2128];
/// Default number of position-map channels per axis (N).
pub const DEFAULT_POSITION_CHANNELS_PER_AXIS: usize = 4;

/// How the monocular input is aligned to the stereo before the network (docs/MODEL.md §2
/// step 3b; checkpoint key `dgornet.depth_alignment`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DepthAlignment {
    /// `d` is the mean-normalised inverse depth (format version 1).
    #[default]
    None,
    /// `d ← a·d + c`, a robust affine fit of `d` to `s` (format version 2).
    RobustAffine,
}

impl DepthAlignment {
    /// Every alignment, in metadata order.
    pub const ALL: [Self; 2] = [Self::None, Self::RobustAffine];

    /// The alignment whose metadata value is `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.as_str() == name)
    }

    /// The metadata value (`"none"`, `"robust-affine"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::RobustAffine => "robust-affine",
        }
    }
}

/// Settings a checkpoint carries in its metadata (docs/MODEL.md §6.2).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelConfig {
    /// Per-channel RGB mean for normalisation.
    pub image_mean: [f32; 3],
    /// Per-channel RGB standard deviation.
    pub image_std: [f32; 3],
    /// N: sine-embedding channels per axis (even; 0 disables the position map).
    pub position_channels_per_axis: usize,
    /// §2 step 3b.
    pub depth_alignment: DepthAlignment,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            image_mean: DEFAULT_IMAGE_MEAN,
            image_std: DEFAULT_IMAGE_STD,
            position_channels_per_axis: DEFAULT_POSITION_CHANNELS_PER_AXIS,
            depth_alignment: DepthAlignment::None,
        }
    }
}

impl ModelConfig {
    /// Channels of the OPM input: image (3) + position map (2N) + d + s.
    pub fn opm_input_channels(&self) -> usize {
        3 + 2 * self.position_channels_per_axis + 2
    }
}

/// What a layer computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayerKind {
    /// 3×3 convolution, zero padding 1, the given stride. Weight `[cout, cin, 3, 3]`.
    Conv3x3 {
        /// 1 or 2.
        stride: usize,
    },
    /// ConvTranspose2d k4 s2 p1. Weight `[cin, cout, 4, 4]`.
    Deconv4x4,
}

/// One layer of the network, with the checkpoint names of its tensors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LayerSpec {
    /// The state_dict prefix, e.g. `opm.blocks.0` or `drm.head`.
    pub prefix: String,
    /// The key of the weight under the prefix (`conv`, `deconv` or nothing for heads).
    pub weight_key: String,
    /// The computation.
    pub kind: LayerKind,
    /// Input channels.
    pub cin: usize,
    /// Output channels.
    pub cout: usize,
    /// Followed by an inference BatchNorm (`<prefix>.bn.*`); otherwise the layer has a bias.
    pub batch_norm: bool,
    /// Followed by LeakyReLU 0.1 (after the DRM skip-add for conv5).
    pub leaky_relu: bool,
}

impl LayerSpec {
    fn block(prefix: String, cin: usize, cout: usize, stride: usize) -> Self {
        Self {
            weight_key: format!("{prefix}.conv.weight"),
            prefix,
            kind: LayerKind::Conv3x3 { stride },
            cin,
            cout,
            batch_norm: true,
            leaky_relu: true,
        }
    }

    fn head(prefix: &str, cin: usize, cout: usize) -> Self {
        Self {
            weight_key: format!("{prefix}.weight"),
            prefix: prefix.to_string(),
            kind: LayerKind::Conv3x3 { stride: 1 },
            cin,
            cout,
            batch_norm: false,
            leaky_relu: false,
        }
    }

    fn deconv(prefix: &str, cin: usize, cout: usize, leaky_relu: bool) -> Self {
        Self {
            weight_key: format!("{prefix}.deconv.weight"),
            prefix: prefix.to_string(),
            kind: LayerKind::Deconv4x4,
            cin,
            cout,
            batch_norm: true,
            leaky_relu,
        }
    }

    /// The weight's shape in the PyTorch layout.
    pub fn weight_shape(&self) -> Vec<usize> {
        match self.kind {
            LayerKind::Conv3x3 { .. } => vec![self.cout, self.cin, 3, 3],
            LayerKind::Deconv4x4 => vec![self.cin, self.cout, 4, 4],
        }
    }

    /// Number of weight elements.
    pub fn weight_len(&self) -> usize {
        self.weight_shape().iter().product()
    }

    /// Multiply-accumulates per output pixel.
    pub fn macs_per_output_pixel(&self) -> usize {
        match self.kind {
            LayerKind::Conv3x3 { .. } => self.cin * self.cout * 9,
            // Each output pixel of a k4 s2 deconv receives 2×2 taps per input channel.
            LayerKind::Deconv4x4 => self.cin * self.cout * 4,
        }
    }
}

/// The OPM's six ConvBnLRelu blocks followed by its 1-channel head.
pub fn opm_layers(config: &ModelConfig) -> Vec<LayerSpec> {
    let mut layers = Vec::with_capacity(7);
    let mut cin = config.opm_input_channels();
    for (b, &cout) in OPM_WIDTHS.iter().enumerate() {
        layers.push(LayerSpec::block(format!("opm.blocks.{b}"), cin, cout, 1));
        cin = cout;
    }
    layers.push(LayerSpec::head("opm.head", cin, 1));
    layers
}

/// The DRM hourglass in order conv1, conv2, conv3, conv4, conv5, conv6, head.
pub fn drm_layers() -> Vec<LayerSpec> {
    let w = DRM_WIDTH;
    vec![
        LayerSpec::block("drm.conv1".into(), DRM_INPUT_CHANNELS, w, 2),
        LayerSpec::block("drm.conv2".into(), w, w, 1),
        LayerSpec::block("drm.conv3".into(), w, w, 2),
        LayerSpec::block("drm.conv4".into(), w, w, 1),
        // conv5's activation comes after the skip-add, so the layer itself has none.
        LayerSpec::deconv("drm.conv5", w, w, false),
        LayerSpec::deconv("drm.conv6", w, DRM_INPUT_CHANNELS, true),
        LayerSpec::head("drm.head", DRM_INPUT_CHANNELS, 2),
    ]
}

/// Trainable parameters (conv weights, head biases, BatchNorm γ and β), as docs/MODEL.md counts.
pub fn parameter_count(config: &ModelConfig) -> usize {
    opm_layers(config)
        .iter()
        .chain(drm_layers().iter())
        .map(|l| l.weight_len() + if l.batch_norm { 2 * l.cout } else { l.cout })
        .sum()
}

/// The canvas of a frame: both sides rounded up to a multiple of 4.
pub fn canvas_size(frame: Size) -> Size {
    Size::new(
        frame.width.div_ceil(CANVAS_MULTIPLE) * CANVAS_MULTIPLE,
        frame.height.div_ceil(CANVAS_MULTIPLE) * CANVAS_MULTIPLE,
    )
}

/// Floating-point operations (2 per MAC) of one forward pass on an `hp×wp` canvas.
pub fn flops(config: &ModelConfig, canvas_height: usize, canvas_width: usize) -> f64 {
    let px = (canvas_height * canvas_width) as f64;
    let opm: f64 = opm_layers(config)
        .iter()
        .map(|l| l.macs_per_output_pixel() as f64 * px)
        .sum();
    let scale = [0.25, 0.25, 1.0 / 16.0, 1.0 / 16.0, 0.25, 1.0, 1.0];
    let drm: f64 = drm_layers()
        .iter()
        .zip(scale)
        .map(|(l, s)| l.macs_per_output_pixel() as f64 * px * s)
        .sum();
    2.0 * (opm + drm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_count_matches_model_md() {
        assert_eq!(parameter_count(&ModelConfig::default()), 334_683);
    }

    #[test]
    fn full_hd_cost_is_as_documented() {
        let tflop = flops(&ModelConfig::default(), 1024, 1280) / 1e12;
        assert!((tflop - 0.85).abs() < 0.01, "{tflop} TFLOP");
    }
}
