//! Loading DGORNet checkpoints from safetensors: validation, dtype conversion, BatchNorm folding.
//!
//! The file is `model.state_dict()` saved by `safetensors.torch.save_file` (docs/MODEL.md §6).
//! Every shape is checked against [`crate::model`] at load, so a wrong checkpoint fails here with
//! the tensor's name instead of producing garbage later.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use crate::model::{
    drm_layers, opm_layers, DepthAlignment, FillAlignment, LayerKind, LayerSpec, ModelConfig,
    BN_EPS,
};
use crate::{Error, Result};

/// The format version a checkpoint without `dgornet.version` is taken to be.
pub const FORMAT_VERSION: &str = "1";
/// The format versions this crate reads: 2 adds `dgornet.depth_alignment`, 3
/// `dgornet.fill_alignment` (MODEL.md §6.2).
pub const FORMAT_VERSIONS: [&str; 3] = ["1", "2", "3"];

/// One layer with BatchNorm folded in: `conv(weight) + bias`, then the spec's activation.
#[derive(Clone, Debug)]
pub struct FoldedLayer {
    /// What the layer is.
    pub spec: LayerSpec,
    /// Weight in the PyTorch layout of [`LayerSpec::weight_shape`].
    pub weight: Vec<f32>,
    /// One bias per output channel (the folded BatchNorm shift, or the head's bias).
    pub bias: Vec<f32>,
}

#[cfg(test)]
impl FoldedLayer {
    /// A layer of `spec` whose `i`-th weight is `weight(i)`, with zero bias (packing tests).
    pub(crate) fn from_fn(spec: LayerSpec, weight: impl Fn(usize) -> f32) -> Self {
        Self {
            weight: (0..spec.weight_len()).map(weight).collect(),
            bias: vec![0.0; spec.cout],
            spec,
        }
    }
}

/// A validated, folded DGORNet checkpoint.
///
/// Its fields are private so that every `Weights` went through the checks at load (or is
/// [`Weights::random`]): the layer lists always have the shapes `model::opm_layers` and
/// `model::drm_layers` give, which the engine and the CPU reference rely on.
#[derive(Clone, Debug)]
pub struct Weights {
    config: ModelConfig,
    opm: Vec<FoldedLayer>,
    drm: Vec<FoldedLayer>,
    metadata: BTreeMap<String, String>,
    warnings: Vec<String>,
}

impl Weights {
    /// Normalisation and position-map settings from the metadata.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// OPM blocks 0–5, then the head (`model::opm_layers` order and shapes).
    pub fn opm(&self) -> &[FoldedLayer] {
        &self.opm
    }

    /// DRM conv1–conv6, then the head (`model::drm_layers` order and shapes).
    pub fn drm(&self) -> &[FoldedLayer] {
        &self.drm
    }

    /// `(K, B)` where the DRM's head has no weights but zeros, so that its output is its bias at
    /// every pixel whatever the DRM's input: the shipped weights' DRM is such an identity
    /// (`K = 1`, `B = 0`), and the engine then writes K and B once instead of running the DRM.
    pub fn constant_drm_head(&self) -> Option<[f32; 2]> {
        let head = self.drm.last()?;
        (head.bias.len() == 2 && head.weight.iter().all(|&w| w == 0.0))
            .then(|| [head.bias[0], head.bias[1]])
    }

