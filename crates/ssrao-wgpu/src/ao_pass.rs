//! Pass 2, the reusable AO pass.

use crate::half_pass::HalfPass;
use crate::uniforms::{ao_uniforms, direction_table, distance_table, estimator_code, LinearizeUniforms, ViewInfo};
use crate::GpuError;
use glam::Mat4;
use ssrao_core::{AoError, AoParams, Estimator, Resolution};
use wgpu::util::DeviceExt;

/// Format of the AO texture: ambient accessibility, 1 = open, 0 = fully occluded.
pub const AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

/// How a hardware depth buffer maps view depth to [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthConvention {
    /// Near plane at 0, far plane (background) at 1.
    Standard,
    /// Near plane at 1, far plane (background) at 0.
    ReverseZ,
}

/// The depth an [`AoPass`] reads.
#[derive(Clone, Copy, Debug)]
pub enum DepthInput<'a> {
    /// An `R32Float` texture of linear view depth (distance along -Z), 0 = background: what
    /// ssrao's own G-buffer pass writes.
    Linear(&'a wgpu::TextureView),
    /// A `Depth32Float` (or other sampleable depth format) texture of hardware depth, as any
    /// renderer's depth pass leaves it; linearised with the inverse projection.
    Hardware {
        /// The depth texture view (depth aspect).
        view: &'a wgpu::TextureView,
        /// Its depth mapping.
        convention: DepthConvention,
    },
}

/// What one AO dispatch reads.
#[derive(Clone, Copy, Debug)]
pub struct AoInputs<'a> {
    /// The depth buffer.
    pub depth: DepthInput<'a>,
    /// View-space unit normals (xyz of any float texture), or `None` to reconstruct them from
    /// depth (`NormalSource::Depth`).
    pub normals: Option<&'a wgpu::TextureView>,
    /// View-space positions (xyz of an `Rgba32Float` texture, the note's MRT path), or `None`
    /// to unproject them from depth.
    pub positions: Option<&'a wgpu::TextureView>,
    /// The projection matrix the depth was rendered with (used to linearise hardware depth).
    pub projection: Mat4,
    /// The viewport and projection extents ([`ViewInfo::from_projection`] of `projection`, or
    /// [`ViewInfo::from_camera`]).
    pub view: ViewInfo,
    /// Radius of the scene's bounding sphere (world units), for `RadiusMode::ObjectFraction`.
    pub bounding_radius: f32,
}

/// What one AO dispatch reads: the frame's or the reduced frame's.
struct AoFrame<'a> {
    depth: &'a wgpu::TextureView,
    normals: Option<&'a wgpu::TextureView>,
    positions: Option<&'a wgpu::TextureView>,
    view: &'a ViewInfo,
    bounding_radius: f32,
}

/// A single-mip 2D texture.
pub(crate) fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// Records one compute dispatch over a `width` x `height` image (8x8 workgroups), with
/// optional timestamps at its start and end.
pub(crate) fn dispatch(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    pipeline: &wgpu::ComputePipeline,
    bind_group: &wgpu::BindGroup,
    (width, height): (u32, u32),
    timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind_group, &[]);
    let (gx, gy) = workgroups(width, height);
    pass.dispatch_workgroups(gx, gy, 1);
}

/// Timestamps at the start (`index`) and end (`index + 1`) of a pass.
pub(crate) fn pass_timestamps(
    timestamps: Option<(&wgpu::QuerySet, u32)>,
) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
    timestamps.map(|(query_set, index)| wgpu::ComputePassTimestampWrites {
        query_set,
        beginning_of_pass_write_index: Some(index),
        end_of_pass_write_index: Some(index + 1),
    })
}

pub(crate) struct Target {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl Target {
    pub fn new(device: &wgpu::Device, label: &str, width: u32, height: u32, format: wgpu::TextureFormat) -> Target {
        let texture = texture_2d(
            device,
            label,
            (width, height),
            format,
            wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
        );
        let view = texture.create_view(&Default::default());
        Target { texture, view }
    }

    /// Keeps `slot` at the given size and format, recreating it only when they change.
    pub fn ensure<'a>(
        slot: &'a mut Option<Target>,
        device: &wgpu::Device,
        label: &str,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> &'a Target {
        let stale = slot
            .as_ref()
            .is_none_or(|t| t.texture.width() != width || t.texture.height() != height);
        if stale {
            *slot = Some(Target::new(device, label, width, height, format));
        }
        slot.as_ref().expect("just created")
    }
}

