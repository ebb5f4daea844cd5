//! The whole frame on the GPU — G-buffer, AO, blur, composite — for `ssrao render --backend gpu`,
//! the benchmark and the viewer, with results read back into the core's CPU types.

use crate::ao_pass::{AoInputs, AoPass, DepthInput};
use crate::gbuffer_pass::{GBufferPass, GBufferTargets, SceneGpu};
use crate::post::{BlurPass, CompositeInputs, CompositePass};
use crate::readback::{map_buffer, read_f32, read_region, read_texture};
use crate::uniforms::ViewInfo;
use crate::vertex_ao::VertexAoPass;
use crate::{GpuContext, GpuError};
use ssrao_core::{AoImage, AoParams, BlurParams, Camera, GBuffer, Outline, Resolution, ShadingMode};
use ssrao_scene::Scene;

/// Where pass 1's data comes from.
#[derive(Clone, Copy)]
pub enum FrameSource<'a> {
    /// Rasterise / ray-cast an uploaded scene on the GPU.
    Scene(&'a SceneGpu),
    /// Upload a CPU G-buffer (ray-cast by `ssrao-trace`, or any renderer's output).
    GBuffer(&'a GBuffer),
}

/// Everything a frame needs besides the geometry and the camera.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// AO parameters.
    pub params: AoParams,
    /// Blur of the AO (radius 0 = none).
    pub blur: BlurParams,
    /// Shading of the composite.
    pub shading: ShadingMode,
    /// Background colour (linear RGB).
    pub background: [f32; 3],
    /// Read positions from the MRT target (true) or unproject them from depth.
    pub stored_positions: bool,
    /// The author's per-vertex variant: AO evaluated at mesh vertices and interpolated
    /// (meshes only; impostors and volumes keep per-pixel AO).
    pub per_vertex: bool,
    /// Surface colours (false: white surfaces, the viewer's colour toggle).
    pub colors: bool,
    /// Silhouette outlines of the composite, in the frame's pixels ([`Outline::NONE`]: none).
    pub outline: Outline,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            params: AoParams::default(),
            blur: BlurParams::default(),
            shading: ShadingMode::AoOnly,
            background: [1.0; 3],
            stored_positions: true,
            per_vertex: false,
            colors: true,
            outline: Outline::NONE,
        }
    }
}

/// GPU time of each pass of one frame, from timestamp queries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimings {
    /// Pass 1 (absent when the G-buffer was uploaded).
    pub gbuffer_ms: Option<f64>,
    /// Pass 2 (the per-vertex variant's evaluation and interpolation included).
    pub ao_ms: f64,
    /// Pass 3, both directions.
    pub blur_ms: f64,
    /// Pass 4.
    pub composite_ms: f64,
}

impl PassTimings {
    /// Sum of the passes.
    pub fn total_ms(&self) -> f64 {
        self.gbuffer_ms.unwrap_or(0.0) + self.ao_ms + self.blur_ms + self.composite_ms
    }
}

/// The frame's results, read back.
pub struct FrameOutput {
    /// Pass 1.
    pub gbuffer: GBuffer,
    /// Pass 2, before the blur.
    pub ao_raw: AoImage,
    /// Pass 3.
    pub ao: AoImage,
    /// Pass 4, linear RGB.
    pub color: Vec<[f32; 3]>,
}

const QUERY_COUNT: u32 = 8;

struct Queries {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
}

/// The four passes, their targets, and the device they run on.
pub struct Renderer {
    /// The device.
    pub ctx: GpuContext,
    gbuffer_pass: GBufferPass,
    ao_pass: AoPass,
    vertex_ao: VertexAoPass,
    blur_pass: BlurPass,
    composite_pass: CompositePass,
    targets: Option<GBufferTargets>,
    queries: Option<Queries>,
    last_was_per_vertex: bool,
}

