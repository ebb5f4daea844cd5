//! Using `ssrao_wgpu::AoPass` from another wgpu application.
//!
//! This program is such an application: it renders a scene of its own (a ground plane and a few
//! boxes) with a plain depth-only pipeline — its own depth buffer, its own projection, standard or
//! reverse Z, perspective (with a far plane or without) or orthographic — then hands that depth
//! texture to `AoPass` and gets an AO texture back. No normals are given, so the pass reconstructs
//! them from depth.
//!
//! To check the result it reads the depth back, linearises it on the CPU and runs the core's
//! reference kernel on it: the two must agree within 2/255 on 99.9% of the covered pixels.
//!
//! ```text
//! cargo run -p ssrao-wgpu --example aopass [-- --reverse-z] [--ortho | --infinite-far] [--output ao.png]
//! ```

use glam::Vec3;
use ssrao_core::{compute_ao, AoImage, AoParams, Camera, GBuffer, NormalSource, Preset, Projection};
use ssrao_wgpu::{AoInputs, AoPass, DepthConvention, DepthInput, GpuContext, ViewInfo};
use wgpu::util::DeviceExt;

/// How the example renders its depth.
#[derive(Clone, Copy, Debug)]
pub struct Config {
    /// Reverse Z (near = 1, far = 0, compare Greater) instead of standard Z.
    pub reverse_z: bool,
    /// Orthographic instead of perspective.
    pub orthographic: bool,
    /// A perspective projection without a far plane (what reverse-Z engines use).
    pub infinite_far: bool,
    /// Viewport.
    pub width: u32,
    /// Viewport.
    pub height: u32,
}

/// What the example measured.
pub struct Outcome {
    /// The GPU AO.
    pub gpu: AoImage,
    /// The CPU reference on the same depth.
    pub cpu: AoImage,
    /// Fraction of covered pixels where they agree within 2/255.
    pub agreement: f64,
    /// Largest difference.
    pub worst: f32,
}

const SHADER: &str = r#"
@group(0) @binding(0) var<uniform> view_projection: mat4x4<f32>;
@vertex
fn vs_main(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return view_projection * vec4<f32>(position, 1.0);
}
"#;

/// The application's scene: triangles of a ground quad and three boxes (world space).
fn scene_triangles() -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    let mut quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        for p in [a, b, c, a, c, d] {
            out.push(p.to_array());
        }
    };
    quad(
        Vec3::new(-4.0, 0.0, -4.0),
        Vec3::new(4.0, 0.0, -4.0),
        Vec3::new(4.0, 0.0, 4.0),
        Vec3::new(-4.0, 0.0, 4.0),
    );
    for (center, half) in [
        (Vec3::new(0.0, 0.5, 0.0), 0.5),
        (Vec3::new(1.3, 0.35, 0.4), 0.35),
        (Vec3::new(-1.0, 0.8, -0.6), 0.8),
    ] {
        let corner = |bits: u32| {
            center
                + Vec3::new(
                    if bits & 1 != 0 { half } else { -half },
                    if bits & 2 != 0 { half } else { -half },
                    if bits & 4 != 0 { half } else { -half },
                )
        };
        for face in [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ] {
            quad(corner(face[0]), corner(face[1]), corner(face[2]), corner(face[3]));
        }
    }
    out
}

