//! The viewer's 3D view, offscreen: one refined frame renders to a non-empty image, later frames
//! create no GPU object, the depth test keeps a near quad in front of a far one whatever the
//! draw order, the viewer's shaders validate and match their Rust structs, and its arguments
//! are parsed strictly.

#[allow(dead_code)]
#[path = "../examples/viewer/args.rs"]
mod args;
#[allow(dead_code)]
#[path = "../examples/viewer/camera.rs"]
mod camera;
#[allow(dead_code)]
#[path = "../examples/viewer/mesh.rs"]
mod mesh;
#[allow(dead_code)]
#[path = "../examples/viewer/objects.rs"]
mod objects;
#[allow(dead_code)]
#[path = "../examples/viewer/overlay.rs"]
mod overlay;
#[allow(dead_code)]
#[path = "../examples/viewer/panels.rs"]
mod panels;
#[allow(dead_code)]
#[path = "../examples/viewer/renderer.rs"]
mod renderer;
#[allow(dead_code)]
#[path = "../examples/viewer/scene.rs"]
mod scene;
#[allow(dead_code)]
#[path = "../examples/viewer/timing.rs"]
mod timing;

mod common;

use std::mem::{offset_of, size_of};

use dgor_gpu::low_level::read_f32;
use dgor_gpu::pointcloud::Reprojection;
use dgor_gpu::Weights;

use camera::OrbitCamera;
use mesh::{Mesh, MeshParams};
use objects::{Objects, DEPTH_FORMAT};
use overlay::{Line, OverlayParams, LINES};
use panels::PanelParams;
use renderer::{Geometry, Input, Renderer, Settings, CLEAR};

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// An offscreen colour target the tests render into and read back.
struct Target {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

impl Target {
    fn new(device: &wgpu::Device, (w, h): (u32, u32)) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("test.target"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("test.target"),
            ..Default::default()
        });
        Self { texture, view }
    }

    /// The image as RGBA8 pixels, row-major.
    fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Vec<[u8; 4]> {
        let (w, h) = (
            self.texture.width() as usize,
            self.texture.height() as usize,
        );
        let pitch = (w * 4).next_multiple_of(256);
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("test.target_staging"),
            size: (pitch * h) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("test.target_readback"),
        });
        encoder.copy_texture_to_buffer(
            self.texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(pitch as u32),
                    rows_per_image: Some(h as u32),
                },
            },
            self.texture.size(),
        );
        queue.submit([encoder.finish()]);
        let words = read_f32(device, &staging, pitch / 4 * h).expect("read back the target");
        let bytes: &[u8] = bytemuck::cast_slice(&words);
        bytes
            .chunks_exact(pitch)
            .flat_map(|row| row[..w * 4].chunks_exact(4))
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect()
    }
}

/// The test device for render pipelines. lavapipe at 512 bits (`LP_NATIVE_VECTOR_WIDTH=512`,
/// the 16-lane pass of scripts/test.sh) crashes inside LLVM while compiling any render pipeline
/// (SIGSEGV in `llvm::ConstantVector`, seen with Mesa 25.0.7 / LLVM 15, the compute pipelines
/// unaffected), so the render tests run at lavapipe's default width only and say so.
fn render_gpu() -> Option<&'static dgor_gpu::GpuContext> {
    let ctx = common::gpu()?;
    let wide = std::env::var("LP_NATIVE_VECTOR_WIDTH")
        .ok()
        .and_then(|w| w.trim().parse::<u32>().ok())
        .is_some_and(|bits| bits > 256);
    if wide && ctx.info.device_type == wgpu::DeviceType::Cpu {
        common::report(
            "SKIPPING render test: lavapipe crashes compiling render pipelines at LP_NATIVE_VECTOR_WIDTH > 256",
        );
        return None;
    }
    Some(ctx)
}

fn clear_rgba8() -> [u8; 4] {
    let c = |v: f64| (v * 255.0).round() as u8;
    [c(CLEAR.r), c(CLEAR.g), c(CLEAR.b), 255]
}

/// The share of pixels that are not the background.
fn coverage(image: &[[u8; 4]]) -> f64 {
    let clear = clear_rgba8();
    let near_clear = |p: &[u8; 4]| (0..3).all(|k| p[k].abs_diff(clear[k]) <= 1);
    image.iter().filter(|p| !near_clear(p)).count() as f64 / image.len() as f64
}