    /// All metadata of the file, `dgornet.*` and others.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// Non-fatal findings: unknown tensors or metadata keys, a missing version.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Reads and validates a checkpoint file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes)
    }

    /// Validates a checkpoint held in memory (e.g. embedded with `include_bytes!`).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let (_, header) =
            SafeTensors::read_metadata(bytes).map_err(|e| Error::Checkpoint(e.to_string()))?;
        let tensors =
            SafeTensors::deserialize(bytes).map_err(|e| Error::Checkpoint(e.to_string()))?;
        let metadata: BTreeMap<String, String> = header
            .metadata()
            .as_ref()
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let mut warnings = Vec::new();
        let config = parse_metadata(&metadata, &mut warnings)?;

        let mut used = HashSet::new();
        let mut fold = |spec: LayerSpec| fold_layer(&tensors, spec, &mut used);
        let opm = opm_layers(&config)
            .into_iter()
            .map(&mut fold)
            .collect::<Result<Vec<_>>>()?;
        let drm = drm_layers()
            .into_iter()
            .map(&mut fold)
            .collect::<Result<Vec<_>>>()?;

        let mut unknown: Vec<&str> = tensors
            .names()
            .into_iter()
            .filter(|n| !used.contains(*n) && !n.ends_with(".bn.num_batches_tracked"))
            .collect();
        unknown.sort_unstable();
        for name in unknown {
            warnings.push(format!("ignoring unknown tensor `{name}`"));
        }
        Ok(Self {
            config,
            opm,
            drm,
            metadata,
            warnings,
        })
    }

    /// True when the checkpoint says it is untrained (`dgornet.placeholder = "true"`).
    pub fn is_placeholder(&self) -> bool {
        self.metadata.get("dgornet.placeholder").map(String::as_str) == Some("true")
    }

    /// Deterministic random weights (already folded) for tests and benchmarks.
    ///
    /// Scaled so activations stay of order one through the network, which keeps comparisons
    /// between implementations meaningful.
    pub fn random(config: ModelConfig, seed: u64) -> Self {
        let mut rng = SplitMix64(seed);
        let mut make = |spec: LayerSpec| {
            let fan_in = match spec.kind {
                LayerKind::Conv3x3 { .. } => spec.cin * 9,
                LayerKind::Deconv4x4 => spec.cin * 4,
            };
            let bound = (6.0 / fan_in as f64).sqrt();
            let weight = (0..spec.weight_len())
                .map(|_| (rng.next_signed() * bound) as f32)
                .collect();
            let bias = (0..spec.cout)
                .map(|_| (rng.next_signed() * 0.2) as f32)
                .collect();
            FoldedLayer { spec, weight, bias }
        };
        let opm = opm_layers(&config).into_iter().map(&mut make).collect();
        let drm = drm_layers().into_iter().map(&mut make).collect();
        Self {
            config,
            opm,
            drm,
            metadata: BTreeMap::from([("dgornet.placeholder".into(), "true".into())]),
            warnings: Vec::new(),
        }
    }
}

/// A tiny deterministic generator; enough for test weights, not worth a dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn next_signed(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// A key whose value names one of `choices` (the first is the default when it is absent);
/// any other than the first needs one of the format versions `needs.1` (`needs.0` is the
/// file's).
fn parse_choice<T: Copy>(
    meta: &BTreeMap<String, String>,
    key: &str,
    choices: &[(&str, T)],
    needs: (&str, &[&str]),
) -> Result<T> {
    let Some(v) = meta.get(key) else {
        return Ok(choices[0].1);
    };
    let bad = |reason: String| Error::Metadata {
        key: key.into(),
        reason,
    };
    let names: Vec<&str> = choices.iter().map(|c| c.0).collect();
    let index = names
        .iter()
        .position(|n| *n == v.trim())
        .ok_or_else(|| bad(format!("expected one of {names:?}, got {v:?}")))?;
    let (version, versions) = needs;
    if index > 0 && !versions.contains(&version) {
        return Err(bad(format!(
            "{v:?} needs format version {} (`dgornet.version` is {version:?})",
            versions.join(" or ")
        )));
    }
    Ok(choices[index].1)
}

