//! The checkpoint built into the binary, used when no `--weights` file is given.
//!
//! These are the weights trained on synthetic stereo-laparoscopy data
//! (`weights/dgornet-synthetic.safetensors`; provenance in weights/README.md, results in
//! docs/RESULTS.md). Shipping other weights means changing the one constant below; if they are
//! placeholders (`dgornet.placeholder = "true"`) the CLI says so whenever they are used.

use crate::{Result, Weights};

/// The embedded checkpoint's bytes (safetensors, docs/MODEL.md §6).
pub const DEFAULT_WEIGHTS: &[u8] = include_bytes!("../weights/dgornet-synthetic.safetensors");

/// Validates and folds the embedded checkpoint.
pub fn default_weights() -> Result<Weights> {
    Weights::from_bytes(DEFAULT_WEIGHTS)
}

#[cfg(test)]
mod tests {
    #[test]
    fn embedded_weights_load_cleanly() {
        let weights = super::default_weights().expect("embedded weights validate");
        assert!(weights.warnings().is_empty(), "{:?}", weights.warnings());
    }
}