/// The built-in scene's camera at a frame size, as the viewer builds it by default.
fn scene_camera((w, h): (usize, usize)) -> Reprojection {
    Reprojection::Pinhole {
        focal_px: scene::focal_px(w),
        baseline: scene::BASELINE_MM,
        cx: (w as f64 - 1.0) / 2.0,
        cy: (h as f64 - 1.0) / 2.0,
    }
}

#[test]
fn a_refined_frame_renders_offscreen_and_later_frames_create_no_gpu_object() {
    let Some(ctx) = render_gpu() else { return };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let started = std::time::Instant::now();
    let size = (96, 80);
    let target_size = (192, 160);
    let reprojection = scene_camera(size);
    let weights = Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS).unwrap();
    let mut renderer = Renderer::new(
        device,
        queue,
        &weights,
        size,
        &reprojection,
        FORMAT,
        target_size,
    )
    .expect("renderer");
    let target = Target::new(device, target_size);
    let mut frame = scene::CpuFrame::default();
    scene::synthetic_frame(size.0, size.1, 0, &mut frame);
    let pivot = frame.disparity[frame.disparity.len() / 2];
    let straight = OrbitCamera::new(&reprojection, size, pivot);
    // The viewer's start pose.
    let oblique = straight.clone().starting_at(
        camera::START_YAW_DEG.to_radians(),
        camera::START_PITCH_DEG.to_radians(),
        camera::START_DISTANCE,
    );
    let text = [Line::default(); LINES];
    let draw =
        |renderer: &mut Renderer, refine: bool, settings: &Settings, camera: &OrbitCamera| {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("test.frame"),
            });
            renderer
                .encode(&mut encoder, &target.view, refine, settings, camera, &text)
                .expect("encode");
            queue.submit([encoder.finish()]);
            renderer.submitted();
            target.read(device, queue)
        };
    let surface = Settings {
        surface: true,
        ..Settings::default()
    };
    renderer.upload(&frame);
    let first = draw(&mut renderer, true, &surface, &oblique);
    let created = renderer.objects_created();

    let covered = coverage(&first);
    let mut colours: Vec<[u8; 4]> = first.clone();
    colours.sort();
    colours.dedup();
    common::report(&format!(
        "viewer offscreen frame {}×{} of a {}×{} scene: {:.1} % covered, {} colours",
        target_size.0,
        target_size.1,
        size.0,
        size.1,
        covered * 100.0,
        colours.len()
    ));
    assert!(
        covered > 0.15,
        "the surface covers {:.1} % of the image, expected > 15 %",
        covered * 100.0
    );
    assert!(
        colours.len() > 100,
        "{} distinct colours: a flat image, not a shaded surface",
        colours.len()
    );

    // Seen from the left camera itself, the refined surface fills the image; the coarse one
    // has holes where the stereo input had no value (the band beside the tool).
    let refined = coverage(&draw(&mut renderer, false, &surface, &straight));
    let coarse_settings = Settings {
        geometry: Geometry::Coarse,
        ..surface
    };
    let coarse = coverage(&draw(&mut renderer, false, &coarse_settings, &straight));
    common::report(&format!(
        "from the left camera: refined covers {:.1} %, coarse {:.1} %",
        refined * 100.0,
        coarse * 100.0
    ));
    assert!(
        refined > 0.9 && coarse < refined - 0.02,
        "from the left camera: refined covers {:.1} %, coarse {:.1} %; expected > 90 % and \
         at least 2 points less",
        refined * 100.0,
        coarse * 100.0
    );

    // Later frames: new inputs, both views, both geometries; nothing is created.
    for index in 1..4 {
        scene::synthetic_frame(size.0, size.1, index, &mut frame);
        renderer.upload(&frame);
        let settings = Settings {
            surface: index != 2,
            geometry: if index == 3 {
                Geometry::Coarse
            } else {
                Geometry::Refined
            },
            ..Settings::default()
        };
        draw(&mut renderer, true, &settings, &oblique);
        renderer.collect_timings();
    }
    assert_eq!(
        renderer.objects_created(),
        created,
        "(Refiner, viewer) GPU objects after the first frame, then after three more"
    );
    common::report(&format!(
        "viewer offscreen: {} + {} GPU objects by the first frame, none after; {:.2} s",
        created.0,
        created.1,
        started.elapsed().as_secs_f64()
    ));
}

