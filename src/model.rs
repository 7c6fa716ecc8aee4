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

/// How the fusion's fill is aligned after the network (docs/MODEL.md §4.4), from the
/// checkpoint's `dgornet.fill_alignment`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FillAlignment {
    /// The fill is `d̂ = K·d + B` (format versions 1 and 2).
    #[default]
    None,
    /// On a frame with dense stereo, `d̂` refitted to the stereo the network trusts (W > 0.5)
    /// by §2 step 3b's robust fit (format version 3).
    TrustedDense,
}

impl FillAlignment {
    /// Every fill alignment, in metadata order.
    pub const ALL: [Self; 2] = [Self::None, Self::TrustedDense];

    /// The fill alignment whose metadata value is `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.as_str() == name)
    }

    /// The metadata value (`"none"`, `"trusted-dense"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::TrustedDense => "trusted-dense",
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
    /// §4.4.
    pub fill_alignment: FillAlignment,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            image_mean: DEFAULT_IMAGE_MEAN,
            image_std: DEFAULT_IMAGE_STD,
            position_channels_per_axis: DEFAULT_POSITION_CHANNELS_PER_AXIS,
            depth_alignment: DepthAlignment::None,
            fill_alignment: FillAlignment::None,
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

/// A layer of the network by name: the engine's emitters, windows, reports and kernel choice
/// refer to layers by these, never by their position in a list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LayerId {
    /// OPM block `0..6` (`opm.blocks.<n>`); block 0 reads the packed frame and the position
    /// tables.
    OpmBlock(usize),
    /// The OPM's one-channel head (the stereo weight before its sigmoid).
    OpmHead,
    /// A layer of the DRM hourglass.
    Drm(DrmLayer),
}

impl LayerId {
    /// The checkpoint's state_dict prefix, e.g. `opm.blocks.2`, `opm.head` or `drm.conv5`.
    pub fn prefix(self) -> String {
        match self {
            Self::OpmBlock(block) => format!("opm.blocks.{block}"),
            Self::OpmHead => "opm.head".into(),
            Self::Drm(layer) => format!("drm.{}", layer.name()),
        }
    }

    /// A head: a plain convolution with a bias, no BatchNorm and no activation.
    pub fn is_head(self) -> bool {
        matches!(self, Self::OpmHead | Self::Drm(DrmLayer::Head))
    }
}

/// The DRM hourglass's layers in execution order (docs/MODEL.md §4.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DrmLayer {
    /// 3×3, stride 2: full to half resolution.
    Conv1,
    /// 3×3 at half resolution; its output is conv5's skip tensor.
    Conv2,
    /// 3×3, stride 2: half to quarter resolution.
    Conv3,
    /// 3×3 at quarter resolution.
    Conv4,
    /// 4×4 transposed, quarter to half resolution, plus conv2's output before its LeakyReLU.
    Conv5,
    /// 4×4 transposed, half to full resolution.
    Conv6,
    /// 3×3 to the two channels K and B.
    Head,
}

impl DrmLayer {
    /// Every layer, in execution order ([`drm_layers`] order).
    pub const ALL: [Self; 7] = [
        Self::Conv1,
        Self::Conv2,
        Self::Conv3,
        Self::Conv4,
        Self::Conv5,
        Self::Conv6,
        Self::Head,
    ];

    /// The name under `drm.` (`conv1` … `conv6`, `head`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Conv1 => "conv1",
            Self::Conv2 => "conv2",
            Self::Conv3 => "conv3",
            Self::Conv4 => "conv4",
            Self::Conv5 => "conv5",
            Self::Conv6 => "conv6",
            Self::Head => "head",
        }
    }

    /// The layer's position in [`DrmLayer::ALL`] and [`drm_layers`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One layer of the network, with the checkpoint names of its tensors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LayerSpec {
    /// Which layer this is.
    pub id: LayerId,
    /// The state_dict prefix, e.g. `opm.blocks.0` or `drm.head` ([`LayerId::prefix`]).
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
    /// The input's resolution: the network canvas divided by this (1, 2 or 4).
    pub input_divisor: usize,
    /// The output's resolution: the network canvas divided by this.
    pub output_divisor: usize,
    /// The layer whose output is added to this one's before the activation (conv5: conv2).
    pub skip: Option<DrmLayer>,
}

impl LayerSpec {
    /// A layer of `kind` at full resolution with a bias, no BatchNorm and no activation (a
    /// head); the builders below change what differs.
    fn new(id: LayerId, weight_key: &str, kind: LayerKind, cin: usize, cout: usize) -> Self {
        let prefix = id.prefix();
        Self {
            id,
            weight_key: match weight_key {
                "" => format!("{prefix}.weight"),
                key => format!("{prefix}.{key}.weight"),
            },
            prefix,
            kind,
            cin,
            cout,
            batch_norm: false,
            leaky_relu: false,
            input_divisor: 1,
            output_divisor: 1,
            skip: None,
        }
    }

