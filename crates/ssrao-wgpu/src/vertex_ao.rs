//! The author's per-vertex variant: AO evaluated at mesh vertices from the screen-space buffers
//! (the same kernel, the vertex as the shaded point), then interpolated across triangles.

use crate::ao_pass::{AoPass, Target, AO_FORMAT};
use crate::gbuffer_pass::{GBufferPass, GBufferTargets, SceneGpu, DEPTH_FORMAT};
use crate::readback::map_buffer;
use crate::uniforms::{estimator_code, VertexFrame};
use crate::GpuError;
use ssrao_core::Camera;

/// Pipelines and buffers of the per-vertex variant.
pub struct VertexAoPass {
    /// The evaluation pipeline of each estimator (`ESTIMATOR`), built on first use.
    evaluate: [Option<wgpu::ComputePipeline>; 3],
    evaluate_layout: wgpu::BindGroupLayout,
    raster: wgpu::RenderPipeline,
    raster_layout: wgpu::BindGroupLayout,
    frame: wgpu::Buffer,
    values: Option<wgpu::Buffer>,
    output: Option<Target>,
    camera: Option<Camera>,
}

impl VertexAoPass {
    /// Compiles the interpolation pipeline (the evaluation pipeline is built on first use, from
    /// the AO pass's shader module).
    pub fn new(device: &wgpu::Device, gbuffer: &GBufferPass) -> VertexAoPass {
        let storage = |binding: u32, read_only: bool, visibility: wgpu::ShaderStages| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let evaluate_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao vertex ao"),
            entries: &[
                crate::ao_pass::uniform_entry(0),
                storage(1, true, wgpu::ShaderStages::COMPUTE),
                storage(2, false, wgpu::ShaderStages::COMPUTE),
            ],
        });
        let raster_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao vertex ao raster"),
            entries: &[storage(0, true, wgpu::ShaderStages::VERTEX)],
        });
        let module = crate::ao_pass::shader(device, "ssrao vertex ao raster", &crate::shaders::vertex_ao_raster());
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ssrao vertex ao raster"),
            bind_group_layouts: &[Some(&gbuffer.frame_layout), Some(&raster_layout)],
            immediate_size: 0,
        });
        let raster = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ssrao vertex ao raster"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 36,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                })],
            },
            primitive: Default::default(),
            // Only where the mesh is what pass 1 kept: the same depth, tested for equality.
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Equal),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: AO_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        VertexAoPass {
            evaluate: Default::default(),
            evaluate_layout,
            raster,
            raster_layout,
            frame: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ssrao vertex frame"),
                size: std::mem::size_of::<VertexFrame>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            values: None,
            output: None,
            camera: None,
        }
    }

    /// Records the evaluation at every vertex (after `ao_pass` has encoded this frame) and the
    /// interpolation over the mesh's pixels of `per_pixel_ao`, which covers everything else.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        gbuffer_pass: &GBufferPass,
        targets: &GBufferTargets,
        scene: &SceneGpu,
        ao_pass: &AoPass,
        camera: &Camera,
        per_pixel_ao: &wgpu::Texture,
    ) -> Result<(), GpuError> {
        let (Some((vertices, vertex_count)), Some((indices, index_count))) =
            (scene.mesh_vertices(), scene.mesh_indices())
        else {
            return Ok(());
        };
        let (ao_group, estimator) = ao_pass
            .last_bind_group
            .as_ref()
            .ok_or_else(|| GpuError::Wgpu("the AO pass must be encoded before the per-vertex variant".into()))?;
        let evaluate_layout = &self.evaluate_layout;
        let evaluate = self.evaluate[estimator_code(*estimator) as usize].get_or_insert_with(|| {
            crate::ao_pass::compute_pipeline_with(
                device,
                "ssrao vertex ao",
                &ao_pass.module,
                &[Some(&ao_pass.layout), Some(evaluate_layout)],
                "vertex_main",
                &crate::ao_pass::estimator_constant(*estimator),
            )
        });
        let frame = VertexFrame {
            view: camera.view_matrix().to_cols_array_2d(),
            proj: camera.projection_matrix().to_cols_array_2d(),
            vertex_count,
            near: camera.near,
            far: camera.far,
            _pad0: 0,
        };
        queue.write_buffer(&self.frame, 0, bytemuck::bytes_of(&frame));
        let size = vertex_count as u64 * 4;
        if self.values.as_ref().is_none_or(|b| b.size() != size) {
            self.values = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ssrao vertex ao values"),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }));
        }
        let values = self.values.as_ref().expect("just created");
        let evaluate_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao vertex ao"),
            layout: &self.evaluate_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.frame.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: vertices.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: values.as_entire_binding(),
                },
            ],
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("ssrao vertex ao"),
                timestamp_writes: None,
            });
            pass.set_pipeline(evaluate);
            pass.set_bind_group(0, ao_group, &[]);
            pass.set_bind_group(1, &evaluate_group, &[]);
            pass.dispatch_workgroups(vertex_count.div_ceil(64), 1, 1);
        }
        let (width, height) = (targets.width, targets.height);
        let stale = self
            .output
            .as_ref()
            .is_none_or(|t| t.texture.width() != width || t.texture.height() != height);
        if stale {
            let texture = crate::ao_pass::texture_2d(
                device,
                "ssrao vertex ao image",
                (width, height),
                AO_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
            );
            let view = texture.create_view(&Default::default());
            self.output = Some(Target { texture, view });
        }
        let output = self.output.as_ref().expect("just created");
        encoder.copy_texture_to_texture(
            per_pixel_ao.as_image_copy(),
            output.texture.as_image_copy(),
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        let raster_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao vertex ao raster"),
            layout: &self.raster_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: values.as_entire_binding(),
            }],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ssrao vertex ao raster"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &output.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.views[4],
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.raster);
        pass.set_bind_group(0, gbuffer_pass.frame_group(), &[]);
        pass.set_bind_group(1, &raster_group, &[]);
        pass.set_vertex_buffer(0, vertices.slice(..));
        pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..index_count, 0, 0..1);
        drop(pass);
        self.camera = Some(*camera);
        Ok(())
    }

    /// The AO image of the last encode (per-vertex on meshes, per-pixel elsewhere).
    pub fn output_texture(&self) -> Option<&wgpu::Texture> {
        self.output.as_ref().map(|t| &t.texture)
    }

    /// A view of [`VertexAoPass::output_texture`].
    pub fn output_view(&self) -> Option<&wgpu::TextureView> {
        self.output.as_ref().map(|t| &t.view)
    }

    /// The per-vertex AO values of the last encode, read back.
    pub fn read_values(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<f32>, GpuError> {
        let values = self
            .values
            .as_ref()
            .ok_or_else(|| GpuError::Readback("the per-vertex variant has not run".into()))?;
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ssrao vertex ao readback"),
            size: values.size(),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(values, 0, &staging, 0, values.size());
        queue.submit([encoder.finish()]);
        Ok(bytemuck::pod_collect_to_vec(&map_buffer(device, &staging)?))
    }
}