/// A near quad (red, disparity 20) and a far plane (blue, disparity 5) behind it, as two
/// surfaces drawn in either order: the middle of the image is red, the border blue.
#[test]
fn a_near_quad_hides_a_far_one_in_either_draw_order() {
    let Some(ctx) = render_gpu() else { return };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let (w, h) = (32usize, 32usize);
    let objects = Objects::new(device);
    let mesh = Mesh::new(&objects, FORMAT, (w, h));
    let upload = |label: &str, format, bytes: &[u8]| {
        let input = Input::new(&objects, label, (w, h), format);
        input.write(queue, bytes);
        input
    };
    let r32 = wgpu::TextureFormat::R32Float;
    let rgba = |c: [u8; 4]| {
        upload(
            "test.colour",
            wgpu::TextureFormat::Rgba8Unorm,
            &c.repeat(w * h),
        )
    };
    let (red, blue) = (rgba([255, 0, 0, 255]), rgba([0, 0, 255, 255]));
    let inside = |i: usize| (8..24).contains(&(i % w)) && (8..24).contains(&(i / w));
    let near: Vec<f32> = (0..w * h)
        .map(|i| if inside(i) { 20.0 } else { 0.0 })
        .collect();
    let near = upload("test.near", r32, bytemuck::cast_slice(&near));
    let far = upload("test.far", r32, bytemuck::cast_slice(&vec![5.0f32; w * h]));
    let trusted = upload(
        "test.occlusion",
        r32,
        bytemuck::cast_slice(&vec![0.0f32; w * h]),
    );
    let near_quad = mesh.bind(
        &objects,
        "test.near_quad",
        &red.view,
        &near.view,
        &trusted.view,
    );
    let far_plane = mesh.bind(
        &objects,
        "test.far_plane",
        &blue.view,
        &far.view,
        &trusted.view,
    );

    let reprojection = Reprojection::Pinhole {
        focal_px: 32.0,
        baseline: 1.0,
        cx: 15.5,
        cy: 15.5,
    };
    let camera = OrbitCamera::new(&reprojection, (w, h), 5.0);
    let target_size = (64u32, 64u32);
    mesh.write_params(
        queue,
        &MeshParams {
            camera_to_clip: camera.camera_to_clip(1.0).to_cols_array_2d(),
            q: camera::q_columns(&reprojection),
            frame_width: w as u32,
            frame_height: h as u32,
            max_disparity_ratio: renderer::MAX_DISPARITY_RATIO,
            flags: 0,
        },
    );
    let target = Target::new(device, target_size);
    let depth = objects.texture(&wgpu::TextureDescriptor {
        label: Some("test.depth_buffer"),
        size: wgpu::Extent3d {
            width: target_size.0,
            height: target_size.1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DEPTH_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let depth = objects.view(&depth, "test.depth_buffer");

    for (order, surfaces) in [
        ("near first", [&near_quad, &far_plane]),
        ("far first", [&far_plane, &near_quad]),
    ] {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("test.depth_order"),
        });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("test.depth_pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(CLEAR),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            for surface in surfaces {
                mesh.draw(&mut pass, surface);
            }
        }
        queue.submit([encoder.finish()]);
        let image = target.read(device, queue);
        let at = |x: u32, y: u32| image[(y * target_size.0 + x) as usize];
        // The quad spans pixels 8–23 of 32, so target pixels ~17–47 of 64.
        for (what, x, y, expected) in [
            ("middle", 32, 32, [255, 0, 0, 255]),
            ("inside the quad's corner", 20, 20, [255, 0, 0, 255]),
            ("border", 4, 32, [0, 0, 255, 255]),
            ("corner", 60, 60, [0, 0, 255, 255]),
        ] {
            assert_eq!(at(x, y), expected, "{order}: the {what} pixel ({x}, {y})");
        }
    }
}

/// (member name, Rust offset) pairs against the struct naga reads from the shader.
fn check_layout(file: &str, src: &str, name: &str, size: usize, members: &[(&str, usize)]) {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{file} does not parse:\n{}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{file} does not validate: {e:?}"));
    for entry in ["vs_main", "fs_main"] {
        assert!(
            module.entry_points.iter().any(|e| e.name == entry),
            "{file} has no entry point {entry}"
        );
    }
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("{file} has no struct {name}"));
    let naga::TypeInner::Struct {
        members: wgsl,
        span,
    } = &ty.inner
    else {
        panic!("{name} in {file} is not a struct");
    };
    assert_eq!(
        *span as usize, size,
        "{file}: {name} is {span} bytes in WGSL, {size} in Rust"
    );
    let wgsl: Vec<(String, usize)> = wgsl
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
        .collect();
    let rust: Vec<(String, usize)> = members.iter().map(|(n, o)| (n.to_string(), *o)).collect();
    assert_eq!(wgsl, rust, "{file}: {name} members (name, offset) differ");
}

