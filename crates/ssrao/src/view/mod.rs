//! `ssrao view`: the interactive viewer (winit window, the wgpu renderer, an egui panel).
//!
//! Every frame recomputes the camera's near/far and the adaptive integration radius from the
//! scene's bounding sphere (the note's `MAX_LENGTH`), renders the four passes with
//! `ssrao_wgpu::Renderer`, and draws the chosen buffer with the panel on top.

mod blit;
mod orbit;
mod panel;
mod state;

use crate::cli::ViewerArgs;
use crate::common::{load_scene, CliError};
use crate::output::{write_all, FileFormat, ImageData, OutputImage};
use glam::Vec3;
use orbit::OrbitCamera;
use ssrao_core::AoParams;
use ssrao_scene::Scene;
use ssrao_wgpu::{FrameSource, GpuContext, PassTimings, RenderOptions, Renderer, SceneGpu};
use state::ViewState;
use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// Which buffer the window shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shown {
    /// Shading x AO.
    Final,
    /// AO alone.
    Ao,
    /// Linear depth.
    Depth,
    /// Normals.
    Normal,
}

/// A scene being loaded on a worker thread.
struct Loading {
    path: PathBuf,
    started: Instant,
    result: Receiver<Result<Scene, CliError>>,
}

/// The window and everything drawn into it.
struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    blit_pipeline: wgpu::RenderPipeline,
    blit_layout: wgpu::BindGroupLayout,
    blit_uniforms: wgpu::Buffer,
    window_capture: bool,
}

/// Everything the viewer knows between frames.
pub struct Viewer {
    args: ViewerArgs,
    gfx: Option<Gfx>,
    scene: Option<(Scene, SceneGpu)>,
    scene_label: String,
    bounds: (Vec3, f32),
    pub(crate) state: ViewState,
    pub(crate) shown: Shown,
    pub(crate) fly: bool,
    loading: Option<Loading>,
    pub(crate) message: String,
    pub(crate) open_path: String,
    pub(crate) state_path: String,
    pub(crate) screenshot_path: String,
    pub(crate) screenshot_scale: u32,
    pub(crate) timings: Option<PassTimings>,
    pub(crate) fps: f32,
    last_frame: Instant,
    frames_with_scene: u32,
    cursor: (f32, f32),
    dragging: Option<MouseButton>,
    last_click: Option<Instant>,
    keys_down: std::collections::HashSet<String>,
    pub(crate) counts: String,
    pub(crate) radius_readout: String,
    failure: Option<CliError>,
    pending_screenshot: Option<(PathBuf, u32)>,
    reframe_on_load: bool,
    /// Whether the panel is shown (docked at the window's left).
    pub(crate) panel_open: bool,
    /// The window's columns the shown panel takes, in physical pixels (0 while hidden): the 3D
    /// view is the rest ([`Viewer::view_size`]).
    panel_width_px: u32,
    /// The 3D view's frame as a fraction of its size (`--render-scale`; scaled up by the blit).
    pub(crate) render_scale: f32,
}

