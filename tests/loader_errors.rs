//! Checkpoint loading (docs/MODEL.md §6): valid files in every float dtype, BatchNorm folding
//! checked numerically, and every documented error or warning, each asserting the error
//! variant and that the message names the offending tensor or metadata key.
//!
//! Checkpoints are built in memory with `safetensors::serialize` from the layer tables in
//! `dgor_gpu::model`, so these tests need no fixture files.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};

use dgor_gpu::model::{
    drm_layers, opm_layers, DepthAlignment, FillAlignment, LayerKind, LayerSpec, ModelConfig,
};
use dgor_gpu::weights::FoldedLayer;
use dgor_gpu::{Error, Weights};
use safetensors::tensor::{Dtype, View};

// ---------------------------------------------------------------------------------------------
// Building checkpoints.

/// One stored tensor: dtype, shape and little-endian bytes.
#[derive(Clone, Debug)]
struct Raw {
    dtype: Dtype,
    shape: Vec<usize>,
    data: Vec<u8>,
}

impl View for &Raw {
    fn dtype(&self) -> Dtype {
        self.dtype
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        Cow::Borrowed(&self.data)
    }
    fn data_len(&self) -> usize {
        self.data.len()
    }
}

impl Raw {
    fn f32(shape: Vec<usize>, values: &[f32]) -> Self {
        assert_eq!(shape.iter().product::<usize>(), values.len());
        Self {
            dtype: Dtype::F32,
            shape,
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    fn f64(shape: Vec<usize>, values: &[f64]) -> Self {
        Self {
            dtype: Dtype::F64,
            shape,
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    fn i32(shape: Vec<usize>, values: &[i32]) -> Self {
        Self {
            dtype: Dtype::I32,
            shape,
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    fn counter(count: i64) -> Self {
        Self {
            dtype: Dtype::I64,
            shape: vec![],
            data: count.to_le_bytes().to_vec(),
        }
    }

    /// The values of a float tensor, as the loader should see them.
    fn values(&self) -> Vec<f32> {
        match self.dtype {
            Dtype::F32 => self
                .data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect(),
            Dtype::F16 => self
                .data
                .chunks_exact(2)
                .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect(),
            Dtype::BF16 => self
                .data
                .chunks_exact(2)
                .map(|b| half::bf16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect(),
            other => panic!("not a float tensor: {other:?}"),
        }
    }

    /// This tensor re-encoded in `dtype` (F32, F16 or BF16; round to nearest even).
    fn to_dtype(&self, dtype: Dtype) -> Self {
        if !matches!(self.dtype, Dtype::F32 | Dtype::F16 | Dtype::BF16) {
            return self.clone();
        }
        let values = self.values();
        let data = match dtype {
            Dtype::F32 => values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            Dtype::F16 => values
                .iter()
                .flat_map(|&v| half::f16::from_f32(v).to_le_bytes())
                .collect(),
            Dtype::BF16 => values
                .iter()
                .flat_map(|&v| half::bf16::from_f32(v).to_le_bytes())
                .collect(),
            other => panic!("cannot convert to {other:?}"),
        };
        Self {
            dtype,
            shape: self.shape.clone(),
            data,
        }
    }
}

/// A deterministic generator (SplitMix64), uniform in `[lo, hi)`.
struct Rng(u64);

impl Rng {
    fn for_name(name: &str) -> Self {
        // FNV-1a of the name: every tensor gets its own stream.
        Self(name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        }))
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        (lo + (hi - lo) * u) as f32
    }

    fn fill(name: &str, n: usize, lo: f64, hi: f64) -> Vec<f32> {
        let mut rng = Self::for_name(name);
        (0..n).map(|_| rng.uniform(lo, hi)).collect()
    }
}

/// An in-memory checkpoint: tensors by name plus optional metadata.
#[derive(Clone, Debug)]
struct Checkpoint {
    tensors: BTreeMap<String, Raw>,
    metadata: Option<HashMap<String, String>>,
}

impl Checkpoint {
    /// A valid F32 checkpoint for `N = n` position channels per axis, with metadata
    /// `dgornet.version = "1"` (and `dgornet.position_channels_per_axis` when `n != 4`).
    fn valid_n(n: usize) -> Self {
        let config = ModelConfig {
            position_channels_per_axis: n,
            ..ModelConfig::default()
        };
        let mut tensors = BTreeMap::new();
        for spec in opm_layers(&config).iter().chain(drm_layers().iter()) {
            let w = &spec.weight_key;
            tensors.insert(
                w.clone(),
                Raw::f32(
                    spec.weight_shape(),
                    &Rng::fill(w, spec.weight_len(), -0.1, 0.1),
                ),
            );
            let c = spec.cout;
            if spec.batch_norm {
                let p = &spec.prefix;
                for (field, lo, hi) in [
                    ("weight", 0.5, 1.5),
                    ("bias", -0.2, 0.2),
                    ("running_mean", -0.3, 0.3),
                    ("running_var", 0.2, 2.0),
                ] {
                    let key = format!("{p}.bn.{field}");
                    let values = Rng::fill(&key, c, lo, hi);
                    tensors.insert(key, Raw::f32(vec![c], &values));
                }
                tensors.insert(format!("{p}.bn.num_batches_tracked"), Raw::counter(1234));
            } else {
                let key = format!("{}.bias", spec.prefix);
                let values = Rng::fill(&key, c, -0.2, 0.2);
                tensors.insert(key, Raw::f32(vec![c], &values));
            }
        }
        let mut metadata = HashMap::from([("dgornet.version".to_string(), "1".to_string())]);
        if n != 4 {
            metadata.insert("dgornet.position_channels_per_axis".into(), n.to_string());
        }
        Self {
            tensors,
            metadata: Some(metadata),
        }
    }

    fn valid() -> Self {
        Self::valid_n(4)
    }

    fn with_meta(mut self, key: &str, value: &str) -> Self {
        self.metadata
            .get_or_insert_with(HashMap::new)
            .insert(key.into(), value.into());
        self
    }

    fn with_tensor(mut self, name: &str, raw: Raw) -> Self {
        self.tensors.insert(name.into(), raw);
        self
    }

    fn without_tensor(mut self, name: &str) -> Self {
        assert!(
            self.tensors.remove(name).is_some(),
            "no tensor {name} to remove"
        );
        self
    }

    /// Replaces element `index` of float tensor `name` by `value`.
    fn with_value(mut self, name: &str, index: usize, value: f32) -> Self {
        let raw = &self.tensors[name];
        let mut values = raw.values();
        values[index] = value;
        let shape = raw.shape.clone();
        self.tensors.insert(name.into(), Raw::f32(shape, &values));
        self
    }

    fn to_dtype(&self, dtype: Dtype) -> Self {
        Self {
            tensors: self
                .tensors
                .iter()
                .map(|(k, v)| (k.clone(), v.to_dtype(dtype)))
                .collect(),
            metadata: self.metadata.clone(),
        }
    }

    fn values(&self, name: &str) -> Vec<f32> {
        self.tensors[name].values()
    }

    fn bytes(&self) -> Vec<u8> {
        safetensors::serialize(self.tensors.iter(), self.metadata.clone())
            .expect("serialize checkpoint")
    }

    fn load(&self) -> dgor_gpu::Result<Weights> {
        Weights::from_bytes(&self.bytes())
    }
}

/// Loads, expecting an error; returns it with its message.
fn load_err(ckpt: &Checkpoint) -> (Error, String) {
    match ckpt.load() {
        Ok(_) => panic!("checkpoint loaded but an error was expected"),
        Err(e) => {
            let msg = e.to_string();
            eprintln!("error as expected: {msg}");
            (e, msg)
        }
    }
}

fn assert_names(msg: &str, what: &str) {
    assert!(msg.contains(what), "message {msg:?} does not name `{what}`");
}

fn all_layers(w: &Weights) -> impl Iterator<Item = &FoldedLayer> {
    w.opm().iter().chain(w.drm().iter())
}

// ---------------------------------------------------------------------------------------------
// BatchNorm folding, computed here from MODEL.md §6.3.

/// `(W', b')` of MODEL.md §6.3 in f64 from the checkpoint's stored values:
/// `a_o = γ_o / sqrt(var_o + 1e-5)`, `W'[o,…] = a_o·W[o,…]` (Conv2d `[cout, cin, k, k]`),
/// `W'[c,o,…] = a_o·Wt[c,o,…]` (ConvTranspose2d `[cin, cout, k, k]`), `b'_o = β_o − a_o·mean_o`.
/// Heads are passed through. Also returns `a`. The loops index explicitly, as the formula
/// does, so the layout is spelled out independently of the loader.
#[allow(clippy::needless_range_loop)]
fn fold_reference(ckpt: &Checkpoint, spec: &LayerSpec) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let w: Vec<f64> = ckpt
        .values(&spec.weight_key)
        .iter()
        .map(|&v| v as f64)
        .collect();
    let p = &spec.prefix;
    if !spec.batch_norm {
        let b = ckpt
            .values(&format!("{p}.bias"))
            .iter()
            .map(|&v| v as f64)
            .collect();
        return (w, b, vec![1.0; spec.cout]);
    }
    let bn = |f: &str| -> Vec<f64> {
        ckpt.values(&format!("{p}.bn.{f}"))
            .iter()
            .map(|&v| v as f64)
            .collect()
    };
    let (gamma, beta, mean, var) = (
        bn("weight"),
        bn("bias"),
        bn("running_mean"),
        bn("running_var"),
    );
    let a: Vec<f64> = (0..spec.cout)
        .map(|o| gamma[o] / (var[o] + 1e-5).sqrt())
        .collect();
    let bias = (0..spec.cout).map(|o| beta[o] - a[o] * mean[o]).collect();
    let mut folded = vec![0.0; w.len()];
    match spec.kind {
        LayerKind::Conv3x3 { .. } => {
            let (cout, cin) = (spec.cout, spec.cin);
            for o in 0..cout {
                for c in 0..cin {
                    for k in 0..9 {
                        let i = (o * cin + c) * 9 + k;
                        folded[i] = a[o] * w[i];
                    }
                }
            }
        }
        LayerKind::Deconv4x4 => {
            let (cin, cout) = (spec.cin, spec.cout);
            for c in 0..cin {
                for o in 0..cout {
                    for k in 0..16 {
                        let i = (c * cout + o) * 16 + k;
                        folded[i] = a[o] * w[i];
                    }
                }
            }
        }
    }
    (folded, bias, a)
}

/// Max relative error `|got − want| / max(|want|, floor)`.
fn max_rel(got: &[f32], want: &[f64], floor: f64) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        .map(|(&g, &w)| (g as f64 - w).abs() / w.abs().max(floor))
        .fold(0.0, f64::max)
}

/// Expected: every folded weight and bias equals the §6.3 formula evaluated in f64 from the
/// stored values, to f32 rounding (relative error ≤ 2^-23 ≈ 1.2e-7).
fn check_folding(ckpt: &Checkpoint, weights: &Weights, label: &str) {
    const TOL: f64 = 1.0 / (1u64 << 23) as f64;
    let mut worst: f64 = 0.0;
    for layer in all_layers(weights) {
        let (w, b, _) = fold_reference(ckpt, &layer.spec);
        let ew = max_rel(&layer.weight, &w, 1e-30);
        let eb = max_rel(&layer.bias, &b, 1e-30);
        assert!(
            ew <= TOL && eb <= TOL,
            "{label} {}: folded weight rel err {ew:.3e}, bias rel err {eb:.3e} > {TOL:.3e}",
            layer.spec.prefix
        );
        worst = worst.max(ew).max(eb);
    }
    eprintln!("{label}: BN folding max relative error {worst:.3e} (tolerance {TOL:.3e})");
}

// ---------------------------------------------------------------------------------------------
// Valid files.

#[test]
fn valid_f32_checkpoint_loads_without_warnings() {
    let ckpt = Checkpoint::valid().with_meta("format", "pt");
    // MODEL.md §6.1: 14 weights (12 conv/deconv + 2 heads), 2 head biases, 12 × 4 BatchNorm
    // vectors and 12 counters.
    assert_eq!(ckpt.tensors.len(), 76, "MODEL.md §6.1: 76 tensors");
    let w = ckpt.load().expect("valid checkpoint loads");
    assert!(
        w.warnings().is_empty(),
        "unexpected warnings {:?}",
        w.warnings()
    );
    assert_eq!(*w.config(), ModelConfig::default());
    assert_eq!(w.opm().len(), 7);
    assert_eq!(w.drm().len(), 7);
    assert_eq!(w.opm()[0].spec.cin, 13);
    assert!(!w.is_placeholder());
    assert_eq!(w.metadata().get("format").map(String::as_str), Some("pt"));
    for layer in all_layers(&w) {
        assert_eq!(
            layer.weight.len(),
            layer.spec.weight_len(),
            "{}",
            layer.spec.prefix
        );
        assert_eq!(layer.bias.len(), layer.spec.cout, "{}", layer.spec.prefix);
    }
    check_folding(&ckpt, &w, "F32");
}

#[test]
fn batchnorm_folding_matches_model_md_for_one_conv_and_one_deconv_layer() {
    // Expected: W'[o,c,ky,kx] = a_o·W[o,c,ky,kx] (conv) and W'[c,o,ky,kx] = a_o·Wt[c,o,ky,kx]
    // (deconv; output channel on axis 1), b'_o = β_o − a_o·mean_o, with
    // a_o = γ_o / sqrt(var_o + 1e-5); tolerance 2e-7 relative (f32 rounding of the result).
    let ckpt = Checkpoint::valid();
    let w = ckpt.load().unwrap();
    for (layer, name) in [(&w.opm()[1], "opm.blocks.1"), (&w.drm()[5], "drm.conv6")] {
        assert_eq!(layer.spec.prefix, name);
        let spec = &layer.spec;
        let p = &spec.prefix;
        let raw = ckpt.values(&spec.weight_key);
        let gamma = ckpt.values(&format!("{p}.bn.weight"));
        let beta = ckpt.values(&format!("{p}.bn.bias"));
        let mean = ckpt.values(&format!("{p}.bn.running_mean"));
        let var = ckpt.values(&format!("{p}.bn.running_var"));
        let mut worst: f64 = 0.0;
        let mut check = |got: f32, want: f64, what: &str| {
            let e = (got as f64 - want).abs() / want.abs().max(1e-30);
            assert!(
                e <= 2e-7,
                "{p} {what}: got {got}, want {want} (rel err {e:.3e})"
            );
            worst = worst.max(e);
        };
        for o in 0..spec.cout {
            let a = gamma[o] as f64 / (var[o] as f64 + 1e-5).sqrt();
            check(
                layer.bias[o],
                beta[o] as f64 - a * mean[o] as f64,
                &format!("bias[{o}]"),
            );
            match spec.kind {
                LayerKind::Conv3x3 { .. } => {
                    for c in 0..spec.cin {
                        for k in 0..9 {
                            let i = (o * spec.cin + c) * 9 + k;
                            check(
                                layer.weight[i],
                                a * raw[i] as f64,
                                &format!("W[{o},{c},{k}]"),
                            );
                        }
                    }
                }
                LayerKind::Deconv4x4 => {
                    for c in 0..spec.cin {
                        for k in 0..16 {
                            let i = (c * spec.cout + o) * 16 + k;
                            check(
                                layer.weight[i],
                                a * raw[i] as f64,
                                &format!("W[{c},{o},{k}]"),
                            );
                        }
                    }
                }
            }
        }
        eprintln!("{p}: folding max relative error {worst:.3e} (tolerance 2e-7)");
    }
    // Heads have no BatchNorm: weight and bias pass through unchanged.
    let head = &w.drm()[6];
    assert_eq!(head.weight, ckpt.values("drm.head.weight"));
    assert_eq!(head.bias, ckpt.values("drm.head.bias"));
}

/// F16 / BF16 checkpoints: expected (1) folded values equal to the §6.3 formula on the
/// rounded stored values to f32 rounding, and (2) within the dtype's rounding of the F32
/// checkpoint's folded values: |Δ| ≤ 3u·|W'| (weights; W' = a·W with a from γ and var, each
/// off by ≤ u relative, var entering through a square root) and ≤ 3u·(|β| + |a·mean|) for
/// biases, plus 1e-7 absolute for subnormals, with u = 2^-11 (F16) or 2^-8 (BF16).
fn check_reduced_precision(dtype: Dtype, u: f64) {
    let ckpt32 = Checkpoint::valid();
    let ckpt = ckpt32.to_dtype(dtype);
    assert!(ckpt
        .tensors
        .values()
        .all(|r| r.dtype == dtype || r.dtype == Dtype::I64));
    let w32 = ckpt32.load().unwrap();
    let w = ckpt
        .load()
        .unwrap_or_else(|e| panic!("{dtype:?} checkpoint: {e}"));
    assert!(w.warnings().is_empty(), "{:?}", w.warnings());
    check_folding(&ckpt, &w, &format!("{dtype:?}"));
    let (mut worst_w, mut worst_b) = (0.0f64, 0.0f64);
    for (l, l32) in all_layers(&w).zip(all_layers(&w32)) {
        let p = &l.spec.prefix;
        for (i, (&a, &b)) in l.weight.iter().zip(&l32.weight).enumerate() {
            let tol = 3.0 * u * (b as f64).abs() + 1e-7;
            let e = (a as f64 - b as f64).abs();
            assert!(
                e <= tol,
                "{dtype:?} {p} weight[{i}]: {a} vs F32 {b}, |Δ| {e:.3e} > {tol:.3e}"
            );
            worst_w = worst_w.max(e / tol);
        }
        let (_, _, scale) = fold_reference(&ckpt32, &l.spec);
        let (beta, mean) = if l.spec.batch_norm {
            (
                ckpt32.values(&format!("{p}.bn.bias")),
                ckpt32.values(&format!("{p}.bn.running_mean")),
            )
        } else {
            (ckpt32.values(&format!("{p}.bias")), vec![0.0; l.spec.cout])
        };
        for o in 0..l.spec.cout {
            let tol = 3.0 * u * (beta[o].abs() as f64 + (scale[o] * mean[o] as f64).abs()) + 1e-7;
            let e = (l.bias[o] as f64 - l32.bias[o] as f64).abs();
            assert!(e <= tol, "{dtype:?} {p} bias[{o}]: |Δ| {e:.3e} > {tol:.3e}");
            worst_b = worst_b.max(e / tol);
        }
    }
    eprintln!(
        "{dtype:?} vs F32: worst weight error {:.2} of tolerance, worst bias error {:.2} of tolerance",
        worst_w, worst_b
    );
}

#[test]
fn f16_checkpoint_loads_and_folds_like_f32_within_rounding() {
    check_reduced_precision(Dtype::F16, 1.0 / 2048.0);
}

#[test]
fn bf16_checkpoint_loads_and_folds_like_f32_within_rounding() {
    check_reduced_precision(Dtype::BF16, 1.0 / 256.0);
}

#[test]
fn custom_normalisation_metadata_is_read() {
    let w = Checkpoint::valid()
        .with_meta("dgornet.image_mean", "[0.5, 0.25, 0]")
        .with_meta("dgornet.image_std", "[0.1, 0.2, 0.3]")
        .with_meta("dgornet.placeholder", "true")
        .with_meta("dgornet.description", "test")
        .load()
        .unwrap();
    assert_eq!(w.config().image_mean, [0.5, 0.25, 0.0]);
    assert_eq!(w.config().image_std, [0.1, 0.2, 0.3]);
    assert!(w.is_placeholder());
    assert!(w.warnings().is_empty(), "{:?}", w.warnings());
}

#[test]
fn version_2_reads_the_depth_alignment() {
    let w = Checkpoint::valid()
        .with_meta("dgornet.version", "2")
        .with_meta("dgornet.depth_alignment", "robust-affine")
        .load()
        .unwrap();
    assert_eq!(w.config().depth_alignment, DepthAlignment::RobustAffine);
    assert!(w.warnings().is_empty(), "{:?}", w.warnings());
    for version in ["1", "2"] {
        let w = Checkpoint::valid()
            .with_meta("dgornet.version", version)
            .with_meta("dgornet.depth_alignment", "none")
            .load()
            .unwrap();
        assert_eq!(w.config().depth_alignment, DepthAlignment::None);
    }
    let w = Checkpoint::valid().load().unwrap();
    assert_eq!(
        w.config().depth_alignment,
        DepthAlignment::None,
        "absent = none"
    );
}

#[test]
fn a_bad_depth_alignment_or_one_a_version_1_file_claims_is_a_metadata_error() {
    assert_metadata_error(
        &Checkpoint::valid()
            .with_meta("dgornet.version", "2")
            .with_meta("dgornet.depth_alignment", "affine"),
        "dgornet.depth_alignment",
    );
    assert_metadata_error(
        &Checkpoint::valid().with_meta("dgornet.depth_alignment", "robust-affine"),
        "dgornet.depth_alignment",
    );
}

#[test]
fn version_3_reads_the_fill_alignment() {
    let w = Checkpoint::valid()
        .with_meta("dgornet.version", "3")
        .with_meta("dgornet.depth_alignment", "robust-affine")
        .with_meta("dgornet.fill_alignment", "trusted-dense")
        .load()
        .unwrap();
    assert_eq!(w.config().fill_alignment, FillAlignment::TrustedDense);
    assert_eq!(w.config().depth_alignment, DepthAlignment::RobustAffine);
    assert!(w.warnings().is_empty(), "{:?}", w.warnings());
    for version in ["1", "2", "3"] {
        let w = Checkpoint::valid()
            .with_meta("dgornet.version", version)
            .with_meta("dgornet.fill_alignment", "none")
            .load()
            .unwrap();
        assert_eq!(w.config().fill_alignment, FillAlignment::None, "{version}");
    }
    let w = Checkpoint::valid().load().unwrap();
    assert_eq!(
        w.config().fill_alignment,
        FillAlignment::None,
        "absent = none"
    );
}

#[test]
fn a_bad_fill_alignment_or_one_an_older_file_claims_is_a_metadata_error() {
    assert_metadata_error(
        &Checkpoint::valid()
            .with_meta("dgornet.version", "3")
            .with_meta("dgornet.fill_alignment", "trusted"),
        "dgornet.fill_alignment",
    );
    for version in ["1", "2"] {
        assert_metadata_error(
            &Checkpoint::valid()
                .with_meta("dgornet.version", version)
                .with_meta("dgornet.fill_alignment", "trusted-dense"),
            "dgornet.fill_alignment",
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Tensor errors.

#[test]
fn missing_tensor_is_named() {
    for name in [
        "opm.blocks.0.conv.weight",
        "drm.conv3.bn.running_mean",
        "drm.head.bias",
    ] {
        let (err, msg) = load_err(&Checkpoint::valid().without_tensor(name));
        assert!(
            matches!(&err, Error::MissingTensor { name: n } if n == name),
            "{err:?}"
        );
        assert_names(&msg, name);
    }
}

#[test]
fn wrong_shape_is_named_with_expected_and_got() {
    let name = "opm.blocks.2.conv.weight";
    let values = vec![0.01f32; 128 * 128 * 3];
    let (err, msg) =
        load_err(&Checkpoint::valid().with_tensor(name, Raw::f32(vec![128, 128, 3, 1], &values)));
    match &err {
        Error::ShapeMismatch {
            name: n,
            expected,
            got,
        } => {
            assert_eq!(n, name);
            assert_eq!(expected, &[128, 128, 3, 3]);
            assert_eq!(got, &[128, 128, 3, 1]);
        }
        other => panic!("expected ShapeMismatch, got {other:?}"),
    }
    assert_names(&msg, name);
    assert_names(&msg, "[128, 128, 3, 3]");
    assert_names(&msg, "[128, 128, 3, 1]");

    // A ConvTranspose2d weight stored in the Conv2d layout ([cout, cin] swapped) is wrong too.
    let name = "drm.conv6.deconv.weight";
    let values = vec![0.01f32; 6 * 12 * 16];
    let (err, msg) =
        load_err(&Checkpoint::valid().with_tensor(name, Raw::f32(vec![6, 12, 4, 4], &values)));
    assert!(
        matches!(&err, Error::ShapeMismatch { name: n, expected, got }
            if n == name && expected == &[12, 6, 4, 4] && got == &[6, 12, 4, 4]),
        "{err:?}"
    );
    assert_names(&msg, name);

    // A BatchNorm vector of the wrong length.
    let name = "opm.blocks.5.bn.weight";
    let (err, msg) =
        load_err(&Checkpoint::valid().with_tensor(name, Raw::f32(vec![17], &[1.0; 17])));
    assert!(
        matches!(&err, Error::ShapeMismatch { name: n, .. } if n == name),
        "{err:?}"
    );
    assert_names(&msg, name);
}

#[test]
fn unsupported_dtype_is_named() {
    let name = "opm.blocks.3.conv.weight";
    let shape = vec![64, 128, 3, 3];
    let values = vec![0.01f64; shape.iter().product()];
    let (err, msg) = load_err(&Checkpoint::valid().with_tensor(name, Raw::f64(shape, &values)));
    assert!(
        matches!(&err, Error::UnsupportedDtype { name: n, dtype } if n == name && dtype == "F64"),
        "{err:?}"
    );
    assert_names(&msg, name);
    assert_names(&msg, "F64");

    let name = "opm.head.bias";
    let (err, msg) = load_err(&Checkpoint::valid().with_tensor(name, Raw::i32(vec![1], &[0])));
    assert!(
        matches!(&err, Error::UnsupportedDtype { name: n, dtype } if n == name && dtype == "I32"),
        "{err:?}"
    );
    assert_names(&msg, name);
}

#[test]
fn non_finite_values_are_named() {
    for (name, index, value) in [
        ("drm.conv5.deconv.weight", 17, f32::NAN),
        ("opm.blocks.1.bn.running_mean", 3, f32::INFINITY),
        ("drm.head.bias", 1, f32::NEG_INFINITY),
    ] {
        let (err, msg) = load_err(&Checkpoint::valid().with_value(name, index, value));
        assert!(
            matches!(&err, Error::InvalidTensor { name: n, .. } if n == name),
            "{err:?}"
        );
        assert_names(&msg, name);
        assert_names(&msg, &format!("element {index}"));
    }
}

#[test]
fn negative_running_var_is_named() {
    let name = "opm.blocks.4.bn.running_var";
    let (err, msg) = load_err(&Checkpoint::valid().with_value(name, 5, -0.5));
    assert!(
        matches!(&err, Error::InvalidTensor { name: n, .. } if n == name),
        "{err:?}"
    );
    assert_names(&msg, name);
    assert_names(&msg, "channel 5");
}

// ---------------------------------------------------------------------------------------------
// Metadata.

fn assert_metadata_error(ckpt: &Checkpoint, key: &str) {
    let (err, msg) = load_err(ckpt);
    assert!(
        matches!(&err, Error::Metadata { key: k, .. } if k == key),
        "{err:?}"
    );
    assert_names(&msg, key);
}

#[test]
fn unsupported_version_is_a_metadata_error() {
    assert_metadata_error(
        &Checkpoint::valid().with_meta("dgornet.version", "4"),
        "dgornet.version",
    );
    assert_metadata_error(
        &Checkpoint::valid().with_meta("dgornet.version", ""),
        "dgornet.version",
    );
}

#[test]
fn malformed_image_mean_and_std_are_metadata_errors() {
    for bad in [
        "[0.5, 0.3]",
        "not json",
        "[0.5, 0.3, 0.4, 0.1]",
        "{\"r\": 1}",
        "[\"a\", 1, 2]",
        "",
    ] {
        assert_metadata_error(
            &Checkpoint::valid().with_meta("dgornet.image_mean", bad),
            "dgornet.image_mean",
        );
    }
    for bad in ["[0.2, 0.0, 0.2]", "[0.2, -0.1, 0.2]", "[0.2]"] {
        assert_metadata_error(
            &Checkpoint::valid().with_meta("dgornet.image_std", bad),
            "dgornet.image_std",
        );
    }
}

#[test]
fn bad_position_channels_are_metadata_errors() {
    for bad in ["3", "-2", "66", "four", "4.5", ""] {
        assert_metadata_error(
            &Checkpoint::valid().with_meta("dgornet.position_channels_per_axis", bad),
            "dgornet.position_channels_per_axis",
        );
    }
}

#[test]
fn bad_placeholder_flag_is_a_metadata_error() {
    assert_metadata_error(
        &Checkpoint::valid().with_meta("dgornet.placeholder", "yes"),
        "dgornet.placeholder",
    );
}

#[test]
fn zero_position_channels_gives_a_five_channel_first_layer() {
    // Expected: N = 0 disables the position map, so opm.blocks.0 takes 3 + 0 + 2 = 5 channels.
    let ckpt = Checkpoint::valid_n(0);
    assert_eq!(
        ckpt.metadata.as_ref().unwrap()["dgornet.position_channels_per_axis"],
        "0"
    );
    let w = ckpt.load().expect("N = 0 checkpoint loads");
    assert!(w.warnings().is_empty(), "{:?}", w.warnings());
    assert_eq!(w.config().position_channels_per_axis, 0);
    assert_eq!(w.opm()[0].spec.cin, 5);
    assert_eq!(w.opm()[0].weight.len(), 64 * 5 * 9);
    check_folding(&ckpt, &w, "N=0");

    // The same metadata on a checkpoint whose first layer has 13 input channels.
    let name = "opm.blocks.0.conv.weight";
    let (err, msg) =
        load_err(&Checkpoint::valid().with_meta("dgornet.position_channels_per_axis", "0"));
    assert!(
        matches!(&err, Error::ShapeMismatch { name: n, expected, got }
            if n == name && expected == &[64, 5, 3, 3] && got == &[64, 13, 3, 3]),
        "{err:?}"
    );
    assert_names(&msg, name);

    // Other even N work the same way: N = 8 → 3 + 16 + 2 = 21.
    let w = Checkpoint::valid_n(8).load().unwrap();
    assert_eq!(w.opm()[0].spec.cin, 21);
}

// ---------------------------------------------------------------------------------------------
// Warnings.

#[test]
fn unknown_tensor_loads_with_a_warning_naming_it() {
    let name = "opm.extra.weight";
    let w = Checkpoint::valid()
        .with_tensor(name, Raw::f32(vec![2], &[1.0, 2.0]))
        .load()
        .expect("an unknown tensor is only a warning");
    eprintln!("warnings: {:?}", w.warnings());
    assert_eq!(w.warnings().len(), 1, "{:?}", w.warnings());
    assert_names(&w.warnings()[0], name);
}

#[test]
fn unknown_dgornet_key_warns_and_other_keys_are_ignored() {
    let w = Checkpoint::valid()
        .with_meta("dgornet.foo", "bar")
        .with_meta("format", "pt")
        .with_meta("somebody.else", "x")
        .load()
        .expect("an unknown key is only a warning");
    eprintln!("warnings: {:?}", w.warnings());
    assert_eq!(w.warnings().len(), 1, "{:?}", w.warnings());
    assert_names(&w.warnings()[0], "dgornet.foo");
}

#[test]
fn missing_metadata_loads_with_a_version_warning() {
    let mut ckpt = Checkpoint::valid();
    ckpt.metadata = None;
    let w = ckpt.load().expect("no metadata → defaults");
    eprintln!("warnings: {:?}", w.warnings());
    assert_eq!(*w.config(), ModelConfig::default());
    assert!(w.metadata().is_empty());
    assert_eq!(w.warnings().len(), 1, "{:?}", w.warnings());
    assert_names(&w.warnings()[0], "dgornet.version");

    // Metadata present but without the version key: same warning.
    let mut ckpt = Checkpoint::valid();
    ckpt.metadata = Some(HashMap::from([("format".into(), "pt".into())]));
    let w = ckpt.load().unwrap();
    assert_eq!(w.warnings().len(), 1, "{:?}", w.warnings());
    assert_names(&w.warnings()[0], "dgornet.version");
}

// ---------------------------------------------------------------------------------------------
// Not a checkpoint at all.

#[test]
fn garbage_and_truncated_files_are_checkpoint_errors() {
    let valid = Checkpoint::valid().bytes();
    let header_len = u64::from_le_bytes(valid[..8].try_into().unwrap()) as usize;
    let mut cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty", vec![]),
        ("3 bytes", b"abc".to_vec()),
        (
            "text",
            b"this is not a safetensors file at all, just some text".to_vec(),
        ),
        ("huge header length", {
            let mut b = u64::MAX.to_le_bytes().to_vec();
            b.extend_from_slice(b"{}");
            b
        }),
        ("header cut", valid[..8 + header_len / 2].to_vec()),
        ("data cut", valid[..valid.len() / 2].to_vec()),
        ("last byte cut", valid[..valid.len() - 1].to_vec()),
    ];
    let mut bad_json = valid.clone();
    bad_json[8] = b'[';
    cases.push(("header not a JSON object", bad_json));
    for (what, bytes) in cases {
        match Weights::from_bytes(&bytes) {
            Err(Error::Checkpoint(msg)) => eprintln!("{what}: Checkpoint({msg})"),
            Err(other) => panic!("{what}: expected Error::Checkpoint, got {other:?}"),
            Ok(_) => panic!("{what}: loaded"),
        }
    }
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let path = std::env::temp_dir().join("dgor-gpu-no-such-dir/no-such-checkpoint.safetensors");
    match Weights::from_file(&path) {
        Err(err @ Error::Io { .. }) => {
            let msg = err.to_string();
            eprintln!("error as expected: {msg}");
            let Error::Io { path: p, .. } = &err else {
                unreachable!()
            };
            assert_eq!(p, &path);
            assert_names(&msg, &path.display().to_string());
        }
        Err(other) => panic!("expected Error::Io, got {other:?}"),
        Ok(_) => panic!("loaded a file that does not exist"),
    }
}

#[test]
fn from_file_reads_a_valid_checkpoint() {
    let dir = std::env::temp_dir().join(format!("dgor-gpu-loader-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("valid.safetensors");
    let ckpt = Checkpoint::valid();
    std::fs::write(&path, ckpt.bytes()).unwrap();
    let w = Weights::from_file(&path).expect("valid file loads");
    std::fs::remove_dir_all(&dir).unwrap();
    check_folding(&ckpt, &w, "from_file");
}
