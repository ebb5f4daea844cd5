//! The window's device and surface set-up: the GPU context, the renderer, egui and the display pass.

use super::*;

impl Viewer {
    pub(super) fn create_gfx(&mut self, event_loop: &ActiveEventLoop) -> Result<Gfx, CliError> {
        let attributes = Window::default_attributes()
            .with_title("ssrao")
            .with_inner_size(winit::dpi::PhysicalSize::new(self.args.width, self.args.height));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| CliError::Parameter(format!("cannot create a window: {e}")))?,
        );
        if std::env::var_os(ssrao_wgpu::NO_GPU_ENV).is_some() {
            return Err(ssrao_wgpu::GpuError::NoAdapter(format!("disabled by {}", ssrao_wgpu::NO_GPU_ENV)).into());
        }
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| CliError::Parameter(format!("cannot draw into the window: {e}")))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| ssrao_wgpu::GpuError::NoAdapter(e.to_string()))?;
        let ctx = GpuContext::from_adapter(&adapter)?;
        let caps = surface.get_capabilities(&adapter);
        // A plain (non-sRGB) format: the blit encodes exactly like the PNG writer, and egui
        // expects gamma-space targets.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .unwrap_or(caps.formats[0]);
        let window_capture = caps.usages.contains(wgpu::TextureUsages::COPY_SRC);
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | if window_capture {
                    wgpu::TextureUsages::COPY_SRC
                } else {
                    wgpu::TextureUsages::empty()
                },
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&ctx.device, &config);
        let egui_ctx = egui::Context::default();
        let mut fonts = egui::FontDefinitions::empty();
        for (name, bytes) in [
            ("ubuntu-light", epaint_default_fonts::UBUNTU_LIGHT),
            ("hack", epaint_default_fonts::HACK_REGULAR),
        ] {
            fonts
                .font_data
                .insert(name.to_owned(), Arc::new(egui::FontData::from_static(bytes)));
        }
        fonts.families.insert(
            egui::FontFamily::Proportional,
            vec!["ubuntu-light".into(), "hack".into()],
        );
        fonts
            .families
            .insert(egui::FontFamily::Monospace, vec!["hack".into(), "ubuntu-light".into()]);
        egui_ctx.set_fonts(fonts);
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(ctx.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, format, egui_wgpu::RendererOptions::default());
        let device = &ctx.device;
        let texture = |binding: u32| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture(1),
                texture(2),
                texture(3),
                texture(4),
            ],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ssrao blit"),
            source: wgpu::ShaderSource::Wgsl(blit::source().into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ssrao blit"),
            bind_group_layouts: &[Some(&blit_layout)],
            immediate_size: 0,
        });
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ssrao blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let blit_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ssrao blit uniforms"),
            size: std::mem::size_of::<blit::BlitUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        crate::output::report!("ssrao view: {}", ctx.describe());
        Ok(Gfx {
            window,
            surface,
            config,
            renderer: Renderer::new(ctx),
            egui_ctx,
            egui_state,
            egui_renderer,
            blit_pipeline,
            blit_layout,
            blit_uniforms,
            window_capture,
        })
    }
}