/// Runs `ssrao view`.
pub fn run(args: &ViewerArgs) -> Result<(), CliError> {
    // winit panics without a display; say what is missing instead. An empty variable (as
    // `DISPLAY= ssrao view` leaves it) names no display either.
    #[cfg(all(unix, not(target_os = "macos")))]
    let unset = |name: &str| std::env::var_os(name).is_none_or(|value| value.is_empty());
    #[cfg(all(unix, not(target_os = "macos")))]
    if unset("DISPLAY") && unset("WAYLAND_DISPLAY") {
        return Err(CliError::Parameter(
            "ssrao view needs a display (DISPLAY or WAYLAND_DISPLAY is not set); `ssrao render` makes images headless"
                .into(),
        ));
    }
    let blur = args
        .frame
        .blur(args.ao.ao_params().estimator)
        .map_err(CliError::Parameter)?;
    let mut state = ViewState {
        ao_enabled: true,
        colors_enabled: true,
        shading: args.shading.to_string(),
        blur_radius: blur.radius,
        blur_depth_sigma: blur.depth_sigma,
        blur_normal_power: blur.normal_power,
        per_vertex: false,
        background: [1.0; 3],
        ao: args.ao.ao_params(),
        camera: OrbitCamera::framing(&ssrao_scene::builtin::default_scene(), args.width, args.height),
    };
    state.ao.validate().map_err(ssrao_core::AoError::from)?;
    crate::common::resolve_guard_band(
        args.frame.guard_band,
        state.ao.max_radius_px_for(args.height),
        args.width,
        args.height,
    )?;
    let mut camera_from_state = false;
    if let Some(path) = &args.state {
        let text =
            std::fs::read_to_string(path).map_err(|e| CliError::Parameter(format!("{}: {e}", path.display())))?;
        state = ViewState::from_toml(&text).map_err(|e| CliError::Parameter(format!("{}: {e}", path.display())))?;
        camera_from_state = true;
    }
    let event_loop = EventLoop::new().map_err(|e| CliError::Parameter(format!("cannot open a window: {e}")))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut viewer = Viewer {
        args: args.clone(),
        gfx: None,
        scene: None,
        scene_label: String::new(),
        bounds: (Vec3::ZERO, 1.0),
        state,
        shown: match args.show {
            crate::cli::ShowArg::Final => Shown::Final,
            crate::cli::ShowArg::Ao => Shown::Ao,
            crate::cli::ShowArg::Depth => Shown::Depth,
            crate::cli::ShowArg::Normal => Shown::Normal,
        },
        fly: false,
        loading: None,
        message: String::new(),
        open_path: String::new(),
        state_path: "ssrao-view.toml".into(),
        screenshot_path: "ssrao-screenshot.png".into(),
        screenshot_scale: 1,
        timings: None,
        fps: 0.0,
        last_frame: Instant::now(),
        frames_with_scene: 0,
        cursor: (0.0, 0.0),
        dragging: None,
        last_click: None,
        keys_down: Default::default(),
        counts: String::new(),
        radius_readout: String::new(),
        failure: None,
        pending_screenshot: None,
        reframe_on_load: true,
        // A small window (a thumbnail) starts with the whole window for the view.
        panel_open: match args.panel {
            crate::cli::PanelArg::Auto => args.width as f32 >= 3.0 * panel::PANEL_WIDTH,
            crate::cli::PanelArg::Shown => true,
            crate::cli::PanelArg::Hidden => false,
        },
        panel_width_px: 0,
        // Without `--render-scale`, set when the adapter is known (`resumed`).
        render_scale: args.render_scale.unwrap_or(1.0),
    };
    viewer.start_loading(args.scene.file.clone(), !camera_from_state);
    event_loop
        .run_app(&mut viewer)
        .map_err(|e| CliError::Parameter(format!("window event loop: {e}")))?;
    match viewer.failure.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl Viewer {
    /// Loads a file (or the built-in scene) on a worker thread; `reframe` resets the camera.
    fn start_loading(&mut self, file: Option<PathBuf>, reframe: bool) {
        let mut scene_args = self.args.scene.clone();
        scene_args.file = file.clone();
        let (sender, receiver) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = sender.send(load_scene(&scene_args));
        });
        let path = file.unwrap_or_else(|| PathBuf::from(format!("built-in '{}'", self.args.scene.scene)));
        self.message = format!("loading {}", path.display());
        self.loading = Some(Loading {
            path,
            started: Instant::now(),
            result: receiver,
        });
        self.reframe_on_load = reframe;
    }

    /// Picks up a finished load: uploads the scene, resets the camera if asked.
    fn poll_loading(&mut self) {
        let Some(loading) = &self.loading else { return };
        let Ok(result) = loading.result.try_recv() else { return };
        let loading = self.loading.take().expect("checked above");
        let Some(gfx) = &mut self.gfx else { return };
        match result.and_then(|scene| Ok((gfx.renderer.upload(&scene)?, scene))) {
            Ok((scene_gpu, scene)) => {
                let Some(bounds) = scene.bounding_sphere() else {
                    self.message = format!("{}: the scene is empty", loading.path.display());
                    return;
                };
                self.bounds = bounds;
                if self.reframe_on_load {
                    let (width, height) = view_size(&gfx.config, self.panel_width_px);
                    self.state.camera = OrbitCamera::framing(&scene, width, height);
                }
                self.reframe_on_load = true;
                self.counts = match &scene.molecule {
                    Some(m) => format!("{} atoms, {} chains", m.atoms, m.chains),
                    None => format!(
                        "{} spheres, {} cylinders, {} triangles, {} voxels",
                        scene.spheres.len(),
                        scene.cylinders.len(),
                        scene_gpu.triangles,
                        scene_gpu.voxels
                    ),
                };
                self.scene_label = scene.name.clone();
                gfx.window.set_title(&format!("ssrao - {}", scene.name));
                self.message = format!(
                    "loaded {} in {:.2} s",
                    loading.path.display(),
                    loading.started.elapsed().as_secs_f64()
                );
                self.scene = Some((scene, scene_gpu));
                self.frames_with_scene = 0;
            }
            Err(e) => {
                self.message = format!("error: {e}");
                eprintln!("ssrao view: {e}");
                // A file given on the command line that cannot be read is a failure of the run.
                if self.scene.is_none() && self.args.frames.is_some() {
                    self.failure = Some(e);
                }
            }
        }
    }

    fn create_gfx(&mut self, event_loop: &ActiveEventLoop) -> Result<Gfx, CliError> {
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
        println!("ssrao view: {}", ctx.describe());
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

    /// The 3D view's size in physical pixels: the window right of the panel.
    pub(crate) fn view_size(&self) -> (u32, u32) {
        self.gfx
            .as_ref()
            .map_or((1, 1), |gfx| view_size(&gfx.config, self.panel_width_px))
    }

    /// The size the 3D view's frame is rendered at: [`Viewer::view_size`] times the render scale.
    pub(crate) fn frame_size(&self) -> (u32, u32) {
        let (width, height) = self.view_size();
        let scaled = |side: u32| ((side as f32 * self.render_scale).round() as u32).max(1);
        (scaled(width), scaled(height))
    }

    /// Shows or hides the panel; hidden, the 3D view takes the whole window at once.
    fn toggle_panel(&mut self) {
        self.panel_open = !self.panel_open;
        if !self.panel_open {
            self.panel_width_px = 0;
        }
    }

    /// The camera of the current frame.
    fn frame_camera(&self, width: u32, height: u32) -> ssrao_core::Camera {
        self.state.camera.camera(width, height, self.bounds)
    }

    /// The guard band of a `width` x `height` frame (as `ssrao render` chooses it).
    fn guard_band(&self, width: u32, height: u32) -> u32 {
        match self.args.frame.guard_band {
            // Checked against the window at start-up; a window resized smaller keeps it sane.
            Some(band) => band.min(width.max(height)),
            None => crate::common::default_guard_band(self.state.ao.max_radius_px_for(height), width, height),
        }
    }

    /// The camera and options a `width` x `height` frame is rendered with: the guard band
    /// added ([`Viewer::guard_band`]), so the frame is the central window of the targets. A frame
    /// `scale` times the window's size (a scaled screenshot) gets the window's look: its pixel
    /// lengths and guard band scaled as `ssrao render --supersample` scales them.
    fn guarded_frame(&self, width: u32, height: u32, scale: u32) -> (ssrao_core::Camera, RenderOptions, u32) {
        let scale = scale.max(1);
        let camera = self.frame_camera(width, height);
        let guard = self.guard_band(width / scale, height / scale) * scale;
        let guarded = camera.with_guard_band(guard);
        let mut options = self.effective_options();
        options.blur = options
            .blur
            .scaled(options.params.clamp_scale_for(height / scale) * scale as f32);
        if scale > 1 {
            options.params = options.params.for_supersampling(height / scale, scale);
        }
        options.params = options.params.for_guard_band(&camera, &guarded);
        (guarded, options, guard)
    }

    /// Renders the four passes at `width` x `height` (`scale` x the window's size) and returns
    /// the images of the shown buffer (what a screenshot writes).
    fn capture(&mut self, width: u32, height: u32, scale: u32) -> Result<ImageData, CliError> {
        let (camera, options, guard) = self.guarded_frame(width, height, scale);
        let (Some(gfx), Some((_, scene_gpu))) = (&mut self.gfx, &self.scene) else {
            return Err(CliError::Parameter("nothing to capture yet".into()));
        };
        gfx.renderer
            .render(FrameSource::Scene(scene_gpu), &camera, self.bounds.1, &options)?;
        let frame = gfx.renderer.read_frame()?;
        let gbuffer = || frame.gbuffer.crop(guard, guard, width, height);
        Ok(match self.shown {
            Shown::Final => ImageData::Rgb(ssrao_core::crop_window(
                &frame.color,
                camera.width,
                guard,
                guard,
                width,
                height,
            )),
            Shown::Ao => ImageData::Grey(frame.ao.crop(guard, guard, width, height).data),
            Shown::Depth => ImageData::Grey(crate::render::depth_image(&gbuffer())),
            Shown::Normal => ImageData::DisplayRgb(crate::render::normal_image(&gbuffer())),
        })
    }

    /// Writes a screenshot at `scale` x the 3D view's size.
    fn screenshot(&mut self, path: &Path, scale: u32) -> Result<(), CliError> {
        let size = self.view_size();
        let (width, height) = (size.0 * scale.max(1), size.1 * scale.max(1));
        let data = self.capture(width, height, scale.max(1))?;
        write_all(
            &[OutputImage {
                path: path.to_path_buf(),
                width,
                height,
                data,
            }],
            FileFormat::Png,
        )?;
        Ok(())
    }

    /// The panel's options with the AO and colour toggles applied.
    fn effective_options(&self) -> RenderOptions {
        RenderOptions {
            // AO off: an occlusion factor of 0 maps every pixel to 1 in both mappings.
            params: AoParams {
                occlusion_factor: if self.state.ao_enabled {
                    self.state.ao.occlusion_factor
                } else {
                    0.0
                },
                ..self.state.ao
            },
            blur: self.state.blur(),
            shading: self.state.shading_mode(),
            background: self.state.background,
            stored_positions: true,
            per_vertex: self.state.per_vertex,
            colors: self.state.colors_enabled,
        }
    }

    fn draw(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let dt = (now - self.last_frame).as_secs_f32();
        self.last_frame = now;
        if dt > 0.0 {
            self.fps = if self.fps == 0.0 {
                1.0 / dt
            } else {
                self.fps * 0.9 + 0.1 / dt
            };
        }
        self.apply_fly_keys(dt);
        // The panel first: the width it takes this frame decides the 3D view's.
        let Some(gfx) = &mut self.gfx else { return };
        let raw_input = gfx.egui_state.take_egui_input(&gfx.window);
        let egui_ctx = gfx.egui_ctx.clone();
        let mut actions = panel::Actions::default();
        let full_output = egui_ctx.run_ui(raw_input, |ui| {
            actions = panel::show(ui, self);
        });
        if self.panel_open {
            self.panel_width_px = actions.panel_width_px.unwrap_or(self.panel_width_px);
        }
        // After the panel, so that a scene framed on load fits the view beside it.
        self.poll_loading();
        let (view_width, view_height) = self.view_size();
        let (width, height) = self.frame_size();
        let camera = self.frame_camera(width, height);
        // The note's adaptive radius, at the view centre: recomputed every frame.
        let centre_depth = (Vec3::from(self.state.camera.target) - camera.eye).length();
        let radius = ssrao_core::integration_radius(&self.state.ao, &camera, self.bounds.1, centre_depth);
        self.radius_readout = format!(
            "radius at the view centre: {} world, {:.1} px",
            crate::common::length(radius.world),
            radius.pixels
        );
        let (guarded_camera, options, guard) = self.guarded_frame(width, height, 1);
        let mut depth_range = (0.0f32, 1.0f32);
        if let (Some(gfx), Some((_, scene_gpu))) = (&mut self.gfx, &self.scene) {
            match gfx
                .renderer
                .render(FrameSource::Scene(scene_gpu), &guarded_camera, self.bounds.1, &options)
            {
                Ok(t) => self.timings = t,
                Err(e) => self.message = format!("error: {e}"),
            }
            let eye_to_center = camera.eye.distance(self.bounds.0);
            depth_range = (
                (eye_to_center - self.bounds.1).max(camera.near),
                eye_to_center + self.bounds.1,
            );
            self.frames_with_scene += 1;
        }
        let done = self.done_frames();
        let view_left = self.panel_width_px;
        let Some(gfx) = &mut self.gfx else { return };
        let egui::FullOutput {
            platform_output,
            mut textures_delta,
            shapes,
            pixels_per_point,
            ..
        } = full_output;
        gfx.egui_state.handle_platform_output(&gfx.window, platform_output);
        let paint_jobs = gfx.egui_ctx.tessellate(shapes, pixels_per_point);
        let device = gfx.renderer.ctx.device.clone();
        let queue = gfx.renderer.ctx.queue.clone();
        for (id, deltas) in textures_delta.set.drain() {
            for delta in &deltas {
                gfx.egui_renderer.update_texture(&device, &queue, id, delta);
            }
        }
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(frame) | wgpu::CurrentSurfaceTexture::Suboptimal(frame) => frame,
            _ => {
                gfx.surface.configure(&device, &gfx.config);
                // Textures freed this frame are freed now; uploads were applied above.
                for id in textures_delta.free.drain() {
                    gfx.egui_renderer.free_texture(&id);
                }
                return;
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let (window_width, window_height) = (gfx.config.width, gfx.config.height);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [window_width, window_height],
            pixels_per_point,
        };
        let mut encoder = device.create_command_encoder(&Default::default());
        let extra = gfx
            .egui_renderer
            .update_buffers(&device, &queue, &mut encoder, &paint_jobs, &screen);
        let blit_group = match (
            gfx.renderer.color_view(),
            gfx.renderer.ao_view(),
            gfx.renderer.targets(),
        ) {
            (Some(color), Some(ao), Some(targets))
                if targets.width == width + 2 * guard && targets.height == height + 2 * guard =>
            {
                // Frame pixels per window pixel: the frame fills the view whatever its scale.
                let uniforms = blit::BlitUniforms {
                    mode: blit::shown_code(self.shown),
                    depth_min: depth_range.0,
                    depth_max: depth_range.1,
                    guard,
                    view_left,
                    frame_per_view_x: width as f32 / view_width as f32,
                    frame_per_view_y: height as f32 / view_height as f32,
                    _pad0: 0,
                };
                queue.write_buffer(&gfx.blit_uniforms, 0, bytemuck::bytes_of(&uniforms));
                let entries = [
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: gfx.blit_uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(color),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(ao),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&targets.views[0]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(&targets.views[2]),
                    },
                ];
                Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("ssrao blit"),
                    layout: &gfx.blit_layout,
                    entries: &entries,
                }))
            }
            _ => None,
        };
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("ssrao window"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            if let Some(group) = &blit_group {
                // The 3D view right of the panel; egui draws over the whole window after it.
                pass.set_viewport(view_left as f32, 0.0, view_width as f32, view_height as f32, 0.0, 1.0);
                pass.set_pipeline(&gfx.blit_pipeline);
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..3, 0..1);
                pass.set_viewport(0.0, 0.0, window_width as f32, window_height as f32, 0.0, 1.0);
            }
            gfx.egui_renderer.render(&mut pass, &paint_jobs, &screen);
        }
        let window_shot = self.args.window_screenshot.clone().filter(|_| done);
        let capture_buffer = window_shot.as_ref().filter(|_| gfx.window_capture).map(|_| {
            let padded = (window_width * 4).div_ceil(256) * 256;
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ssrao window capture"),
                size: padded as u64 * window_height as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            encoder.copy_texture_to_buffer(
                frame.texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(window_height),
                    },
                },
                frame.texture.size(),
            );
            (buffer, padded)
        });
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        if let (Some(path), Some((buffer, padded))) = (&window_shot, capture_buffer) {
            if let Err(e) = save_window_capture(
                &device,
                &buffer,
                padded,
                window_width,
                window_height,
                gfx.config.format,
                path,
            ) {
                eprintln!("ssrao view: window screenshot: {e}");
            }
        }
        gfx.window.pre_present_notify();
        queue.present(frame);
        for id in textures_delta.free.drain() {
            gfx.egui_renderer.free_texture(&id);
        }
        self.handle_actions(actions);
        if let Some((path, scale)) = self.pending_screenshot.take() {
            match self.screenshot(&path, scale) {
                Ok(()) => {
                    self.message = format!("wrote {}", path.display());
                    println!("ssrao view: wrote {}", path.display());
                }
                Err(e) => self.message = format!("error: {e}"),
            }
        }
        if self.done_frames() {
            if let Some(path) = self.args.screenshot.clone() {
                if let Err(e) = self.screenshot(&path, self.args.screenshot_scale) {
                    self.failure = Some(e);
                } else {
                    println!("ssrao view: wrote {}", path.display());
                }
            }
            event_loop.exit();
        }
        if self.failure.is_some() {
            event_loop.exit();
        }
    }

    /// True once `--frames N` frames of the loaded scene have been shown.
    fn done_frames(&self) -> bool {
        self.args
            .frames
            .is_some_and(|n| self.scene.is_some() && self.frames_with_scene >= n.max(1))
    }

    fn handle_actions(&mut self, actions: panel::Actions) {
        if actions.reset_view {
            if let Some((scene, _)) = &self.scene {
                let (width, height) = self.view_size();
                let orthographic = self.state.camera.orthographic;
                self.state.camera = OrbitCamera::framing(scene, width, height);
                self.state.camera.orthographic = orthographic;
            }
        }
        if let Some(path) = actions.open {
            self.start_loading(Some(path), true);
        }
        if actions.toggle_panel {
            self.toggle_panel();
        }
        if let Some(scale) = actions.screenshot {
            self.pending_screenshot = Some((PathBuf::from(&self.screenshot_path), scale));
        }
        if actions.save_state {
            let result = self
                .state
                .to_toml()
                .and_then(|text| std::fs::write(&self.state_path, text).map_err(|e| e.to_string()));
            self.message = match result {
                Ok(()) => format!("saved {}", self.state_path),
                Err(e) => format!("error: {}: {e}", self.state_path),
            };
        }
        if actions.load_state {
            let result = std::fs::read_to_string(&self.state_path)
                .map_err(|e| e.to_string())
                .and_then(|text| ViewState::from_toml(&text));
            match result {
                Ok(state) => {
                    self.state = state;
                    self.message = format!("loaded {}", self.state_path);
                }
                Err(e) => self.message = format!("error: {}: {e}", self.state_path),
            }
        }
    }

    fn apply_fly_keys(&mut self, dt: f32) {
        if !self.fly || self.keys_down.is_empty() {
            return;
        }
        let speed = self.bounds.1 * 0.5 * dt;
        let pressed = |k: &str| self.keys_down.contains(k) as i32 as f32;
        let forward = pressed("w") - pressed("s");
        let right = pressed("d") - pressed("a");
        let up = pressed("e") - pressed("q");
        self.state.camera.fly(forward, right, up, speed);
    }

    /// The original viewer's keys; each change is echoed, as the original did.
    fn key(&mut self, key: &Key) {
        let p = &mut self.state.ao;
        let mut changed = true;
        match key {
            Key::Named(NamedKey::ArrowUp) => adjust_radius(p, 0.01),
            Key::Named(NamedKey::ArrowDown) => adjust_radius(p, -0.01),
            Key::Named(NamedKey::ArrowLeft) => p.step_px = (p.step_px - 1.0).max(0.0),
            Key::Named(NamedKey::ArrowRight) => p.step_px += 1.0,
            Key::Named(NamedKey::PageUp) => p.occlusion_factor += 0.1,
            Key::Named(NamedKey::PageDown) => p.occlusion_factor = (p.occlusion_factor - 0.1).max(0.0),
            Key::Named(NamedKey::Home) => p.max_radius_px += 1.0,
            Key::Named(NamedKey::End) => p.max_radius_px = (p.max_radius_px - 1.0).max(1.0),
            Key::Named(NamedKey::F12) => {
                self.pending_screenshot = Some((PathBuf::from(&self.screenshot_path), self.screenshot_scale));
                changed = false;
            }
            Key::Character(c) => match c.as_str() {
                "a" if !self.fly => self.state.ao_enabled = !self.state.ao_enabled,
                "t" => self.state.colors_enabled = !self.state.colors_enabled,
                "," => p.directions = p.directions.saturating_sub(1).max(1),
                "." => p.directions = (p.directions + 1).min(ssrao_core::params::MAX_DIRECTIONS),
                "-" => p.min_cos_angle = (p.min_cos_angle - 0.1).max(-0.99),
                "+" | "=" => p.min_cos_angle = (p.min_cos_angle + 0.1).min(0.99),
                "r" if !self.fly => self.handle_actions(panel::Actions {
                    reset_view: true,
                    ..Default::default()
                }),
                "o" => self.state.camera.orthographic = !self.state.camera.orthographic,
                "f" => self.fly = !self.fly,
                "h" => {
                    self.toggle_panel();
                    changed = false;
                }
                "p" => {
                    self.pending_screenshot = Some((PathBuf::from(&self.screenshot_path), self.screenshot_scale));
                    changed = false;
                }
                _ => changed = false,
            },
            _ => changed = false,
        }
        if changed {
            let p = &self.state.ao;
            println!(
                "ao {} | radius {:?} | step px {} | occlusion factor {:.2} | max radius px {} | directions {} | min cos {:.2} | colours {}",
                if self.state.ao_enabled { "on" } else { "off" },
                p.radius,
                p.step_px,
                p.occlusion_factor,
                p.max_radius_px,
                p.directions,
                p.min_cos_angle,
                if self.state.colors_enabled { "on" } else { "off" }
            );
        }
    }

    /// Double-click: re-centre the orbit on the surface point under the cursor.
    fn pick(&mut self) {
        let Some(gfx) = &self.gfx else { return };
        let ((width, height), view) = (self.frame_size(), self.view_size());
        let (_, _, guard) = self.guarded_frame(width, height, 1);
        let Some((x, y)) = target_pixel(self.cursor, self.panel_width_px, view, (width, height), guard) else {
            return;
        };
        match gfx.renderer.read_position(x, y) {
            Ok(Some(view_point)) => {
                let camera = self.frame_camera(width, height);
                let world = camera.view_matrix().inverse().transform_point3(view_point);
                self.state.camera.center_on(world);
            }
            Ok(None) => {}
            Err(e) => self.message = format!("error: {e}"),
        }
    }
}