pub(crate) fn shader(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

pub(crate) fn compute_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::ComputePipeline {
    compute_pipeline_with(device, label, module, &[Some(layout)], "main", &[])
}

/// A compute pipeline of `module`'s `entry_point` over bind groups `layouts`, with the
/// pipeline-overridable `constants`.
pub(crate) fn compute_pipeline_with(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layouts: &[Option<&wgpu::BindGroupLayout>],
    entry_point: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: layouts,
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        module,
        entry_point: Some(entry_point),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        cache: None,
    })
}

/// The value of the AO shaders' pipeline constant `ESTIMATOR` for `estimator`.
pub(crate) fn estimator_constant(estimator: Estimator) -> [(&'static str, f64); 1] {
    [("ESTIMATOR", f64::from(estimator_code(estimator)))]
}

pub(crate) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(crate) fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

pub(crate) fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(crate) fn storage_texture_entry(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        count: None,
    }
}

pub(crate) fn workgroups(width: u32, height: u32) -> (u32, u32) {
    (width.div_ceil(8), height.div_ceil(8))
}

/// The AO kernel as a compute pass, reusable by any wgpu application: it reads a depth buffer
/// (and, when given, normals and positions) and writes an [`AO_FORMAT`] texture of the
/// viewport's size, which it owns and keeps between frames.
///
/// ```no_run
/// # fn frame(device: &wgpu::Device, queue: &wgpu::Queue, depth: &wgpu::TextureView, projection: glam::Mat4) {
/// use ssrao_wgpu::{AoInputs, AoPass, DepthConvention, DepthInput, ViewInfo};
/// let mut pass = AoPass::new(device);
/// let mut encoder = device.create_command_encoder(&Default::default());
/// let inputs = AoInputs {
///     depth: DepthInput::Hardware { view: depth, convention: DepthConvention::Standard },
///     normals: None,
///     positions: None,
///     projection,
///     view: ViewInfo::from_projection(&projection, 1280, 720),
///     bounding_radius: 10.0,
/// };
/// pass.encode(device, queue, &mut encoder, &inputs, &ssrao_core::AoParams::default(), None).unwrap();
/// queue.submit([encoder.finish()]);
/// let ao: &wgpu::TextureView = pass.output_view().unwrap();
/// # }
/// ```
pub struct AoPass {
    /// One pipeline per estimator (`ESTIMATOR`), built on first use.
    pipelines: [Option<wgpu::ComputePipeline>; 3],
    pub(crate) layout: wgpu::BindGroupLayout,
    pub(crate) module: wgpu::ShaderModule,
    linearize_pipeline: wgpu::ComputePipeline,
    linearize_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    linearize_uniforms: wgpu::Buffer,
    tables: Option<(AoParams, wgpu::Buffer, wgpu::Buffer)>,
    output: Option<Target>,
    linear_depth: Option<Target>,
    /// Half resolution's reduced frame and upsample, made on first use.
    half: Option<HalfPass>,
    /// The reduced frame's AO.
    half_output: Option<Target>,
    placeholder: Target,
    /// The bind group and the estimator of the last encode (the per-vertex variant reuses
    /// them).
    pub(crate) last_bind_group: Option<(wgpu::BindGroup, Estimator)>,
}