/// Renders the scene's depth, runs `AoPass` on it, and compares with the CPU kernel.
pub fn run(config: Config) -> Result<Outcome, Box<dyn std::error::Error>> {
    let ctx = GpuContext::new()?;
    let (device, queue) = (&ctx.device, &ctx.queue);
    let (width, height) = (config.width, config.height);
    let (near, far) = (0.5f32, 30.0f32);
    let aspect = width as f32 / height as f32;
    let eye = Vec3::new(3.5, 3.0, 5.0);
    let target = Vec3::new(0.0, 0.4, 0.0);
    let view = glam::camera::rh::view::look_at_mat4(eye, target, Vec3::Y);
    let (projection, core_projection) = if config.orthographic {
        let half_height = 2.5;
        let half_width = half_height * aspect;
        let (z_near, z_far) = if config.reverse_z { (far, near) } else { (near, far) };
        (
            glam::camera::rh::proj::directx::orthographic(
                -half_width,
                half_width,
                -half_height,
                half_height,
                z_near,
                z_far,
            ),
            Projection::Orthographic { half_height },
        )
    } else {
        let fov_y = 50f32.to_radians();
        use glam::camera::rh::proj::directx;
        // Swapping near and far gives the reverse-Z matrix: near maps to 1, far to 0.
        let (z_near, z_far) = if config.reverse_z { (far, near) } else { (near, far) };
        let projection = match (config.infinite_far, config.reverse_z) {
            (true, true) => directx::perspective_infinite_reverse(fov_y, aspect, near),
            (true, false) => directx::perspective_infinite(fov_y, aspect, near),
            (false, _) => directx::perspective(fov_y, aspect, z_near, z_far),
        };
        (projection, Projection::Perspective { fov_y_deg: 50.0 })
    };

    // --- The application's own depth pass. ---
    let vertices = scene_triangles();
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("example vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("example view projection"),
        contents: bytemuck::cast_slice(&(projection * view).to_cols_array()),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: None,
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: uniform.as_entire_binding(),
        }],
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("example depth"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("example depth"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 12,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3],
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(if config.reverse_z {
                wgpu::CompareFunction::Greater
            } else {
                wgpu::CompareFunction::Less
            }),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: None,
        multiview_mask: None,
        cache: None,
    });
    let depth = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("example depth"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Depth32Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let depth_view = depth.create_view(&Default::default());
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("example depth"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(if config.reverse_z { 0.0 } else { 1.0 }),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.draw(0..vertices.len() as u32, 0..1);
    }

    // --- ssrao's AO pass on that depth buffer. ---
    let params = AoParams {
        normals: NormalSource::Depth,
        ..Preset::Default.params()
    };
    let bounding_radius = 4.0 * 2f32.sqrt();
    let mut ao_pass = AoPass::new(device);
    let inputs = AoInputs {
        depth: DepthInput::Hardware {
            view: &depth_view,
            convention: if config.reverse_z {
                DepthConvention::ReverseZ
            } else {
                DepthConvention::Standard
            },
        },
        normals: None,
        positions: None,
        projection,
        view: ViewInfo::from_projection(&projection, width, height),
        bounding_radius,
    };
    ao_pass.encode(device, queue, &mut encoder, &inputs, &params, None)?;
    queue.submit([encoder.finish()]);
    let gpu_values: Vec<f32> = bytemuck::pod_collect_to_vec(&ssrao_wgpu::read_texture(
        device,
        queue,
        ao_pass.output_texture().expect("encoded"),
        4,
    )?);
    let gpu = AoImage {
        width,
        height,
        data: gpu_values,
    };

    // --- The check: the core's reference kernel on the same depth, linearised on the CPU. ---
    let hardware: Vec<f32> = bytemuck::pod_collect_to_vec(&ssrao_wgpu::read_texture(device, queue, &depth, 4)?);
    let background = if config.reverse_z { 0.0 } else { 1.0 };
    let inverse = projection.inverse();
    let mut gbuffer = GBuffer::new(width, height).without_positions();
    for y in 0..height {
        for x in 0..width {
            let i = (y * width + x) as usize;
            if hardware[i] == background {
                continue;
            }
            let ndc_x = (2.0 * x as f32 + 1.0 - width as f32) / width as f32;
            let ndc_y = (height as f32 - 2.0 * y as f32 - 1.0) / height as f32;
            let v = inverse * glam::Vec4::new(ndc_x, ndc_y, hardware[i], 1.0);
            gbuffer.depth[i] = -v.z / v.w;
        }
    }
    let camera = Camera {
        eye,
        target,
        up: Vec3::Y,
        projection: core_projection,
        near,
        far,
        width,
        height,
    };
    let cpu = compute_ao(&gbuffer, &camera, bounding_radius, &params)?;
    let (mut covered, mut within, mut worst) = (0usize, 0usize, 0.0f32);
    for i in 0..gbuffer.len() {
        if gbuffer.is_covered(i) {
            covered += 1;
            let d = (gpu.data[i] - cpu.data[i]).abs();
            worst = worst.max(d);
            within += (d <= 2.0 / 255.0) as usize;
        }
    }
    Ok(Outcome {
        gpu,
        cpu,
        agreement: within as f64 / covered.max(1) as f64,
        worst,
    })
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = Config {
        reverse_z: args.iter().any(|a| a == "--reverse-z"),
        orthographic: args.iter().any(|a| a == "--ortho"),
        infinite_far: args.iter().any(|a| a == "--infinite-far"),
        width: 320,
        height: 240,
    };
    let outcome = run(config)?;
    println!(
        "{config:?}: GPU AO vs CPU kernel: {:.3}% of covered pixels within 2/255 (worst {:.4})",
        outcome.agreement * 100.0,
        outcome.worst
    );
    if let Some(path) = args.iter().position(|a| a == "--output").and_then(|i| args.get(i + 1)) {
        let pixels: Vec<u8> = outcome
            .gpu
            .data
            .iter()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        image::GrayImage::from_raw(config.width, config.height, pixels)
            .expect("size matches")
            .save(path)?;
        println!("wrote {path}");
    }
    if outcome.agreement < 0.999 {
        return Err("the AO pass disagrees with the CPU kernel".into());
    }
    Ok(())
}