/// The pixel of the render targets under window position `cursor`: the 3D view (`view` pixels)
/// starts right of the panel and shows a `frame` pixels large, which the targets hold inside a
/// guard band; as the blit maps them. `None` outside the view.
fn target_pixel(
    cursor: (f32, f32),
    panel_width_px: u32,
    view: (u32, u32),
    frame: (u32, u32),
    guard: u32,
) -> Option<(u32, u32)> {
    let (x, y) = (cursor.0 - panel_width_px as f32, cursor.1);
    if x < 0.0 || y < 0.0 || x >= view.0 as f32 || y >= view.1 as f32 {
        return None;
    }
    // Window pixel centres, scaled to the frame (the blit's `frag.xy` are centres too).
    let to_frame = |at: f32, view_side: u32, frame_side: u32| {
        (((at.floor() + 0.5) * (frame_side as f32 / view_side as f32)) as u32).min(frame_side - 1)
    };
    Some((
        to_frame(x, view.0, frame.0) + guard,
        to_frame(y, view.1, frame.1) + guard,
    ))
}

/// The window right of a panel `panel_width_px` wide, at least one pixel.
fn view_size(config: &wgpu::SurfaceConfiguration, panel_width_px: u32) -> (u32, u32) {
    (config.width.saturating_sub(panel_width_px).max(1), config.height.max(1))
}

