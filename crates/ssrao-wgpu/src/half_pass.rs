//! Half-resolution AO on the GPU: the reduced frame before the AO dispatch and the depth-aware
//! upsample after it (`shaders/ao/half.wgsl`, twin of `ssrao_core::kernel::half`). [`crate::AoPass`]
//! runs them when the parameters ask for [`ssrao_core::Resolution::Half`].

use crate::ao_pass::{
    compute_pipeline_with, dispatch, shader, storage_texture_entry, texture_entry, uniform_entry, Target,
};
use crate::uniforms::{HalfUniforms, ViewInfo};
use ssrao_core::kernel::half::half_side;

/// The reduced frame of one encode.
pub(crate) struct Reduced {
    /// Linear depth, 0 = background.
    pub depth: wgpu::TextureView,
    /// The kept normal (xyz).
    pub kept: wgpu::TextureView,
    /// The reduced frame's view: pixels twice as large, centred on the frame's axis.
    pub view: ViewInfo,
}

/// Pipelines, uniforms and textures of the reduced frame and the upsample.
pub(crate) struct HalfPass {
    downsample: wgpu::ComputePipeline,
    downsample_layout: wgpu::BindGroupLayout,
    upsample: wgpu::ComputePipeline,
    upsample_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    depth: Option<Target>,
    kept: Option<Target>,
}

/// Timestamps of the half-resolution passes: the query set, the index, and whether it is the
/// start of the first pass (true) or the end of the last.
pub(crate) type HalfTimestamp<'a> = (&'a wgpu::QuerySet, u32, bool);

/// A texture binding.
fn entry(binding: u32, view: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::TextureView(view),
    }
}

fn timestamp_writes(timestamp: Option<HalfTimestamp<'_>>) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
    timestamp.map(|(query_set, index, start)| wgpu::ComputePassTimestampWrites {
        query_set,
        beginning_of_pass_write_index: start.then_some(index),
        end_of_pass_write_index: (!start).then_some(index),
    })
}

/// The reduced frame's view of `view`, as `ssrao_core::kernel::half::half_camera` makes it.
pub(crate) fn half_view(view: &ViewInfo) -> ViewInfo {
    let (width, height) = (half_side(view.width), half_side(view.height));
    ViewInfo {
        width,
        height,
        perspective: view.perspective,
        half_x: view.half_x * (2 * width) as f32 / view.width as f32,
        half_y: view.half_y * (2 * height) as f32 / view.height as f32,
    }
}

impl HalfPass {
    /// Compiles the two entry points.
    pub fn new(device: &wgpu::Device) -> HalfPass {
        let module = shader(device, "ssrao half", &crate::shaders::half());
        let downsample_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao half downsample"),
            entries: &[
                uniform_entry(0),
                texture_entry(1),
                texture_entry(2),
                storage_texture_entry(6, wgpu::TextureFormat::R32Float),
                storage_texture_entry(7, wgpu::TextureFormat::Rgba32Float),
            ],
        });
        let upsample_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao half upsample"),
            entries: &[
                uniform_entry(0),
                texture_entry(1),
                texture_entry(2),
                texture_entry(3),
                texture_entry(4),
                texture_entry(5),
                storage_texture_entry(8, wgpu::TextureFormat::R32Float),
            ],
        });
        let downsample = compute_pipeline_with(
            device,
            "ssrao half downsample",
            &module,
            &[Some(&downsample_layout)],
            "downsample_main",
            &[],
        );
        let upsample = compute_pipeline_with(
            device,
            "ssrao half upsample",
            &module,
            &[Some(&upsample_layout)],
            "upsample_main",
            &[],
        );
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ssrao half uniforms"),
            size: std::mem::size_of::<HalfUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        HalfPass {
            downsample,
            downsample_layout,
            upsample,
            upsample_layout,
            uniforms,
            depth: None,
            kept: None,
        }
    }

    /// Records the reduced frame of the frame `view` (linear `depth`, `normals` if any;
    /// `placeholder` binds where there are none).
    #[allow(clippy::too_many_arguments)]
    pub fn reduce(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        normals: Option<&wgpu::TextureView>,
        placeholder: &wgpu::TextureView,
        view: &ViewInfo,
        timestamp: Option<HalfTimestamp<'_>>,
    ) -> Reduced {
        let reduced = half_view(view);
        let uniforms = HalfUniforms {
            full_width: view.width,
            full_height: view.height,
            half_width: reduced.width,
            half_height: reduced.height,
            perspective: u32::from(view.perspective),
            has_normals: u32::from(normals.is_some()),
            _pad0: 0,
            _pad1: 0,
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let (width, height) = (reduced.width, reduced.height);
        let depth_out = Target::ensure(
            &mut self.depth,
            device,
            "ssrao half depth",
            width,
            height,
            wgpu::TextureFormat::R32Float,
        )
        .view
        .clone();
        let kept_out = Target::ensure(
            &mut self.kept,
            device,
            "ssrao half kept",
            width,
            height,
            wgpu::TextureFormat::Rgba32Float,
        )
        .view
        .clone();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao half downsample"),
            layout: &self.downsample_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniforms.as_entire_binding(),
                },
                entry(1, depth),
                entry(2, normals.unwrap_or(placeholder)),
                entry(6, &depth_out),
                entry(7, &kept_out),
            ],
        });
        dispatch(
            encoder,
            "ssrao half downsample",
            &self.downsample,
            &bind_group,
            (width, height),
            timestamp_writes(timestamp),
        );
        Reduced {
            depth: depth_out,
            kept: kept_out,
            view: reduced,
        }
    }

    /// Records the upsample of the reduced frame's AO `half_ao` to every pixel of the frame of
    /// linear `depth` (and `normals`, or the placeholder the reduced frame was made with) into
    /// `output`.
    #[allow(clippy::too_many_arguments)]
    pub fn expand(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        normals: &wgpu::TextureView,
        reduced: &Reduced,
        half_ao: &wgpu::TextureView,
        output: &wgpu::TextureView,
        frame_size: (u32, u32),
        timestamp: Option<HalfTimestamp<'_>>,
    ) {
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao half upsample"),
            layout: &self.upsample_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniforms.as_entire_binding(),
                },
                entry(1, depth),
                entry(2, normals),
                entry(3, &reduced.depth),
                entry(4, &reduced.kept),
                entry(5, half_ao),
                entry(8, output),
            ],
        });
        dispatch(
            encoder,
            "ssrao half upsample",
            &self.upsample,
            &bind_group,
            frame_size,
            timestamp_writes(timestamp),
        );
    }
}