impl AoPass {
    /// Compiles the shaders and creates the pass's buffers.
    pub fn new(device: &wgpu::Device) -> AoPass {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao ao"),
            entries: &[
                uniform_entry(0),
                texture_entry(1),
                texture_entry(2),
                texture_entry(3),
                storage_entry(4),
                storage_entry(5),
                storage_texture_entry(6, AO_FORMAT),
            ],
        });
        let module = shader(device, "ssrao ao", &crate::shaders::ao());
        let linearize_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao linearize"),
            entries: &[
                uniform_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                storage_texture_entry(2, wgpu::TextureFormat::R32Float),
            ],
        });
        let linearize_module = shader(device, "ssrao linearize", &crate::shaders::linearize());
        let linearize_pipeline = compute_pipeline(device, "ssrao linearize", &linearize_module, &linearize_layout);
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ssrao ao uniforms"),
            size: std::mem::size_of::<crate::uniforms::AoUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let linearize_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ssrao linearize uniforms"),
            size: std::mem::size_of::<LinearizeUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        AoPass {
            pipelines: Default::default(),
            layout,
            module,
            linearize_pipeline,
            linearize_layout,
            uniforms,
            linearize_uniforms,
            tables: None,
            output: None,
            linear_depth: None,
            half: None,
            half_output: None,
            last_bind_group: None,
            placeholder: Target::new(device, "ssrao placeholder", 1, 1, wgpu::TextureFormat::Rgba32Float),
        }
    }

    /// Records the AO dispatch (preceded by depth linearisation for [`DepthInput::Hardware`]).
    /// `timestamps` = (query set, first index) records the AO dispatch's start and end there.
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &AoInputs<'_>,
        params: &AoParams,
        timestamps: Option<(&wgpu::QuerySet, u32)>,
    ) -> Result<(), GpuError> {
        params.validate().map_err(AoError::from)?;
        if !(inputs.bounding_radius.is_finite() && inputs.bounding_radius > 0.0) {
            return Err(AoError::BoundingRadius(inputs.bounding_radius).into());
        }
        let (width, height) = (inputs.view.width, inputs.view.height);
        // The clamp of this frame's height, as the CPU kernel resolves it (half resolution
        // resolves it for the reduced frame).
        let params = &match params.resolution {
            Resolution::Full => params.with_clamp_for(height),
            Resolution::Half => *params,
        };
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(GpuError::Limits(format!(
                "a {width}x{height} frame is outside this device's texture limits (1..={max})"
            )));
        }
        let depth_view = match inputs.depth {
            DepthInput::Linear(view) => view.clone(),
            DepthInput::Hardware { view, convention } => {
                let target = Target::ensure(
                    &mut self.linear_depth,
                    device,
                    "ssrao linear depth",
                    width,
                    height,
                    wgpu::TextureFormat::R32Float,
                );
                let uniforms = LinearizeUniforms {
                    inverse_projection: inputs.projection.inverse().to_cols_array_2d(),
                    width,
                    height,
                    background_depth: match convention {
                        DepthConvention::Standard => 1.0,
                        DepthConvention::ReverseZ => 0.0,
                    },
                    _pad0: 0,
                };
                queue.write_buffer(&self.linearize_uniforms, 0, bytemuck::bytes_of(&uniforms));
                let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("ssrao linearize"),
                    layout: &self.linearize_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: self.linearize_uniforms.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::TextureView(&target.view),
                        },
                    ],
                });
                dispatch(
                    encoder,
                    "ssrao linearize",
                    &self.linearize_pipeline,
                    &bind_group,
                    (width, height),
                    None,
                );
                target.view.clone()
            }
        };
        match params.resolution {
            Resolution::Full => {
                let output = Target::ensure(&mut self.output, device, "ssrao ao", width, height, AO_FORMAT)
                    .view
                    .clone();
                let frame = AoFrame {
                    depth: &depth_view,
                    normals: inputs.normals,
                    positions: inputs.positions,
                    view: &inputs.view,
                    bounding_radius: inputs.bounding_radius,
                };
                self.encode_frame(
                    device,
                    queue,
                    encoder,
                    &frame,
                    params,
                    &output,
                    pass_timestamps(timestamps),
                )
            }
            Resolution::Half => {
                let placeholder = self.placeholder.view.clone();
                let half = self.half.get_or_insert_with(|| HalfPass::new(device));
                let reduced = half.reduce(
                    device,
                    queue,
                    encoder,
                    &depth_view,
                    inputs.normals,
                    &placeholder,
                    &inputs.view,
                    timestamps.map(|(set, index)| (set, index, true)),
                );
                let reduced_params = params.for_half_resolution(height);
                let half_output = Target::ensure(
                    &mut self.half_output,
                    device,
                    "ssrao ao half",
                    reduced.view.width,
                    reduced.view.height,
                    AO_FORMAT,
                )
                .view
                .clone();
                let frame = AoFrame {
                    depth: &reduced.depth,
                    normals: inputs.normals.map(|_| &reduced.kept),
                    positions: None,
                    view: &reduced.view,
                    bounding_radius: inputs.bounding_radius,
                };
                self.encode_frame(device, queue, encoder, &frame, &reduced_params, &half_output, None)?;
                let output = Target::ensure(&mut self.output, device, "ssrao ao", width, height, AO_FORMAT)
                    .view
                    .clone();
                let half = self.half.as_ref().expect("made above");
                half.expand(
                    device,
                    encoder,
                    &depth_view,
                    inputs.normals.unwrap_or(&placeholder),
                    &reduced,
                    &half_output,
                    &output,
                    (width, height),
                    timestamps.map(|(set, index)| (set, index + 1, false)),
                );
                Ok(())
            }
        }
    }

    /// Records the AO dispatch of one frame (the full one, or the reduced frame of half
    /// resolution) into `output`, with `params` already made absolute for it.
    #[allow(clippy::too_many_arguments)]
    fn encode_frame(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &AoFrame<'_>,
        params: &AoParams,
        output: &wgpu::TextureView,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> Result<(), GpuError> {
        if self.tables.as_ref().is_none_or(|(cached, _, _)| cached != params) {
            // One row of sample distances per direction set and quarter pixel of the clamp: a
            // lifted clamp with many steps can outgrow what one storage binding may hold.
            let distance_bytes = crate::uniforms::distance_table_bytes(params);
            let binding_limit = device.limits().max_storage_buffer_binding_size;
            if distance_bytes > binding_limit {
                return Err(GpuError::Limits(format!(
                    "the sample distances for a pixel-radius clamp of {} px with {} steps take {} MB, more than \
                     this device's storage-buffer limit of {} MB: lower max_radius_px (--max-radius-px) or \
                     the steps, or use the CPU",
                    params.max_radius_px,
                    params.steps,
                    distance_bytes.div_ceil(1 << 20),
                    binding_limit >> 20
                )));
            }
            let directions = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao directions"),
                contents: bytemuck::cast_slice(&direction_table(params)),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let distances = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao distances"),
                contents: bytemuck::cast_slice(&distance_table(params)),
                usage: wgpu::BufferUsages::STORAGE,
            });
            self.tables = Some((*params, directions, distances));
        }
        let uniforms = ao_uniforms(
            params,
            frame.view,
            frame.bounding_radius,
            frame.positions.is_some(),
            frame.normals.is_none(),
        );
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let (_, directions, distances) = self.tables.as_ref().expect("tables are built above");
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao ao"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(frame.depth),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(frame.positions.unwrap_or(&self.placeholder.view)),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(frame.normals.unwrap_or(&self.placeholder.view)),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: directions.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: distances.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::TextureView(output),
                },
            ],
        });
        let pipeline = self.pipeline(device, params.estimator);
        dispatch(
            encoder,
            "ssrao ao",
            pipeline,
            &bind_group,
            (frame.view.width, frame.view.height),
            timestamp_writes,
        );
        self.last_bind_group = Some((bind_group, params.estimator));
        Ok(())
    }

    /// The AO pipeline of `estimator` (built on first use).
    fn pipeline(&mut self, device: &wgpu::Device, estimator: Estimator) -> &wgpu::ComputePipeline {
        let (layout, module) = (&self.layout, &self.module);
        self.pipelines[estimator_code(estimator) as usize].get_or_insert_with(|| {
            compute_pipeline_with(
                device,
                "ssrao ao",
                module,
                &[Some(layout)],
                "main",
                &estimator_constant(estimator),
            )
        })
    }

    /// The AO texture of the last [`AoPass::encode`].
    pub fn output_texture(&self) -> Option<&wgpu::Texture> {
        self.output.as_ref().map(|t| &t.texture)
    }

    /// A view of the AO texture of the last [`AoPass::encode`].
    pub fn output_view(&self) -> Option<&wgpu::TextureView> {
        self.output.as_ref().map(|t| &t.view)
    }

    /// The linear depth the last encode made from hardware depth (for the blur, which needs it).
    pub fn linear_depth_view(&self) -> Option<&wgpu::TextureView> {
        self.linear_depth.as_ref().map(|t| &t.view)
    }

    /// The texture of [`AoPass::linear_depth_view`].
    pub fn linear_depth_texture(&self) -> Option<&wgpu::Texture> {
        self.linear_depth.as_ref().map(|t| &t.texture)
    }
}