fn parse_metadata(
    meta: &BTreeMap<String, String>,
    warnings: &mut Vec<String>,
) -> Result<ModelConfig> {
    let mut config = ModelConfig::default();
    let version = match meta.get("dgornet.version") {
        None => {
            warnings.push(format!(
                "checkpoint has no `dgornet.version` metadata; assuming format {FORMAT_VERSION}"
            ));
            FORMAT_VERSION
        }
        Some(v) if FORMAT_VERSIONS.contains(&v.trim()) => v.trim(),
        Some(v) => {
            return Err(Error::Metadata {
                key: "dgornet.version".into(),
                reason: format!(
                    "format version {v:?} is not supported (this build reads {FORMAT_VERSIONS:?})"
                ),
            })
        }
    };
    config.depth_alignment = parse_choice(
        meta,
        "dgornet.depth_alignment",
        &DepthAlignment::ALL.map(|a| (a.as_str(), a)),
        (version, &["2", "3"]),
    )?;
    config.fill_alignment = parse_choice(
        meta,
        "dgornet.fill_alignment",
        &FillAlignment::ALL.map(|a| (a.as_str(), a)),
        (version, &["3"]),
    )?;
    if let Some(v) = meta.get("dgornet.image_mean") {
        config.image_mean = parse_triplet("dgornet.image_mean", v, false)?;
    }
    if let Some(v) = meta.get("dgornet.image_std") {
        config.image_std = parse_triplet("dgornet.image_std", v, true)?;
    }
    if let Some(v) = meta.get("dgornet.position_channels_per_axis") {
        let bad = |reason: &str| Error::Metadata {
            key: "dgornet.position_channels_per_axis".into(),
            reason: format!("{reason} (got {v:?})"),
        };
        let n: usize = v.trim().parse().map_err(|_| bad("expected an integer"))?;
        if n % 2 != 0 || n > 64 {
            return Err(bad("expected an even integer between 0 and 64"));
        }
        config.position_channels_per_axis = n;
    }
    if let Some(v) = meta.get("dgornet.placeholder") {
        if v != "true" && v != "false" {
            return Err(Error::Metadata {
                key: "dgornet.placeholder".into(),
                reason: format!("expected \"true\" or \"false\", got {v:?}"),
            });
        }
    }
    const KNOWN: [&str; 11] = [
        "dgornet.version",
        "dgornet.depth_alignment",
        "dgornet.fill_alignment",
        "dgornet.image_mean",
        "dgornet.image_std",
        "dgornet.position_channels_per_axis",
        "dgornet.placeholder",
        "dgornet.description",
        "dgornet.training_data",
        "dgornet.commit",
        "dgornet.final_losses",
    ];
    for key in meta.keys().filter(|k| k.starts_with("dgornet.")) {
        if !KNOWN.contains(&key.as_str()) {
            warnings.push(format!("ignoring unknown metadata key `{key}`"));
        }
    }
    Ok(config)
}

/// A JSON array of numbers such as `[0.485, 0.456, 0.406]`; `None` for anything else. (The
/// metadata holds nothing more, so the engine needs no JSON parser.)
fn parse_number_array(text: &str) -> Option<Vec<f64>> {
    let inner = text.trim().strip_prefix('[')?.strip_suffix(']')?;
    if inner.trim().is_empty() {
        return Some(Vec::new());
    }
    inner
        .split(',')
        .map(|item| parse_json_number(item.trim()))
        .collect()
}

/// A JSON number (`-?digits[.digits][e±digits]`); Rust's parser alone would also take `inf`.
fn parse_json_number(text: &str) -> Option<f64> {
    let starts_well = text.starts_with('-') || text.starts_with(|c: char| c.is_ascii_digit());
    let allowed = text
        .chars()
        .all(|c| c.is_ascii_digit() || matches!(c, '-' | '+' | '.' | 'e' | 'E'));
    if !(starts_well && allowed) {
        return None;
    }
    text.parse().ok()
}

