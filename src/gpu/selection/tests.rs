//! The kernel-selection table (layer × algorithm → kernels), checked against ARCHITECTURE.md,
//! and the rules every choice keeps.

use super::*;
use crate::model::{drm_layers, opm_layers, ModelConfig};

const ALGORITHMS: [ConvAlgorithm; 4] = [
    ConvAlgorithm::Direct,
    ConvAlgorithm::Tiled,
    ConvAlgorithm::Winograd,
    ConvAlgorithm::Cooperative,
];

/// f32 capabilities, but f16 at tile edge 16 for `Cooperative` (which only f16 plans run).
fn caps(algorithm: ConvAlgorithm, per_axis: usize) -> Capabilities {
    let cooperative = algorithm == ConvAlgorithm::Cooperative;
    Capabilities {
        algorithm,
        position_channels_per_axis: per_axis,
        precision: match cooperative {
            true => Precision::F16,
            false => Precision::F32,
        },
        cooperative_tile: 16,
    }
}

/// One table cell: the kernels, ` → ` between passes, and the layout of the packed weights.
fn cell(kernel: &LayerKernel) -> String {
    let names: Vec<String> = kernel.kernels().iter().map(|k| format!("{k:?}")).collect();
    format!("{} ({:?})", names.join(" → "), kernel.weights)
}

/// The table in ARCHITECTURE.md: a row per layer, a column per resolved algorithm, with the
/// default N = 4, then block 0 again with N = 2.
fn table() -> String {
    let mut rows = vec![
        "| layer | `Direct` | `Tiled` | `Winograd` | `Cooperative` (f16, 16×16) |".to_string(),
        "|---|---|---|---|---|".to_string(),
    ];
    let mut add = |specs: &[LayerSpec], per_axis: usize, only_first: bool, note: &str| {
        let columns: Vec<Vec<LayerKernel>> = ALGORITHMS
            .iter()
            .map(|&a| network_kernels(specs, caps(a, per_axis)))
            .collect();
        let count = if only_first { 1 } else { specs.len() };
        for (l, spec) in specs.iter().enumerate().take(count) {
            let cells: Vec<String> = columns.iter().map(|c| cell(&c[l])).collect();
            rows.push(format!(
                "| `{}`{note} | {} |",
                spec.prefix,
                cells.join(" | ")
            ));
        }
    };
    let default = ModelConfig::default();
    add(&opm_layers(&default), 4, false, "");
    let two = ModelConfig {
        position_channels_per_axis: 2,
        ..default
    };
    add(&opm_layers(&two), 2, true, " (N = 2)");
    add(&drm_layers(), 4, false, "");
    rows.join("\n") + "\n"
}

#[test]
fn architecture_md_shows_the_selection_table() {
    let doc = include_str!("../../../ARCHITECTURE.md");
    let table = table();
    assert!(
        doc.contains(&table),
        "ARCHITECTURE.md \"Kernel selection\" must hold this table:\n{table}"
    );
}

#[test]
fn every_chosen_weight_layout_is_packed() {
    for per_axis in [0, 2, 4, 8] {
        let config = ModelConfig {
            position_channels_per_axis: per_axis,
            ..ModelConfig::default()
        };
        for specs in [opm_layers(&config), drm_layers()] {
            for algorithm in ALGORITHMS {
                for (spec, kernel) in specs
                    .iter()
                    .zip(network_kernels(&specs, caps(algorithm, per_axis)))
                {
                    let packed = weight_layouts(spec, per_axis);
                    assert!(
                        packed.contains(&kernel.weights),
                        "{} {algorithm:?}: {:?} not in {packed:?}",
                        spec.prefix,
                        kernel.weights
                    );
                }
            }
        }
    }
}

#[test]
fn pixel_pairs_are_written_only_where_the_next_layer_reads_them() {
    let specs = opm_layers(&ModelConfig::default());
    for algorithm in ALGORITHMS {
        let kernels = network_kernels(&specs, caps(algorithm, 4));
        assert!(!kernels[0].pairs_in);
        for pair in kernels.windows(2) {
            assert_eq!(pair[0].pairs_out, pair[1].pairs_in);
            assert!(!pair[1].pairs_in || pair[1].is_winograd());
        }
        for k in &kernels {
            let names = k.kernels();
            let paired_in = names.contains(&Kernel::WinogradInputPaired);
            let paired_out = names.contains(&Kernel::WinogradOutputPaired)
                || names.contains(&Kernel::Conv3x3Tiled16OpmInputPaired);
            assert_eq!((paired_in, paired_out), (k.pairs_in, k.pairs_out));
        }
    }
    // Winograd plans: block 0 (tiled) → 1 → 2 → 3 → 4 in pairs; block 5 runs tiled.
    let winograd = network_kernels(&specs, caps(ConvAlgorithm::Winograd, 4));
    let pairs: Vec<bool> = winograd.iter().map(|k| k.pairs_out).collect();
    assert_eq!(pairs, [true, true, true, true, false, false, false]);
    // With N = 2 block 0 runs direct and writes single pixels, which block 1's
    // `winograd_input` reads.
    let two = ModelConfig {
        position_channels_per_axis: 2,
        ..ModelConfig::default()
    };
    let kernels = network_kernels(&opm_layers(&two), caps(ConvAlgorithm::Winograd, 2));
    assert_eq!(kernels[0].kernels(), [Kernel::Conv3x3OpmInput]);
    assert_eq!(
        kernels[1].kernels()[0],
        Kernel::WinogradInput,
        "{:?}",
        kernels[1]
    );
    assert!(kernels[1].pairs_out && kernels[2].pairs_in);
}

