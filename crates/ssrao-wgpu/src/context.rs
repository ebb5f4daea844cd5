//! Adapter and device selection.

use crate::GpuError;

/// Setting this environment variable (to anything) makes [`GpuContext::new`] report that no
/// adapter exists: how tests and users force the CPU fallback on a machine with a GPU.
pub const NO_GPU_ENV: &str = "SSRAO_NO_GPU";

/// Bytes per pixel of the G-buffer's render targets, as WebGPU counts them.
const GBUFFER_BYTES_PER_PIXEL: u32 = 36;

/// A wgpu device and queue, with what ssrao needs to know about the adapter.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Name, backend and driver of the adapter.
    pub adapter_info: wgpu::AdapterInfo,
    /// Whether timestamp queries (per-pass GPU times) are enabled.
    pub timestamps: bool,
}

impl GpuContext {
    /// Opens the highest-performance adapter, with timestamp queries when it supports them.
    pub fn new() -> Result<GpuContext, GpuError> {
        if std::env::var_os(NO_GPU_ENV).is_some() {
            return Err(GpuError::NoAdapter(format!("disabled by {NO_GPU_ENV}")));
        }
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        Self::from_adapter(&adapter)
    }

    /// Creates the device on a given adapter (the viewer picks one compatible with its surface).
    pub fn from_adapter(adapter: &wgpu::Adapter) -> Result<GpuContext, GpuError> {
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let adapter_limits = adapter.limits();
        // Big molecules and 4K frames need more than the WebGPU defaults where the adapter has it.
        // The four G-buffer targets cost 36 bytes per pixel (rgba8unorm counts 8), above
        // WebGPU's default of 32; Vulkan, D3D12 and Apple4+ Metal adapters allow 64 or more.
        if adapter_limits.max_color_attachment_bytes_per_sample < GBUFFER_BYTES_PER_PIXEL {
            return Err(GpuError::Limits(format!(
                "the adapter allows {} bytes of render targets per pixel; the G-buffer needs {GBUFFER_BYTES_PER_PIXEL}",
                adapter_limits.max_color_attachment_bytes_per_sample
            )));
        }
        let limits = wgpu::Limits {
            max_color_attachment_bytes_per_sample: GBUFFER_BYTES_PER_PIXEL,
            max_buffer_size: adapter_limits.max_buffer_size,
            max_storage_buffer_binding_size: adapter_limits.max_storage_buffer_binding_size,
            max_texture_dimension_2d: adapter_limits.max_texture_dimension_2d,
            max_texture_dimension_3d: adapter_limits.max_texture_dimension_3d,
            ..wgpu::Limits::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ssrao"),
            required_features: if timestamps {
                wgpu::Features::TIMESTAMP_QUERY
            } else {
                wgpu::Features::empty()
            },
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(GpuContext {
            device,
            queue,
            adapter_info: adapter.get_info(),
            timestamps,
        })
    }

    /// Whether the adapter is a software rasteriser running on the CPU (llvmpipe, SwiftShader,
    /// WARP).
    pub fn is_software(&self) -> bool {
        self.adapter_info.device_type == wgpu::DeviceType::Cpu
    }

    /// One line naming the adapter, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.adapter_info.name, self.adapter_info.backend, self.adapter_info.device_type
        )
    }
}

/// Runs `f`, turning any wgpu validation or out-of-memory error it raises into an error (wgpu's
/// default is to panic).
#[cfg(feature = "scene")]
pub(crate) fn checked<T>(device: &wgpu::Device, f: impl FnOnce() -> T) -> Result<T, GpuError> {
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let value = f();
    let memory_error = pollster::block_on(memory.pop());
    let validation_error = pollster::block_on(validation.pop());
    match validation_error.or(memory_error) {
        Some(e) => Err(GpuError::Wgpu(e.to_string())),
        None => Ok(value),
    }
}
