// Temporary kernel experiment (not part of the crate).
use std::time::Instant;
use wgpu::util::DeviceExt;
fn main() {
    let ctx = dgor_gpu::gpu::create_device(&Default::default()).unwrap();
    let (device, queue) = (&ctx.device, &ctx.queue);
    let path = std::env::args().nth(1).unwrap();
    let src = std::fs::read_to_string(&path).unwrap();
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let groups: u32 = 32; // 128 channels
    let n_pix: u32 = 640 * 64;
    let tex_w = 4096u32;
    let params = [n_pix, groups, 2, tex_w];
    let pbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&params),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let wdata: Vec<f32> = (0..(2 * 9 * groups * 4 * 4) as usize)
        .map(|i| (i % 7) as f32 * 0.01)
        .collect();
    let wbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&wdata),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(
            &wdata[..16384.min(wdata.len())]
                .iter()
                .cycle()
                .take(16384)
                .copied()
                .collect::<Vec<f32>>(),
        ),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let ndata: Vec<f32> = (0..(n_pix + 8) as usize * groups as usize * 4)
        .map(|i| (i % 13) as f32 * 0.1)
        .collect();
    let ibuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&ndata),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let obuf = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: n_pix as u64 * 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let texels = ndata.len() as u32 / 4;
    let th = texels.div_ceil(tex_w);
    let mut tdata = ndata.clone();
    tdata.resize((tex_w * th * 4) as usize, 0.0);
    let tex = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width: tex_w,
                height: th,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        Default::default(),
        bytemuck::cast_slice(&tdata),
    );
    let tview = tex.create_view(&Default::default());
    let entries: Vec<String> = std::env::args().skip(2).collect();
    for e in &entries {
        let mode: f64 = e.parse().unwrap();
        let consts = [("MODE", mode)];
        let pipe = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: None,
            layout: None,
            module: &module,
            entry_point: Some("k"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &consts,
                ..Default::default()
            },
            cache: None,
        });
        let bgl = pipe.get_bind_group_layout(0);
        let mut ents = vec![];
        let all: Vec<(u32, wgpu::BindingResource)> = vec![
            (0, pbuf.as_entire_binding()),
            (1, wbuf.as_entire_binding()),
            (2, ibuf.as_entire_binding()),
            (3, obuf.as_entire_binding()),
            (4, wgpu::BindingResource::TextureView(&tview)),
            (5, ubuf.as_entire_binding()),
        ];
        // try all; layout:None drops unused bindings, so filter by trying
        for (b, r) in all {
            ents.push(wgpu::BindGroupEntry {
                binding: b,
                resource: r,
            });
        }
        let used: Vec<u32> = match e.as_str() {
            "k_ss" => vec![0, 1, 2, 3],
            "k_ts" => vec![0, 1, 3, 4],
            "k_su" => vec![0, 2, 3, 5],
            "k_tu" => vec![0, 3, 4, 5],
            "k_tw" => vec![0, 1, 3, 4],
            "k_sw" => vec![0, 1, 2, 3],
            _ => vec![0, 1, 2, 3, 4, 5],
        };
        let _ = used;
        let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &bgl,
            entries: &ents,
        });
        let flops = n_pix as f64 / 4.0 * 9.0 * groups as f64 * 2.0 * 4.0 * 16.0 * 2.0;
        for it in 0..3 {
            let mut enc = device.create_command_encoder(&Default::default());
            {
                let mut p = enc.begin_compute_pass(&Default::default());
                p.set_pipeline(&pipe);
                p.set_bind_group(0, &bg, &[]);
                p.dispatch_workgroups(n_pix / 4 / 64, 1, 1);
            }
            let t = Instant::now();
            queue.submit([enc.finish()]);
            device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            let s = t.elapsed().as_secs_f64();
            if it > 0 {
                println!("{e}: {:.1} ms, {:.2} GFLOP/s", s * 1e3, flops / s / 1e9);
            }
        }
    }
}
