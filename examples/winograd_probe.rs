//! Times entry points of a Winograd pass's WGSL file (shaders/winograd_input.wgsl,
//! winograd_gemm.wgsl or winograd_output.wgsl, or an older copy of one) on one 640×512 chunk of
//! OPM block 2's shape: 3103 tiles of 6×6 pixels, 128 input and 128 output channels.
//! `--against OTHER.wgsl` compiles a second file and alternates the two files' dispatches in one
//! process (the order swapping every rep), printing the median of the per-dispatch-pair ratios
//! OTHER / FILE and their range: on a host whose speed drifts, this compares a kernel change
//! better than separate runs. Or run two files in alternation:
//!
//!     git show HEAD~1:shaders/winograd_gemm.wgsl > /tmp/before.wgsl
//!     cargo run --release --example winograd_probe -- /tmp/before.wgsl winograd_gemm64@2x64x13
//!     cargo run --release --example winograd_probe -- shaders/winograd_gemm.wgsl winograd_gemm64@2x64x13
//!
//! ENTRIES is a comma-separated list of `name@XxYxZ` (the workgroup grid: for the GEMMs, output
//! blocks × 64 ξ × tile blocks of 256; a Z of 0 takes the chunk's tile blocks) or `name` (one
//! invocation per tile and channel group, 64 per workgroup: the transforms). `--tile-rows N`
//! (default 29, a 128 MiB scratch's chunk) sets the chunk's tile rows of 107 tiles, so that a
//! chunk small enough to stay in the CPU's caches can be timed against one that is not. Each
//! entry is dispatched `--reps` times (default 7) per round, `--rounds` rounds (default 3), and
//! the median and fastest dispatch of each round are printed, the fastest also per tile.
//! The buffers hold small integers, not a layer's data: what is timed is the kernel's memory and
//! arithmetic pattern.
//!
//! A file with `#import` lines is assembled as the engine assembles it
//! (`dgor_gpu::low_level::compose_source`): its imports come from this checkout's shaders/,
//! `--define NAME` (repeatable) adds a define (`--define PIXEL_PAIRS` for
//! `winograd_input_paired` and `winograd_output_paired`), and `--words u64` defines
//! `STORAGE_U64` (shaders/storage_u64.wgsl instead of storage_f32.wgsl; needs
//! `Features::SHADER_INT64`). A copy from before the preprocessor (such as
//! `git show 71ee6cd:shaders/conv3x3_winograd.wgsl`, which held all three passes) gets
//! shaders/common.wgsl, the storage prelude for `--words` and shaders/weight_texels.wgsl put
//! before it, as the engine then did; copies older than those preludes declare their own
//! bindings and get neither (those from before the weight texels get the storage prelude
//! alone). Binding 5 is the weights again as the texels of a read-only storage texture, as the
//! engine binds it. Set `MESA_SHADER_CACHE_DIR` to a scratch directory on lavapipe so that
//! probe shaders stay out of the engine's cache.
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Output pixels per tile side (`kernels::winograd::TILE`).
const TILE: u32 = 6;
/// Transformed values per tile (`kernels::winograd::XI_COUNT`).
const XI_COUNT: u32 = 64;
/// Tiles per GEMM workgroup, the multiple a chunk's tiles are padded to.
const GEMM_TILES: u32 = 256;
/// Channel groups of 4 on both sides (128 channels).
const GROUPS: u32 = 32;
const WIDTH: u32 = 640;
const TILES_X: u32 = 107;
/// Tile rows of the chunk unless `--tile-rows` says otherwise (a 128 MiB scratch's chunk).
const TILE_ROWS: u32 = 29;

struct Entry {
    name: String,
    grid: Option<[u32; 3]>,
}

fn parse_entry(text: &str) -> Result<Entry, String> {
    let Some((name, grid)) = text.split_once('@') else {
        return Ok(Entry {
            name: text.to_string(),
            grid: None,
        });
    };
    let dims: Vec<u32> = grid
        .split('x')
        .map(|d| {
            d.parse()
                .map_err(|_| format!("bad grid `{grid}` in `{text}`: want XxYxZ"))
        })
        .collect::<Result<_, _>>()?;
    let [x, y, z] = dims[..] else {
        return Err(format!("bad grid `{grid}` in `{text}`: want XxYxZ"));
    };
    Ok(Entry {
        name: name.to_string(),
        grid: Some([x, y, z]),
    })
}

