//! Passes 3 and 4: edge-aware blur and composite.

use crate::ao_pass::{
    compute_pipeline, compute_pipeline_with, dispatch, pass_timestamps, shader, storage_texture_entry, texture_entry,
    uniform_entry, Target, AO_FORMAT,
};
use crate::uniforms::{BlurUniforms, CompositeUniforms, ViewInfo};
use ssrao_core::{BlurParams, Outline, ShadingMode};

fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn entries<'a>(buffer: &'a wgpu::Buffer, views: &[&'a wgpu::TextureView]) -> Vec<wgpu::BindGroupEntry<'a>> {
    let mut out = vec![wgpu::BindGroupEntry {
        binding: 0,
        resource: buffer.as_entire_binding(),
    }];
    for (i, view) in views.iter().enumerate() {
        out.push(wgpu::BindGroupEntry {
            binding: i as u32 + 1,
            resource: wgpu::BindingResource::TextureView(view),
        });
    }
    out
}

/// Pass 3: the edge-aware separable blur ([`ssrao_core::blur_ao`]), horizontal then vertical.
pub struct BlurPass {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: [wgpu::Buffer; 2],
    intermediate: Option<Target>,
    output: Option<Target>,
}

impl BlurPass {
    /// Compiles the shader.
    pub fn new(device: &wgpu::Device) -> BlurPass {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao blur"),
            entries: &[
                uniform_entry(0),
                texture_entry(1),
                texture_entry(2),
                texture_entry(3),
                storage_texture_entry(4, AO_FORMAT),
            ],
        });
        let module = shader(device, "ssrao blur", &crate::shaders::blur());
        BlurPass {
            pipeline: compute_pipeline(device, "ssrao blur", &module, &layout),
            layout,
            uniforms: [0, 1]
                .map(|_| uniform_buffer(device, "ssrao blur uniforms", std::mem::size_of::<BlurUniforms>())),
            intermediate: None,
            output: None,
        }
    }

    /// Records both blur directions over `ao` (linear depth and normals from the G-buffer);
    /// the result is [`BlurPass::output_view`]. `timestamps` = (query set, first index) records
    /// the start of the first dispatch and the end of the second.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        normals: &wgpu::TextureView,
        ao: &wgpu::TextureView,
        (width, height): (u32, u32),
        params: &BlurParams,
        timestamps: Option<(&wgpu::QuerySet, u32)>,
    ) {
        Target::ensure(&mut self.intermediate, device, "ssrao blur h", width, height, AO_FORMAT);
        Target::ensure(&mut self.output, device, "ssrao blur", width, height, AO_FORMAT);
        let (intermediate, output) = (self.intermediate.as_ref().unwrap(), self.output.as_ref().unwrap());
        for (direction, (source, destination)) in [(ao, &intermediate.view), (&intermediate.view, &output.view)]
            .into_iter()
            .enumerate()
        {
            let uniforms = BlurUniforms {
                width,
                height,
                radius: params.radius,
                horizontal: (direction == 0) as u32,
                depth_sigma: params.depth_sigma,
                normal_power: params.normal_power,
                _pad0: 0,
                _pad1: 0,
            };
            queue.write_buffer(&self.uniforms[direction], 0, bytemuck::bytes_of(&uniforms));
            let mut group = entries(&self.uniforms[direction], &[depth, normals, source]);
            group.push(wgpu::BindGroupEntry {
                binding: 4,
                resource: wgpu::BindingResource::TextureView(destination),
            });
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("ssrao blur"),
                layout: &self.layout,
                entries: &group,
            });
            let writes = timestamps.map(|(query_set, index)| wgpu::ComputePassTimestampWrites {
                query_set,
                beginning_of_pass_write_index: (direction == 0).then_some(index),
                end_of_pass_write_index: (direction == 1).then_some(index + 1),
            });
            dispatch(
                encoder,
                "ssrao blur",
                &self.pipeline,
                &bind_group,
                (width, height),
                writes,
            );
        }
    }

    /// The blurred AO texture.
    pub fn output_texture(&self) -> Option<&wgpu::Texture> {
        self.output.as_ref().map(|t| &t.texture)
    }

    /// A view of the blurred AO texture.
    pub fn output_view(&self) -> Option<&wgpu::TextureView> {
        self.output.as_ref().map(|t| &t.view)
    }
}

/// Format of the composite's output: linear RGB (the host or a later pass encodes it).
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// Pass 4: shading x AO ([`ssrao_core::composite`]) into a linear-RGB texture.
pub struct CompositePass {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    /// The outlines' first half (`outline_rows_main`: each row's deepest depth near a pixel).
    rows_pipeline: wgpu::ComputePipeline,
    rows_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    output: Option<Target>,
    /// The rows' maxima, made while outlines are on.
    rows: Option<Target>,
}