#[test]
fn direct_plans_use_no_subgroup_kernel() {
    let subgroup_kernels = [
        Kernel::Conv3x3Tiled16,
        Kernel::Conv3x3Tiled16OpmInput,
        Kernel::Conv3x3Tiled16OpmInputPaired,
        Kernel::Conv3x3Tiled16Stride2,
        Kernel::Conv3x3TiledHead,
        Kernel::Deconv4x4Tiled,
        Kernel::Deconv4x4Tiled12,
        Kernel::WinogradInput,
        Kernel::WinogradInputPaired,
        Kernel::WinogradGemm32,
        Kernel::WinogradGemm64,
        Kernel::WinogradOutput,
        Kernel::WinogradOutputPaired,
    ];
    let specs = opm_layers(&ModelConfig::default());
    for specs in [specs, drm_layers()] {
        for k in network_kernels(&specs, caps(ConvAlgorithm::Direct, 4)) {
            assert_eq!(k.weights, WeightLayout::Direct);
            assert!(k.kernels().iter().all(|k| !subgroup_kernels.contains(k)));
        }
    }
}

#[test]
fn f16_plans_run_the_f32_kernels_with_the_opm_tensors_between_layers_in_f16() {
    let config = ModelConfig::default();
    for algorithm in [ConvAlgorithm::Tiled, ConvAlgorithm::Winograd] {
        let half = Capabilities {
            precision: Precision::F16,
            ..caps(algorithm, 4)
        };
        let opm = opm_layers(&config);
        let f16 = network_kernels(&opm, half);
        let f32 = network_kernels(&opm, caps(algorithm, 4));
        let last = opm.len() - 1;
        for (l, (a, b)) in f16.iter().zip(&f32).enumerate() {
            assert_eq!((a.passes, a.weights), (b.passes, b.weights), "layer {l}");
            assert!(b.halves.is_none());
            // Block 0 reads the packed frame (f32); the head writes M into it (f32).
            assert_eq!(a.halves.input, l != 0, "layer {l}");
            assert_eq!(a.halves.output, l != last, "layer {l}");
            assert!(!a.halves.extra);
        }
        for k in network_kernels(&drm_layers(), half) {
            assert!(k.halves.is_none(), "the DRM stays f32: {k:?}");
        }
        let variants = half_precision(algorithm, 8, &config).expect("f16 runs");
        // What ARCHITECTURE.md says a Refiner compiles for f16.
        let expected = match algorithm {
            ConvAlgorithm::Winograd => 6,
            _ => 3,
        };
        assert_eq!(variants.len(), expected, "{algorithm:?}: {variants:?}");
        let dispatched: Vec<(Kernel, Halves)> = f16
            .iter()
            .flat_map(LayerKernel::variants)
            .filter(|(_, h)| !h.is_none())
            .collect();
        for v in &dispatched {
            assert!(variants.contains(v), "{algorithm:?}: {v:?} is not compiled");
        }
        for (k, h) in &variants {
            assert!(
                dispatched.contains(&(*k, *h)),
                "{algorithm:?}: {k:?} {h:?} unused"
            );
            assert!(h.within(k.accepted_halves()), "{k:?} cannot take {h:?}");
        }
        // The Winograd GEMM's V and M stay f32.
        for k in f16.iter().filter(|k| k.is_winograd()) {
            assert!(k.pass_halves()[1].is_none());
        }
    }
}

#[test]
fn f16_cannot_run_on_the_direct_kernels() {
    let config = ModelConfig::default();
    assert!(half_precision(ConvAlgorithm::Direct, 8, &config).is_err());
    let two = ModelConfig {
        position_channels_per_axis: 2,
        ..config
    };
    for algorithm in [ConvAlgorithm::Tiled, ConvAlgorithm::Winograd] {
        let why = half_precision(algorithm, 8, &two).expect_err("block 0 runs direct");
        assert!(why.contains("opm.blocks.0"), "{why}");
    }
}

#[test]
fn cooperative_f16_plans_run_blocks_one_to_five_on_cooperative_matrices() {
    let config = ModelConfig::default();
    for edge in [8, 16] {
        let variants = half_precision(ConvAlgorithm::Cooperative, edge, &config).unwrap();
        assert_eq!(variants.len(), 3, "{variants:?}");
        let kernel = crate::gpu::kernels::coop::kernel(edge);
        assert!(
            variants.contains(&(kernel, Halves::INPUT_OUTPUT)),
            "{variants:?}"
        );
        let caps = Capabilities {
            cooperative_tile: edge,
            ..caps(ConvAlgorithm::Cooperative, 4)
        };
        let opm = network_kernels(&opm_layers(&config), caps);
        for (l, k) in opm.iter().enumerate() {
            let coop = matches!(k.passes, Passes::Single { kernel: c, grid: Grid::Coop(e) } if c == kernel && e == edge);
            assert_eq!(coop, (1..=5).contains(&l), "layer {l}: {k:?}");
        }
    }
    // An f32 plan never runs it.
    let f32 = Capabilities {
        precision: Precision::F32,
        ..caps(ConvAlgorithm::Cooperative, 4)
    };
    for k in network_kernels(&opm_layers(&config), f32) {
        assert_ne!(k.weights, WeightLayout::Coop, "{k:?}");
    }
}