fn parse_triplet(key: &str, value: &str, positive: bool) -> Result<[f32; 3]> {
    let bad = |reason: &str| Error::Metadata {
        key: key.into(),
        reason: format!("{reason} (got {value:?})"),
    };
    let parsed =
        parse_number_array(value).ok_or_else(|| bad("expected a JSON array of 3 numbers"))?;
    let [a, b, c] = parsed[..] else {
        return Err(bad("expected a JSON array of 3 numbers"));
    };
    let out = [a as f32, b as f32, c as f32];
    if out
        .iter()
        .any(|v| !v.is_finite() || (positive && *v <= 0.0))
    {
        return Err(bad(if positive {
            "values must be finite and positive"
        } else {
            "values must be finite"
        }));
    }
    Ok(out)
}

/// Reads a float tensor of the expected shape as f32, naming it in every error.
fn read_tensor(
    tensors: &SafeTensors<'_>,
    name: &str,
    expected: &[usize],
    used: &mut HashSet<String>,
) -> Result<Vec<f32>> {
    let view: TensorView<'_> = tensors.tensor(name).map_err(|_| Error::MissingTensor {
        name: name.to_string(),
    })?;
    used.insert(name.to_string());
    if view.shape() != expected {
        return Err(Error::ShapeMismatch {
            name: name.to_string(),
            expected: expected.to_vec(),
            got: view.shape().to_vec(),
        });
    }
    let data = view.data();
    let values: Vec<f32> = match view.dtype() {
        Dtype::F32 => data
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        Dtype::F16 => data
            .chunks_exact(2)
            .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
            .collect(),
        Dtype::BF16 => data
            .chunks_exact(2)
            .map(|b| half::bf16::from_le_bytes([b[0], b[1]]).to_f32())
            .collect(),
        other => {
            return Err(Error::UnsupportedDtype {
                name: name.to_string(),
                dtype: format!("{other:?}"),
            })
        }
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidTensor {
            name: name.to_string(),
            reason: format!("element {i} is {}", values[i]),
        });
    }
    Ok(values)
}

/// Loads one layer and folds its BatchNorm (docs/MODEL.md §6.3), computing in f64.
fn fold_layer(
    tensors: &SafeTensors<'_>,
    spec: LayerSpec,
    used: &mut HashSet<String>,
) -> Result<FoldedLayer> {
    let raw = read_tensor(tensors, &spec.weight_key, &spec.weight_shape(), used)?;
    let cout = spec.cout;
    if !spec.batch_norm {
        let bias = read_tensor(tensors, &format!("{}.bias", spec.prefix), &[cout], used)?;
        return Ok(FoldedLayer {
            spec,
            weight: raw,
            bias,
        });
    }
    let bn = |field: &str, used: &mut HashSet<String>| {
        read_tensor(
            tensors,
            &format!("{}.bn.{field}", spec.prefix),
            &[cout],
            used,
        )
    };
    let gamma = bn("weight", used)?;
    let beta = bn("bias", used)?;
    let mean = bn("running_mean", used)?;
    let var = bn("running_var", used)?;
    if let Some(o) = var.iter().position(|v| *v < 0.0) {
        return Err(Error::InvalidTensor {
            name: format!("{}.bn.running_var", spec.prefix),
            reason: format!("channel {o} has negative variance {}", var[o]),
        });
    }
    let scale: Vec<f64> = (0..cout)
        .map(|o| gamma[o] as f64 / (var[o] as f64 + BN_EPS).sqrt())
        .collect();
    let bias = (0..cout)
        .map(|o| (beta[o] as f64 - scale[o] * mean[o] as f64) as f32)
        .collect();
    let weight = raw
        .iter()
        .enumerate()
        .map(|(i, &w)| {
            let o = match spec.kind {
                // [cout, cin, 3, 3]
                LayerKind::Conv3x3 { .. } => i / (spec.cin * 9),
                // [cin, cout, 4, 4]
                LayerKind::Deconv4x4 => (i / 16) % cout,
            };
            (w as f64 * scale[o]) as f32
        })
        .collect();
    Ok(FoldedLayer { spec, weight, bias })
}