    /// A ConvBnLRelu block of `stride`.
    fn block(id: LayerId, cin: usize, cout: usize, stride: usize) -> Self {
        Self {
            batch_norm: true,
            leaky_relu: true,
            ..Self::new(id, "conv", LayerKind::Conv3x3 { stride }, cin, cout)
        }
    }

    /// A 3×3 head.
    fn head(id: LayerId, cin: usize, cout: usize) -> Self {
        Self::new(id, "", LayerKind::Conv3x3 { stride: 1 }, cin, cout)
    }

    /// A DeconvBn(LRelu) layer.
    fn deconv(id: LayerId, cin: usize, cout: usize, leaky_relu: bool) -> Self {
        Self {
            batch_norm: true,
            leaky_relu,
            ..Self::new(id, "deconv", LayerKind::Deconv4x4, cin, cout)
        }
    }

    /// The same layer reading at `1/input` and writing at `1/output` of the canvas.
    fn at(self, input_divisor: usize, output_divisor: usize) -> Self {
        Self {
            input_divisor,
            output_divisor,
            ..self
        }
    }

    /// The stride of a 3×3 layer (2 for a transposed layer, which upsamples by it).
    pub fn stride(&self) -> usize {
        match self.kind {
            LayerKind::Conv3x3 { stride } => stride,
            LayerKind::Deconv4x4 => 2,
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
    let mut layers = Vec::with_capacity(OPM_WIDTHS.len() + 1);
    let mut cin = config.opm_input_channels();
    for (b, &cout) in OPM_WIDTHS.iter().enumerate() {
        layers.push(LayerSpec::block(LayerId::OpmBlock(b), cin, cout, 1));
        cin = cout;
    }
    layers.push(LayerSpec::head(LayerId::OpmHead, cin, 1));
    layers
}

/// The DRM hourglass in [`DrmLayer::ALL`] order: conv1 … conv6, then the head.
pub fn drm_layers() -> Vec<LayerSpec> {
    use DrmLayer::*;
    let (w, io) = (DRM_WIDTH, DRM_INPUT_CHANNELS);
    let id = LayerId::Drm;
    vec![
        LayerSpec::block(id(Conv1), io, w, 2).at(1, 2),
        LayerSpec::block(id(Conv2), w, w, 1).at(2, 2),
        LayerSpec::block(id(Conv3), w, w, 2).at(2, 4),
        LayerSpec::block(id(Conv4), w, w, 1).at(4, 4),
        // conv5's activation comes after the skip-add, so the layer itself has none; the pass
        // applies it (docs/MODEL.md §4.2).
        LayerSpec {
            skip: Some(Conv2),
            ..LayerSpec::deconv(id(Conv5), w, w, false).at(4, 2)
        },
        LayerSpec::deconv(id(Conv6), w, io, true).at(2, 1),
        LayerSpec::head(id(Head), io, 2),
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
    let drm: f64 = drm_layers()
        .iter()
        .map(|l| l.macs_per_output_pixel() as f64 * px / (l.output_divisor.pow(2) as f64))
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
    fn names_are_the_checkpoints() {
        let opm: Vec<_> = opm_layers(&ModelConfig::default())
            .into_iter()
            .map(|l| (l.prefix, l.weight_key))
            .collect();
        assert_eq!(
            opm[0],
            ("opm.blocks.0".into(), "opm.blocks.0.conv.weight".into())
        );
        assert_eq!(opm[6], ("opm.head".into(), "opm.head.weight".into()));
        let drm = drm_layers();
        for (spec, id) in drm.iter().zip(DrmLayer::ALL) {
            assert_eq!(spec.id, LayerId::Drm(id));
            assert_eq!(spec.id.prefix(), spec.prefix);
        }
        assert_eq!(drm[4].weight_key, "drm.conv5.deconv.weight");
        assert_eq!(drm[6].weight_key, "drm.head.weight");
    }

    #[test]
    fn drm_resolutions_chain_and_the_skip_matches_its_target() {
        let drm = drm_layers();
        assert_eq!(drm[0].input_divisor, 1);
        for pair in drm.windows(2) {
            assert_eq!(pair[0].output_divisor, pair[1].input_divisor);
        }
        assert_eq!(drm.last().unwrap().output_divisor, 1);
        for layer in &drm {
            let stride = layer.stride();
            let expected = match layer.kind {
                LayerKind::Conv3x3 { .. } => layer.input_divisor * stride,
                LayerKind::Deconv4x4 => layer.input_divisor / stride,
            };
            assert_eq!(layer.output_divisor, expected, "{}", layer.prefix);
            if let Some(skip) = layer.skip {
                let source = &drm[skip.index()];
                assert_eq!(
                    (source.cout, source.output_divisor),
                    (layer.cout, layer.output_divisor)
                );
            }
        }
    }

    #[test]
    fn full_hd_cost_is_as_documented() {
        let tflop = flops(&ModelConfig::default(), 1024, 1280) / 1e12;
        assert!((tflop - 0.85).abs() < 0.01, "{tflop} TFLOP");
    }
}