#[test]
fn viewer_shaders_validate_and_match_their_rust_structs() {
    check_layout(
        "mesh.wgsl",
        include_str!("../examples/viewer/mesh.wgsl"),
        "MeshParams",
        size_of::<MeshParams>(),
        &[
            ("camera_to_clip", offset_of!(MeshParams, camera_to_clip)),
            ("q", offset_of!(MeshParams, q)),
            ("frame_width", offset_of!(MeshParams, frame_width)),
            ("frame_height", offset_of!(MeshParams, frame_height)),
            (
                "max_disparity_ratio",
                offset_of!(MeshParams, max_disparity_ratio),
            ),
            ("flags", offset_of!(MeshParams, flags)),
        ],
    );
    check_layout(
        "panels.wgsl",
        include_str!("../examples/viewer/panels.wgsl"),
        "PanelParams",
        size_of::<PanelParams>(),
        &[
            ("mode", offset_of!(PanelParams, mode)),
            ("frame_width", offset_of!(PanelParams, frame_width)),
            ("frame_height", offset_of!(PanelParams, frame_height)),
            ("_pad0", offset_of!(PanelParams, _pad0)),
            ("range_min", offset_of!(PanelParams, range_min)),
            ("range_max", offset_of!(PanelParams, range_max)),
            ("_pad1", offset_of!(PanelParams, _pad1)),
            ("_pad2", offset_of!(PanelParams, _pad1) + 4),
        ],
    );
    check_layout(
        "overlay.wgsl",
        include_str!("../examples/viewer/overlay.wgsl"),
        "OverlayParams",
        size_of::<OverlayParams>(),
        &[
            ("scale", offset_of!(OverlayParams, scale)),
            ("line_count", offset_of!(OverlayParams, line_count)),
            ("_pad0", offset_of!(OverlayParams, _pad)),
            ("_pad1", offset_of!(OverlayParams, _pad) + 4),
            ("lengths", offset_of!(OverlayParams, lengths)),
            ("glyphs", offset_of!(OverlayParams, glyphs)),
        ],
    );
}

/// The font's patterns are the shader's layout: bit 14 top-left, row-major.
#[test]
fn overlay_font_patterns() {
    assert_eq!(overlay::glyph(b'0'), 0x7B6F);
    assert_eq!(overlay::glyph(b'1'), 0x2C97);
    assert_eq!(overlay::glyph(b'.'), 0x0002);
    assert_eq!(overlay::glyph(b'?'), 0);
    let mut line = Line::default();
    std::fmt::Write::write_str(&mut line, "refine 12.5 ms and more").unwrap();
    assert_eq!(line.as_str(), "REFINE 12.5 MS A");
}

/// The 3D view's arguments: a camera model is focal and baseline, or Q; bad values are errors.
#[test]
fn viewer_arguments_are_parsed_strictly() {
    use clap::Parser;
    let parse = |argv: &[&str]| {
        args::Args::try_parse_from(std::iter::once("viewer").chain(argv.iter().copied()))
    };
    let defaults = parse(&[]).unwrap();
    assert!(!defaults.three_d);
    assert_eq!((defaults.size.width, defaults.size.height), (192, 160));
    let scene = args::reprojection(&defaults, (192, 160)).unwrap();
    assert_eq!(scene, scene_camera((192, 160)));
    let given = parse(&["--3d", "--focal", "500", "--baseline", "5", "--cx", "90"]).unwrap();
    assert!(given.three_d);
    assert_eq!(
        args::reprojection(&given, (192, 160)).unwrap(),
        Reprojection::Pinhole {
            focal_px: 500.0,
            baseline: 5.0,
            cx: 90.0,
            cy: 79.5
        }
    );
    for bad in [
        &["--focal", "500"][..],
        &["--baseline", "5"],
        &["--focal", "0", "--baseline", "5"],
        &["--focal", "500", "--baseline", "-5"],
        &["--focal", "500", "--baseline", "5", "--q-matrix", "q.txt"],
        &["--pitch", "95"],
        &["--distance", "0"],
        &["--size", "1x160"],
        &["--3d=yes"],
    ] {
        let err = parse(bad).expect_err(&format!("{bad:?}"));
        assert_eq!(err.exit_code(), 2, "{bad:?}: {err}");
    }
}
