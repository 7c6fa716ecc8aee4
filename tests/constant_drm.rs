//! A DRM whose head has only zero weights outputs its bias at every pixel, whatever the layers
//! before it compute. The engine then skips the DRM and writes K and B once per frame size;
//! this checks that doing so changes no bit of any output, against the same weights with the
//! DRM run (`RefinerOptions::run_constant_drm`), for every kernel variant, whole and banded, at
//! full and half resolution, and that the shipped weights take the skip.

mod common;

use common::random_frame::RandomFrame;
use common::{gpu, report};
use dgor_gpu::default_weights::DEFAULT_WEIGHTS;
use dgor_gpu::low_level::supports_tiled;
use dgor_gpu::{
    BandOptions, ConvAlgorithm, DepthKind, Refined, Refiner, RefinerOptions, Resolution, Weights,
};
use safetensors::SafeTensors;

/// The fixture weights (a DRM with random layers) with the head's weights zeroed and its bias
/// set to `bias`.
fn with_constant_head(bias: [f32; 2]) -> Weights {
    let path = common::weights_path();
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (_, header) = SafeTensors::read_metadata(&bytes).expect("fixture header");
    let tensors = SafeTensors::deserialize(&bytes).expect("fixture tensors");
    let mut owned: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = tensors
        .tensors()
        .into_iter()
        .map(|(name, view)| {
            let data = view.data().to_vec();
            (name, view.dtype(), view.shape().to_vec(), data)
        })
        .collect();
    for (name, dtype, _, data) in &mut owned {
        let head = name == "drm.head.weight" || name == "drm.head.bias";
        if head {
            assert_eq!(*dtype, safetensors::Dtype::F32, "{name}");
        }
        match name.as_str() {
            "drm.head.weight" => data.iter_mut().for_each(|b| *b = 0),
            "drm.head.bias" => *data = bytemuck::cast_slice(&bias).to_vec(),
            _ => {}
        }
    }
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = owned
        .iter()
        .map(|(name, dtype, shape, data)| {
            let view = safetensors::tensor::TensorView::new(*dtype, shape.clone(), data)
                .expect("tensor view");
            (name.clone(), view)
        })
        .collect();
    let bytes = safetensors::serialize(views, header.metadata().clone()).expect("serialize");
    Weights::from_bytes(&bytes).expect("weights with a constant DRM head load")
}

fn bits(r: &Refined) -> Vec<u32> {
    [&r.refined_disparity, &r.occlusion, &r.refined_inverse_depth]
        .iter()
        .flat_map(|m| m.iter().map(|v| v.to_bits()))
        .collect()
}

#[test]
fn a_constant_drm_head_skips_the_drm_with_the_same_bits() {
    let Some(ctx) = gpu() else { return };
    let shipped = Weights::from_bytes(DEFAULT_WEIGHTS).expect("default weights");
    assert_eq!(
        shipped.constant_drm_head(),
        Some([1.0, 0.0]),
        "the shipped DRM is the identity"
    );
    let engineered = with_constant_head([0.75, -0.5]);
    assert_eq!(engineered.constant_drm_head(), Some([0.75, -0.5]));
    let random = Weights::from_file(common::weights_path()).expect("fixture weights");
    assert_eq!(random.constant_drm_head(), None);

    let mut convs = vec![ConvAlgorithm::Direct];
    if supports_tiled(&ctx.device, &ctx.queue) {
        convs.extend([ConvAlgorithm::Tiled, ConvAlgorithm::Winograd]);
    }
    let data = RandomFrame::new(37, 29, 77);
    let frame = data.frame(DepthKind::Depth);
    for (name, weights) in [
        ("shipped", &shipped),
        ("engineered (0.75, -0.5)", &engineered),
    ] {
        for &conv in &convs {
            for (resolution, banded) in [
                (Resolution::Full, false),
                (Resolution::Full, true),
                (Resolution::Half, false),
            ] {
                let options = |run_constant_drm| RefinerOptions {
                    conv_algorithm: conv,
                    resolution,
                    run_constant_drm,
                    bands: BandOptions {
                        max_band_rows: banded.then_some(2),
                        max_window_bytes: banded.then_some(16 * 32 * 40),
                        ..Default::default()
                    },
                    ..Default::default()
                };
                let mut skip = Refiner::new(&ctx.device, &ctx.queue, weights, options(false))
                    .expect("refiner");
                let mut run =
                    Refiner::new(&ctx.device, &ctx.queue, weights, options(true)).expect("refiner");
                let (a, b) = (skip.refine(&frame).unwrap(), run.refine(&frame).unwrap());
                let (ps, pr) = (skip.plan().unwrap(), run.plan().unwrap());
                assert!(!ps.runs_drm && pr.runs_drm, "{name} {conv:?}");
                assert!(ps.dispatches < pr.dispatches && ps.macs < pr.macs);
                let (a, b) = (bits(&a), bits(&b));
                let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
                report(&format!(
                    "{name} {conv:?} {resolution:?} banded {banded}: DRM skipped, {} dispatches \
                     against {}; {differing} of {} values differ",
                    ps.dispatches,
                    pr.dispatches,
                    a.len()
                ));
                assert_eq!(
                    differing, 0,
                    "{name} {conv:?} {resolution:?} banded {banded}"
                );
            }
        }
    }
    // A head that is not constant runs the DRM whatever the option says.
    let mut r = Refiner::new(&ctx.device, &ctx.queue, &random, RefinerOptions::default()).unwrap();
    r.refine(&frame).unwrap();
    assert!(r.plan().unwrap().runs_drm);
}