fn bind(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

/// `path` as the engine would compile it: assembled with `defines` (and `STORAGE_U64` for
/// `--words u64`) where it has `#import`s, else with the preludes an older copy needs (the
/// crate docs above).
fn probe_source(path: &str, words: &str, defines: &[&str]) -> Result<String, String> {
    let shader = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let storage_u64 = match words {
        "f32" => false,
        "u64" => true,
        other => return Err(format!("--words {other:?}: want f32 or u64")),
    };
    if shader
        .lines()
        .any(|l| l.trim_start().starts_with("#import"))
    {
        let name = std::path::Path::new(path)
            .file_stem()
            .map_or(path.into(), |s| s.to_string_lossy());
        let mut defines = defines.to_vec();
        if storage_u64 {
            defines.push("STORAGE_U64");
        }
        return dgor_gpu::low_level::compose_source(&name, &shader, &defines)
            .map_err(|e| format!("{path}: {e}"));
    }
    let common = include_str!("../shaders/common.wgsl");
    let prelude = match storage_u64 {
        _ if shader.contains("@binding(1)") => "",
        false => include_str!("../shaders/storage_f32.wgsl"),
        true => include_str!("../shaders/storage_u64.wgsl"),
    };
    let texels = match prelude.is_empty() || shader.contains("@binding(5)") {
        true => "",
        false => include_str!("../shaders/weight_texels.wgsl"),
    };
    Ok(format!("{common}\n{prelude}\n{texels}\n{shader}"))
}

fn sorted(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values
}

fn flag(args: &[String], name: &str, default: usize) -> Result<usize, String> {
    match args.iter().position(|a| a == name) {
        None => Ok(default),
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .filter(|&v: &usize| v > 0)
            .ok_or_else(|| format!("{name} needs a positive integer")),
    }
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage =
        "usage: winograd_probe FILE.wgsl ENTRIES [--rounds N] [--reps N] [--words f32|u64] \
                 [--define NAME]... [--tile-rows N] [--against OTHER.wgsl]";
    let (Some(path), Some(entries)) = (args.first(), args.get(1)) else {
        return Err(usage.to_string());
    };
    let entries: Vec<Entry> = entries
        .split(',')
        .map(parse_entry)
        .collect::<Result<_, _>>()?;
    let rounds = flag(&args, "--rounds", 3)?;
    let reps = flag(&args, "--reps", 7)?;
    let tile_rows = flag(&args, "--tile-rows", TILE_ROWS as usize)?;
    // The frame is 512 rows high: 85 tile rows of 6.
    if tile_rows > 85 {
        return Err(format!("--tile-rows {tile_rows}: at most 85 (512 rows)"));
    }
    let tile_rows = tile_rows as u32;
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .map(|i| args.get(i + 1).map_or("", String::as_str))
    };
    let words = value("--words").unwrap_or("f32");
    let defines: Vec<&str> = args
        .iter()
        .enumerate()
        .filter(|(_, a)| *a == "--define")
        .map(|(i, _)| {
            args.get(i + 1)
                .map(String::as_str)
                .ok_or("--define needs a NAME")
        })
        .collect::<Result<_, _>>()?;
    let mut sources = vec![probe_source(path, words, &defines)?];
    if let Some(other) = value("--against") {
        sources.push(probe_source(other, words, &defines)?);
    }

    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .map_err(|e| format!("no adapter: {e}"))?;
    println!("{}", adapter.get_info().name);
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("winograd_probe"),
        required_features: wgpu::Features::SUBGROUP
            | (adapter.features() & wgpu::Features::SHADER_INT64),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| format!("no device with subgroups: {e}"))?;

    let rows = tile_rows * TILE + 2;
    let tile_count = TILES_X * tile_rows;
    let tiles_padded = tile_count.next_multiple_of(GEMM_TILES);
    // WinogradParams, field by field (shaders/winograd_common.wgsl).
    let params: [u32; 16] = [
        WIDTH,
        512,
        0,
        rows,
        GROUPS,
        WIDTH,
        tile_rows * TILE,
        1,
        tile_count,
        GROUPS,
        0,
        TILES_X,
        1,
        0,
        0,
        tiles_padded,
    ];
    let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("winograd_probe.params"),
        contents: bytemuck::cast_slice(&params),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let vec4s = ((WIDTH * rows) as usize).max((XI_COUNT * tiles_padded) as usize) * GROUPS as usize;
    let data: Vec<f32> = (0..vec4s * 4).map(|i| (i % 7) as f32).collect();
    let storage = |label: &str, contents: &[f32]| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(contents),
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let weights = storage(
        "winograd_probe.weights",
        &data[..(XI_COUNT * GROUPS * GROUPS * 16) as usize],
    );
    let input = storage("winograd_probe.input", &data);
    // The weights again as texels (binding 5), laid out as the engine's weight texture.
    let texel_rows = weights.size().div_ceil(16 * 4096) as u32;
    let texels = device
        .create_texture_with_data(
            &queue,
            &wgpu::TextureDescriptor {
                label: Some("winograd_probe.weight_texels"),
                size: wgpu::Extent3d {
                    width: 4096,
                    height: texel_rows,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage: wgpu::TextureUsages::STORAGE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&data[..(texel_rows * 4096 * 4) as usize]),
        )
        .create_view(&wgpu::TextureViewDescriptor {
            label: Some("winograd_probe.weight_texels"),
            ..Default::default()
        });
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("winograd_probe.output"),
        size: u64::from(XI_COUNT * tiles_padded * GROUPS) * 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let modules: Vec<wgpu::ShaderModule> = sources
        .into_iter()
        .map(|source| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("winograd_probe.shader"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            })
        })
        .collect();
    let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("winograd_probe.bind_group_layout"),
        entries: &[
            entry(0, wgpu::BufferBindingType::Uniform),
            entry(1, wgpu::BufferBindingType::Storage { read_only: true }),
            entry(2, wgpu::BufferBindingType::Storage { read_only: true }),
            entry(3, wgpu::BufferBindingType::Storage { read_only: false }),
            wgpu::BindGroupLayoutEntry {
                binding: 5,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::ReadOnly,
                    format: wgpu::TextureFormat::Rgba32Float,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                count: None,
            },
        ],
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("winograd_probe.bind_group"),
        layout: &layout,
        entries: &[
            bind(0, &params),
            bind(1, &weights),
            bind(2, &input),
            bind(3, &output),
            wgpu::BindGroupEntry {
                binding: 5,
                resource: wgpu::BindingResource::TextureView(&texels),
            },
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("winograd_probe.pipeline_layout"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    // pipelines[m][e]: entry e of module m.
    let pipelines: Vec<Vec<wgpu::ComputePipeline>> = modules
        .iter()
        .map(|module| {
            entries
                .iter()
                .map(|e| {
                    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                        label: Some(&e.name),
                        layout: Some(&pipeline_layout),
                        module,
                        entry_point: Some(&e.name),
                        compilation_options: Default::default(),
                        cache: None,
                    })
                })
                .collect()
        })
        .collect();
    let time = |pipeline: &wgpu::ComputePipeline, grid: [u32; 3]| -> Result<f64, String> {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("winograd_probe.encoder"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("winograd_probe.pass"),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(grid[0], grid[1], grid[2]);
        }
        let start = Instant::now();
        queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("device lost: {e}"))?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    };

    for round in 1..=rounds {
        for (i, e) in entries.iter().enumerate() {
            // A GEMM grid whose z is 0 takes the chunk's tile blocks.
            let grid = match e.grid {
                Some([x, y, 0]) => [x, y, tiles_padded / GEMM_TILES],
                Some(grid) => grid,
                None => [(tile_count * GROUPS).div_ceil(64), 1, 1],
            };
            // ms[m][rep]; with --against, the two files' dispatches alternate, their order
            // swapping every rep, so that a slow spell of the host falls on both alike.
            let mut ms = vec![Vec::with_capacity(reps); modules.len()];
            for rep in 0..reps {
                for k in 0..modules.len() {
                    let m = (k + rep) % modules.len();
                    ms[m].push(time(&pipelines[m][i], grid)?);
                }
            }
            let ratios: Vec<f64> = match &ms[..] {
                [a, b] => sorted(a.iter().zip(b).map(|(a, b)| b / a).collect()),
                _ => Vec::new(),
            };
            for (m, times) in ms.into_iter().enumerate() {
                let times = sorted(times);
                // Per tile of the chunk (the GEMMs also compute the padding up to a multiple
                // of 256).
                println!(
                    "round {round}  {:28} {} median {:8.2} ms  fastest {:8.2} ms  {:6.1} µs per tile",
                    e.name,
                    if m == 0 { "FILE " } else { "OTHER" },
                    times[times.len() / 2],
                    times[0],
                    times[0] * 1e3 / f64::from(tile_count)
                );
            }
            if let [lowest, .., highest] = ratios[..] {
                println!(
                    "round {round}  {:28} OTHER / FILE, dispatch by dispatch: median {:.3} \
                     (range {lowest:.3}–{highest:.3})",
                    e.name,
                    ratios[ratios.len() / 2],
                );
            }
        }
    }
    Ok(())
}