/// The G-buffer and AO views the composite reads.
pub struct CompositeInputs<'a> {
    /// Linear depth.
    pub depth: &'a wgpu::TextureView,
    /// View-space positions.
    pub positions: &'a wgpu::TextureView,
    /// View-space normals.
    pub normals: &'a wgpu::TextureView,
    /// Albedo.
    pub albedo: &'a wgpu::TextureView,
    /// AO.
    pub ao: &'a wgpu::TextureView,
}

impl CompositePass {
    /// Compiles the shader.
    pub fn new(device: &wgpu::Device) -> CompositePass {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao composite"),
            entries: &[
                uniform_entry(0),
                texture_entry(1),
                texture_entry(2),
                texture_entry(3),
                texture_entry(4),
                texture_entry(5),
                storage_texture_entry(6, COLOR_FORMAT),
                texture_entry(7),
            ],
        });
        let rows_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao outline rows"),
            entries: &[
                uniform_entry(0),
                texture_entry(1),
                storage_texture_entry(8, wgpu::TextureFormat::R32Float),
            ],
        });
        let module = shader(device, "ssrao composite", &crate::shaders::composite());
        CompositePass {
            pipeline: compute_pipeline(device, "ssrao composite", &module, &layout),
            layout,
            rows_pipeline: compute_pipeline_with(
                device,
                "ssrao outline rows",
                &module,
                &[Some(&rows_layout)],
                "outline_rows_main",
                &[],
            ),
            rows_layout,
            uniforms: uniform_buffer(
                device,
                "ssrao composite uniforms",
                std::mem::size_of::<CompositeUniforms>(),
            ),
            output: None,
            rows: None,
        }
    }

    /// Records the composite. `stored_positions` selects the MRT positions over unprojection;
    /// `colors` false shades white surfaces; `outline` draws silhouettes.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &CompositeInputs<'_>,
        view: &ViewInfo,
        stored_positions: bool,
        mode: ShadingMode,
        colors: bool,
        background: [f32; 3],
        outline: &Outline,
        timestamps: Option<(&wgpu::QuerySet, u32)>,
    ) {
        let probe = match mode {
            ShadingMode::SphericalHarmonics(probe) => Some(probe),
            ShadingMode::AoOnly | ShadingMode::Flat | ShadingMode::Lambert => None,
        };
        let uniforms = CompositeUniforms {
            width: view.width,
            height: view.height,
            perspective: view.perspective as u32,
            mode: crate::uniforms::shading_code(mode),
            stored_positions: stored_positions as u32,
            half_x: view.half_x,
            half_y: view.half_y,
            probe_scale: probe.map_or(1.0, |p| p.scale),
            albedo_on: colors as u32,
            outline_width: outline.width_px.min(ssrao_core::outline::MAX_OUTLINE_WIDTH_PX),
            outline_jump: outline.depth_jump,
            _pad0: 0,
            background: [background[0], background[1], background[2], 1.0],
            probe: std::array::from_fn(|i| {
                probe.map_or([0.0; 4], |p| {
                    let c = p.coefficients[i];
                    [c[0], c[1], c[2], 0.0]
                })
            }),
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let output = Target::ensure(
            &mut self.output,
            device,
            "ssrao color",
            view.width,
            view.height,
            COLOR_FORMAT,
        );
        // Without outlines `main` reads no rows: the depth stands in for them, unread.
        let rows_view = if outline.is_on() {
            let rows = Target::ensure(
                &mut self.rows,
                device,
                "ssrao outline rows",
                view.width,
                view.height,
                wgpu::TextureFormat::R32Float,
            );
            let rows_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("ssrao outline rows"),
                layout: &self.rows_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: self.uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(inputs.depth),
                    },
                    wgpu::BindGroupEntry {
                        binding: 8,
                        resource: wgpu::BindingResource::TextureView(&rows.view),
                    },
                ],
            });
            dispatch(
                encoder,
                "ssrao outline rows",
                &self.rows_pipeline,
                &rows_group,
                (view.width, view.height),
                None,
            );
            &rows.view
        } else {
            inputs.depth
        };
        let mut group = entries(
            &self.uniforms,
            &[inputs.depth, inputs.positions, inputs.normals, inputs.albedo, inputs.ao],
        );
        group.push(wgpu::BindGroupEntry {
            binding: 6,
            resource: wgpu::BindingResource::TextureView(&output.view),
        });
        group.push(wgpu::BindGroupEntry {
            binding: 7,
            resource: wgpu::BindingResource::TextureView(rows_view),
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao composite"),
            layout: &self.layout,
            entries: &group,
        });
        dispatch(
            encoder,
            "ssrao composite",
            &self.pipeline,
            &bind_group,
            (view.width, view.height),
            pass_timestamps(timestamps),
        );
    }

    /// The linear-RGB output texture.
    pub fn output_texture(&self) -> Option<&wgpu::Texture> {
        self.output.as_ref().map(|t| &t.texture)
    }

    /// A view of the output.
    pub fn output_view(&self) -> Option<&wgpu::TextureView> {
        self.output.as_ref().map(|t| &t.view)
    }
}