impl Renderer {
    /// Compiles every pipeline on `ctx`'s device.
    pub fn new(ctx: GpuContext) -> Renderer {
        let device = &ctx.device;
        let gbuffer_pass = GBufferPass::new(device);
        let vertex_ao = VertexAoPass::new(device, &gbuffer_pass);
        let queries = ctx.timestamps.then(|| Queries {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("ssrao timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: QUERY_COUNT,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ssrao timestamps resolve"),
                size: QUERY_COUNT as u64 * 8,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ssrao timestamps readback"),
                size: QUERY_COUNT as u64 * 8,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            }),
        });
        Renderer {
            ao_pass: AoPass::new(device),
            blur_pass: BlurPass::new(device),
            composite_pass: CompositePass::new(device),
            gbuffer_pass,
            vertex_ao,
            targets: None,
            queries,
            last_was_per_vertex: false,
            ctx,
        }
    }

    /// Uploads a scene for [`FrameSource::Scene`].
    pub fn upload(&self, scene: &Scene) -> Result<SceneGpu, GpuError> {
        crate::context::checked(&self.ctx.device, || {
            SceneGpu::upload(&self.ctx.device, &self.ctx.queue, &self.gbuffer_pass, scene)
        })?
    }

    /// Renders one frame and waits for it; returns per-pass GPU times where the adapter has
    /// timestamp queries.
    pub fn render(
        &mut self,
        source: FrameSource<'_>,
        camera: &Camera,
        bounding_radius: f32,
        options: &RenderOptions,
    ) -> Result<Option<PassTimings>, GpuError> {
        options.params.validate().map_err(ssrao_core::AoError::from)?;
        let max = self.ctx.device.limits().max_texture_dimension_2d;
        if camera.width == 0 || camera.height == 0 || camera.width > max || camera.height > max {
            return Err(GpuError::Limits(format!(
                "a {}x{} frame is outside this device's texture limits (1..={max})",
                camera.width, camera.height
            )));
        }
        let device = self.ctx.device.clone();
        let timestamps =
            crate::context::checked(&device, || self.encode_frame(source, camera, bounding_radius, options))??;
        if !timestamps {
            return Ok(None);
        }
        let queries = self.queries.as_ref().expect("timestamps imply queries");
        let bytes = map_buffer(&self.ctx.device, &queries.readback)?;
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let period = self.ctx.queue.get_timestamp_period() as f64 * 1e-6;
        let span = |i: usize| ticks[i + 1].saturating_sub(ticks[i]) as f64 * period;
        Ok(Some(PassTimings {
            gbuffer_ms: matches!(source, FrameSource::Scene(_)).then(|| span(0)),
            ao_ms: span(2),
            blur_ms: span(4),
            composite_ms: span(6),
        }))
    }

    fn encode_frame(
        &mut self,
        source: FrameSource<'_>,
        camera: &Camera,
        bounding_radius: f32,
        options: &RenderOptions,
    ) -> Result<bool, GpuError> {
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let (width, height) = (camera.width, camera.height);
        if self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height)
        {
            self.targets = Some(GBufferTargets::new(device, width, height));
        }
        let targets = self.targets.as_ref().expect("just created");
        let queries = self.queries.as_ref();
        let stamp = |index: u32| queries.map(|q| (&q.set, index));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("ssrao frame"),
        });
        match source {
            FrameSource::Scene(scene) => {
                self.gbuffer_pass
                    .encode(queue, &mut encoder, targets, scene, camera, stamp(0));
            }
            FrameSource::GBuffer(gbuffer) => {
                if gbuffer.width != width || gbuffer.height != height {
                    return Err(ssrao_core::AoError::SizeMismatch {
                        gbuffer_width: gbuffer.width,
                        gbuffer_height: gbuffer.height,
                        camera_width: width,
                        camera_height: height,
                    }
                    .into());
                }
                targets.upload(queue, gbuffer, camera);
            }
        }
        let view = ViewInfo::from_camera(camera);
        let [linear_depth, positions, normals, albedo, _] = &targets.views;
        let inputs = AoInputs {
            depth: DepthInput::Linear(linear_depth),
            normals: Some(normals),
            positions: options.stored_positions.then_some(positions),
            projection: camera.projection_matrix(),
            view,
            bounding_radius,
        };
        let per_vertex_scene = match source {
            FrameSource::Scene(scene) if options.per_vertex => scene.mesh_vertices().map(|_| scene),
            _ => None,
        };
        // The per-vertex variant samples the frame's own G-buffer at each vertex, as the CPU's
        // `vertex_ao` does: it has no half resolution.
        let params = match per_vertex_scene {
            Some(_) => AoParams {
                resolution: Resolution::Full,
                ..options.params
            },
            None => options.params,
        };
        self.ao_pass
            .encode(device, queue, &mut encoder, &inputs, &params, stamp(2))?;
        let ao_view = match per_vertex_scene {
            Some(scene) => {
                self.vertex_ao.encode(
                    device,
                    queue,
                    &mut encoder,
                    &self.gbuffer_pass,
                    targets,
                    scene,
                    &self.ao_pass,
                    camera,
                    self.ao_pass.output_texture().expect("encoded above"),
                )?;
                self.vertex_ao.output_view().expect("encoded above")
            }
            None => self.ao_pass.output_view().expect("encoded above"),
        };
        self.last_was_per_vertex = per_vertex_scene.is_some();
        self.blur_pass.encode(
            device,
            queue,
            &mut encoder,
            linear_depth,
            normals,
            ao_view,
            (width, height),
            &options.blur,
            stamp(4),
        );
        self.composite_pass.encode(
            device,
            queue,
            &mut encoder,
            &CompositeInputs {
                depth: linear_depth,
                positions,
                normals,
                albedo,
                ao: self.blur_pass.output_view().expect("encoded above"),
            },
            &view,
            options.stored_positions,
            options.shading,
            options.colors,
            options.background,
            &options.outline,
            stamp(6),
        );
        if let Some(q) = queries {
            encoder.resolve_query_set(&q.set, 0..QUERY_COUNT, &q.resolve, 0);
            encoder.copy_buffer_to_buffer(&q.resolve, 0, &q.readback, 0, QUERY_COUNT as u64 * 8);
        }
        queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Wgpu(e.to_string()))?;
        Ok(queries.is_some())
    }

    /// Reads back every result of the last [`Renderer::render`].
    pub fn read_frame(&self) -> Result<FrameOutput, GpuError> {
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let targets = self
            .targets
            .as_ref()
            .ok_or_else(|| GpuError::Readback("no frame has been rendered".into()))?;
        let (width, height) = (targets.width, targets.height);
        let gbuffer = targets.read(device, queue)?;
        let raw_texture = if self.last_was_per_vertex {
            self.vertex_ao.output_texture()
        } else {
            self.ao_pass.output_texture()
        };
        let ao_raw = AoImage {
            width,
            height,
            data: read_f32(device, queue, raw_texture.expect("rendered"))?,
        };
        let ao = AoImage {
            width,
            height,
            data: read_f32(device, queue, self.blur_pass.output_texture().expect("rendered"))?,
        };
        let color_bytes = read_texture(
            device,
            queue,
            self.composite_pass.output_texture().expect("rendered"),
            16,
        )?;
        let rgba: Vec<f32> = bytemuck::pod_collect_to_vec(&color_bytes);
        let color = rgba.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect();
        Ok(FrameOutput {
            gbuffer,
            ao_raw,
            ao,
            color,
        })
    }

    /// The per-vertex AO values of the last frame rendered with [`RenderOptions::per_vertex`].
    pub fn read_vertex_ao(&self) -> Result<Vec<f32>, GpuError> {
        self.vertex_ao.read_values(&self.ctx.device, &self.ctx.queue)
    }

    /// Reads back only the final (blurred) AO of the last frame: what `read_frame().ao` holds,
    /// without reading the G-buffer and the composite too.
    pub fn read_ao(&self) -> Result<AoImage, GpuError> {
        let texture = self
            .blur_pass
            .output_texture()
            .ok_or_else(|| GpuError::Readback("no frame has been rendered".into()))?;
        Ok(AoImage {
            width: texture.width(),
            height: texture.height(),
            data: read_f32(&self.ctx.device, &self.ctx.queue, texture)?,
        })
    }

    /// The view-space surface point under pixel `(x, y)` of the last frame, `None` on background
    /// (the viewer's double-click picking).
    pub fn read_position(&self, x: u32, y: u32) -> Result<Option<glam::Vec3>, GpuError> {
        let targets = self
            .targets
            .as_ref()
            .ok_or_else(|| GpuError::Readback("no frame has been rendered".into()))?;
        if x >= targets.width || y >= targets.height {
            return Ok(None);
        }
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let depth: Vec<f32> =
            bytemuck::pod_collect_to_vec(&read_region(device, queue, &targets.linear_depth, 4, (x, y), (1, 1))?);
        if depth[0] <= 0.0 {
            return Ok(None);
        }
        let p: Vec<f32> =
            bytemuck::pod_collect_to_vec(&read_region(device, queue, &targets.position, 16, (x, y), (1, 1))?);
        Ok(Some(glam::Vec3::new(p[0], p[1], p[2])))
    }

    /// The composite of the last frame (linear RGB, `Rgba32Float`), for the viewer to display.
    pub fn color_view(&self) -> Option<&wgpu::TextureView> {
        self.composite_pass.output_view()
    }

    /// The G-buffer targets of the last frame.
    pub fn targets(&self) -> Option<&GBufferTargets> {
        self.targets.as_ref()
    }

    /// The blurred AO of the last frame.
    pub fn ao_view(&self) -> Option<&wgpu::TextureView> {
        self.blur_pass.output_view()
    }
}
