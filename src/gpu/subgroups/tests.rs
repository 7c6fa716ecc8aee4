//! The subgroup verdict for every branch (feature, reported size, measured size, broadcasts),
//! the probe's readback decoding, and the probe shader's validation.

use super::*;

fn wide(size: u32) -> Subgroups {
    Subgroups {
        feature: true,
        reported_min: size,
        reported_max: size,
        measured: Some(Measured {
            size,
            broadcasts_ok: true,
        }),
    }
}

#[test]
fn sizes_of_at_least_8_lanes_run_the_subgroup_kernels() {
    for size in [8, 16, 32, 64, 128] {
        assert_eq!(wide(size).broadcast_kernels(), Ok(()), "{size} lanes");
    }
    // Intel: the driver picks 8, 16 or 32 per pipeline, all within the reported range.
    let intel = Subgroups {
        reported_min: 8,
        reported_max: 32,
        ..wide(16)
    };
    assert_eq!(intel.broadcast_kernels(), Ok(()));
}

#[test]
fn every_reason_to_fall_back_is_reported() {
    let no_feature = Subgroups {
        feature: false,
        measured: None,
        ..wide(32)
    };
    assert_eq!(no_feature.broadcast_kernels(), Err(Unsupported::NoFeature));
    // lavapipe at 128 bits: 4 lanes, the probe does not run.
    let narrow = Subgroups {
        measured: None,
        ..wide(4)
    };
    assert_eq!(
        narrow.broadcast_kernels(),
        Err(Unsupported::ReportedTooNarrow(4))
    );
    // A driver reporting 4–64 (some may pick 4 for one pipeline): refused on the report alone.
    let ranged = Subgroups {
        reported_min: 4,
        reported_max: 64,
        ..wide(32)
    };
    assert_eq!(
        ranged.broadcast_kernels(),
        Err(Unsupported::ReportedTooNarrow(4))
    );
    // The report says 8, the shaders run at 4 (code from a cache compiled at another width).
    let stale = Subgroups {
        measured: Some(Measured {
            size: 4,
            broadcasts_ok: true,
        }),
        ..wide(8)
    };
    assert_eq!(stale.broadcast_kernels(), Err(Unsupported::MeasuredSize(4)));
    // Wider than reported is as suspect as narrower.
    let outside = Subgroups {
        measured: Some(Measured {
            size: 16,
            broadcasts_ok: true,
        }),
        ..wide(8)
    };
    assert_eq!(
        outside.broadcast_kernels(),
        Err(Unsupported::MeasuredSize(16))
    );
    let wrong = Subgroups {
        measured: Some(Measured {
            size: 32,
            broadcasts_ok: false,
        }),
        ..wide(32)
    };
    assert_eq!(wrong.broadcast_kernels(), Err(Unsupported::BroadcastsWrong));
    let unmeasured = Subgroups {
        measured: None,
        ..wide(8)
    };
    assert_eq!(
        unmeasured.broadcast_kernels(),
        Err(Unsupported::MeasuredSize(0))
    );
}

#[test]
fn limiting_the_lanes_forces_the_fallback() {
    assert_eq!(wide(8).limited_to(8).broadcast_kernels(), Ok(()));
    assert_eq!(wide(32).limited_to(16), wide(16));
    assert_eq!(
        wide(8).limited_to(4).broadcast_kernels(),
        Err(Unsupported::ReportedTooNarrow(4))
    );
}

#[test]
fn the_probe_readback_decodes() {
    let lanes_and_flags = |size: u32, ok: u32| -> Vec<u32> {
        (0..64)
            .map(|i| i % size)
            .chain(std::iter::repeat_n(ok, 64))
            .collect()
    };
    for size in [4, 8, 16, 32, 64] {
        assert_eq!(
            from_words(&lanes_and_flags(size, 1)),
            Measured {
                size,
                broadcasts_ok: true
            }
        );
    }
    assert!(!from_words(&lanes_and_flags(8, 0)).broadcasts_ok);
    assert_eq!(from_words(&[]).size, 0);
}

#[test]
fn the_probe_shader_validates() {
    let module = naga::front::wgsl::parse_str(PROBE_SOURCE).expect("subgroup_probe.wgsl parses");
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("subgroup_probe.wgsl validates");
    assert!(module
        .entry_points
        .iter()
        .any(|e| e.name == "subgroup_probe" && e.workgroup_size == [PROBE_INVOCATIONS, 1, 1]));
}

#[test]
fn the_convolution_choice_follows_the_verdict() {
    use crate::gpu::plan::ConvAlgorithm::{self, Auto, Direct, Tiled, Winograd};
    use crate::Error;
    let usable = wide(32).broadcast_kernels();
    let narrow = wide(4).broadcast_kernels();
    // (asked, subgroups usable) → ran, or refused
    let table: [(ConvAlgorithm, bool, Option<ConvAlgorithm>); 8] = [
        (Auto, true, Some(Winograd)),
        (Auto, false, Some(Direct)),
        (Direct, true, Some(Direct)),
        (Direct, false, Some(Direct)),
        (Tiled, true, Some(Tiled)),
        (Tiled, false, None),
        (Winograd, true, Some(Winograd)),
        (Winograd, false, None),
    ];
    for (asked, ok, expected) in table {
        let verdict = if ok { usable } else { narrow };
        match (asked.resolve(verdict), expected) {
            (Ok(ran), Some(e)) => assert_eq!(ran, e, "{asked:?} usable={ok}"),
            (Err(Error::DeviceLimit(m)), None) => {
                assert!(m.contains("4 lanes"), "{asked:?}: the reason is named: {m}")
            }
            (other, e) => panic!("{asked:?} usable={ok}: {other:?}, expected {e:?}"),
        }
    }
}
