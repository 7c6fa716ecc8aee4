//! The kernel choice at the device's own subgroup size, and the fallback forced on it: where the
//! subgroups are narrower than the 8 lanes the subgroup kernels broadcast from (or absent), the
//! plan runs the direct kernels, an explicit Tiled or Winograd request is a clear
//! `DeviceLimit`, and the results still match the golden fixtures.
//!
//! scripts/test.sh runs this file at every subgroup size lavapipe gives: 4, 8 and 16 lanes
//! (`LP_NATIVE_VECTOR_WIDTH` 128, 256 and 512). Tolerances as the golden tests: ≤ 1e-3 px on
//! refined disparity and refined inverse depth, ≤ 1e-4 on occlusion.

mod common;

use common::{case_paths, check_golden_outputs, gpu, report, Case};
use dgor_gpu::low_level::{Subgroups, Unsupported, BROADCAST_LANES};
use dgor_gpu::{ConvAlgorithm, Error, Refiner, RefinerOptions, Weights};

fn options(conv_algorithm: ConvAlgorithm) -> RefinerOptions {
    RefinerOptions {
        conv_algorithm,
        ..Default::default()
    }
}

/// The golden fixtures through `refiner`, asserting the plan ran `expected`.
fn matches_golden(refiner: &mut Refiner, expected: ConvAlgorithm, what: &str) {
    let mut failures = Vec::new();
    for path in case_paths(3) {
        let case = Case::load(&path);
        let out = refiner.refine(&case.frame()).expect("refine");
        assert_eq!(refiner.plan().unwrap().conv_algorithm, expected, "{what}");
        report(&check_golden_outputs(&case, &out, what, &mut failures));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Tiled and Winograd must be refused with the reason, never run.
fn subgroup_variants_are_refused(
    ctx: &dgor_gpu::GpuContext,
    weights: &Weights,
    subgroups: Subgroups,
    why: Unsupported,
) {
    for conv in [ConvAlgorithm::Tiled, ConvAlgorithm::Winograd] {
        let mut r =
            Refiner::with_subgroups(&ctx.device, &ctx.queue, weights, options(conv), subgroups)
                .expect("refiner");
        let case = Case::load(&case_paths(1)[0]);
        match r.refine(&case.frame()) {
            Err(Error::DeviceLimit(message)) => {
                assert!(
                    message.contains(&why.to_string()),
                    "{conv:?}: the error names the reason: {message}"
                );
            }
            Err(other) => panic!("{conv:?} on {subgroups:?}: expected DeviceLimit, got {other}"),
            Ok(_) => panic!("{conv:?} ran on {subgroups:?}: expected DeviceLimit"),
        }
    }
}

#[test]
fn the_plan_follows_the_devices_subgroup_size() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::from_file(common::weights_path()).expect("fixture weights load");
    let mut refiner = Refiner::new(
        &ctx.device,
        &ctx.queue,
        &weights,
        options(ConvAlgorithm::Auto),
    )
    .expect("refiner");
    let subgroups = refiner.subgroups();
    report(&format!("subgroups of this device: {subgroups:?}"));
    match subgroups.broadcast_kernels() {
        Ok(()) => {
            let measured = subgroups.measured.expect("measured where usable");
            assert!(measured.size >= BROADCAST_LANES);
            matches_golden(
                &mut refiner,
                ConvAlgorithm::Winograd,
                &format!("Auto at {} lanes", measured.size),
            );
        }
        Err(why) => {
            report(&format!("subgroup kernels off: {why}"));
            matches_golden(
                &mut refiner,
                ConvAlgorithm::Direct,
                &format!("Auto at {} lanes", subgroups.reported_min),
            );
            subgroup_variants_are_refused(ctx, &weights, subgroups, why);
        }
    }
    // lavapipe's width decides its lanes: 128 bits → 4, 256 → 8, 512 → 16.
    if let Ok(width) = std::env::var("LP_NATIVE_VECTOR_WIDTH") {
        if ctx.info.device_type == wgpu::DeviceType::Cpu {
            let lanes: u32 = width.trim().parse::<u32>().expect("LP_NATIVE_VECTOR_WIDTH") / 32;
            assert_eq!(subgroups.reported_min, lanes, "lavapipe at {width} bits");
            assert_eq!(
                subgroups.broadcast_kernels().is_ok(),
                lanes >= BROADCAST_LANES,
                "subgroup kernels at {lanes} lanes"
            );
        }
    }
}

#[test]
fn narrow_subgroups_forced_on_this_device_fall_back_to_direct() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::from_file(common::weights_path()).expect("fixture weights load");
    let probed = Subgroups::probe(&ctx.device, &ctx.queue);
    let forced = [
        (
            "4 lanes",
            probed.limited_to(4),
            Unsupported::ReportedTooNarrow(probed.reported_min.min(4)),
        ),
        (
            "no subgroup feature",
            Subgroups {
                feature: false,
                measured: None,
                ..probed
            },
            Unsupported::NoFeature,
        ),
    ];
    for (what, subgroups, why) in forced {
        assert_eq!(subgroups.broadcast_kernels(), Err(why), "{what}");
        let mut r = Refiner::with_subgroups(
            &ctx.device,
            &ctx.queue,
            &weights,
            options(ConvAlgorithm::Auto),
            subgroups,
        )
        .expect("refiner");
        matches_golden(&mut r, ConvAlgorithm::Direct, &format!("forced {what}"));
        subgroup_variants_are_refused(ctx, &weights, subgroups, why);
    }
}

/// A second device on the test adapter, created without `Features::SUBGROUP`: the real "no
/// feature" branch, and facts claiming subgroups it lacks.
#[test]
fn a_device_without_subgroups_runs_direct_and_refuses_claims() {
    let Some(ctx) = gpu() else { return };
    let adapters = dgor_gpu::gpu::list_adapters();
    let adapter = adapters
        .iter()
        .find(|a| a.get_info().name == ctx.info.name)
        .expect("the test adapter is listed");
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("dgor.test.device_without_subgroups"),
        required_features: wgpu::Features::empty(),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .expect("a device without optional features");
    let weights = Weights::from_file(common::weights_path()).expect("fixture weights load");
    let mut r =
        Refiner::new(&device, &queue, &weights, options(ConvAlgorithm::Auto)).expect("refiner");
    assert_eq!(
        r.subgroups().broadcast_kernels(),
        Err(Unsupported::NoFeature)
    );
    matches_golden(&mut r, ConvAlgorithm::Direct, "a device without SUBGROUP");
    let claimed = Subgroups {
        feature: true,
        reported_min: 32,
        reported_max: 32,
        measured: None,
    };
    let result = Refiner::with_subgroups(
        &device,
        &queue,
        &weights,
        RefinerOptions::default(),
        claimed,
    );
    assert!(
        matches!(result, Err(Error::InvalidInput(_))),
        "claiming subgroups the device lacks is refused"
    );
}