fn adjust_radius(p: &mut AoParams, delta: f32) {
    use ssrao_core::params::RadiusMode;
    p.radius = match p.radius {
        RadiusMode::ObjectFraction(f) => RadiusMode::ObjectFraction((f + delta).max(0.001)),
        RadiusMode::ViewFraction(f) => RadiusMode::ViewFraction((f + delta).max(0.001)),
        RadiusMode::World(r) => RadiusMode::World((r * (1.0 + delta * 10.0)).max(f32::MIN_POSITIVE)),
    };
}

fn save_window_capture(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    padded: u32,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    path: &Path,
) -> Result<(), String> {
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = sender.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| e.to_string())?;
    receiver.recv().map_err(|e| e.to_string())?.map_err(|e| e.to_string())?;
    let bytes = buffer.get_mapped_range(..).map_err(|e| e.to_string())?.to_vec();
    let bgra = matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    let mut rgb = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height as usize {
        for x in 0..width as usize {
            let i = y * padded as usize + x * 4;
            let px = &bytes[i..i + 4];
            if bgra {
                rgb.extend_from_slice(&[px[2], px[1], px[0]]);
            } else {
                rgb.extend_from_slice(&px[..3]);
            }
        }
    }
    image::RgbImage::from_raw(width, height, rgb)
        .ok_or("size mismatch")?
        .save(path)
        .map_err(|e| e.to_string())
}

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match self.create_gfx(event_loop) {
            Ok(gfx) => {
                if self.args.render_scale.is_none()
                    && gfx.renderer.ctx.adapter_info.device_type == wgpu::DeviceType::Cpu
                {
                    self.render_scale = 0.5;
                }
                gfx.window.request_redraw();
                self.gfx = Some(gfx);
            }
            Err(e) => {
                self.failure = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = &mut self.gfx else { return };
        let response = gfx.egui_state.on_window_event(&gfx.window, &event);
        let egui_wants_pointer = gfx.egui_ctx.egui_wants_pointer_input() || gfx.egui_ctx.is_pointer_over_egui();
        let egui_wants_keys = gfx.egui_ctx.egui_wants_keyboard_input();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                gfx.config.width = size.width.max(1);
                gfx.config.height = size.height.max(1);
                gfx.surface.configure(&gfx.renderer.ctx.device, &gfx.config);
            }
            WindowEvent::RedrawRequested => {
                self.draw(event_loop);
                if let Some(gfx) = &self.gfx {
                    gfx.window.request_redraw();
                }
            }
            WindowEvent::DroppedFile(path) => self.start_loading(Some(path), true),
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x as f32, position.y as f32);
                let (dx, dy) = (x - self.cursor.0, y - self.cursor.1);
                self.cursor = (x, y);
                let height = gfx.config.height;
                match self.dragging {
                    Some(MouseButton::Left) => self.state.camera.rotate(dx, dy, self.fly),
                    Some(MouseButton::Right | MouseButton::Middle) => self.state.camera.pan(dx, dy, height),
                    _ => {}
                }
            }
            WindowEvent::MouseInput { state, button, .. } => match state {
                ElementState::Pressed if !egui_wants_pointer && !response.consumed => {
                    self.dragging = Some(button);
                    if button == MouseButton::Left {
                        let now = Instant::now();
                        if self.last_click.is_some_and(|t| now.duration_since(t).as_millis() < 350) {
                            self.pick();
                            self.last_click = None;
                        } else {
                            self.last_click = Some(now);
                        }
                    }
                }
                ElementState::Released => self.dragging = None,
                _ => {}
            },
            WindowEvent::MouseWheel { delta, .. } if !egui_wants_pointer => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.state.camera.zoom(steps);
            }
            WindowEvent::KeyboardInput { event, .. } if !egui_wants_keys => {
                let name = match &event.logical_key {
                    Key::Character(c) => c.to_lowercase(),
                    _ => String::new(),
                };
                match event.state {
                    ElementState::Pressed => {
                        if !event.repeat {
                            self.key(&event.logical_key);
                        }
                        if !name.is_empty() {
                            self.keys_down.insert(name);
                        }
                    }
                    ElementState::Released => {
                        self.keys_down.remove(&name);
                    }
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::target_pixel;

    #[test]
    fn the_cursor_maps_to_the_targets_inside_the_guard_band_right_of_the_panel() {
        // The blit shows target pixel `frag - view_left + guard` at window pixel `frag`.
        let full = (500, 200);
        assert_eq!(target_pixel((400.5, 10.2), 300, full, full, 32), Some((132, 42)));
        assert_eq!(target_pixel((10.0, 10.0), 0, full, full, 0), Some((10, 10)));
        assert_eq!(target_pixel((299.0, 10.0), 300, full, full, 32), None, "over the panel");
        assert_eq!(target_pixel((800.0, 10.0), 300, full, full, 32), None, "past the view");
        assert_eq!(
            target_pixel((400.0, 200.0), 300, full, full, 32),
            None,
            "below the view"
        );
        // A frame rendered at half the view's size: window pixels 2k and 2k + 1 show frame pixel k.
        let half = (250, 100);
        assert_eq!(
            target_pixel((300.0 + 101.0, 51.0), 300, full, half, 16),
            Some((50 + 16, 25 + 16))
        );
        assert_eq!(
            target_pixel((300.0 + 499.9, 199.9), 300, full, half, 0),
            Some((249, 99))
        );
    }
}
