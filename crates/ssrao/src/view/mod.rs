//! `ssrao view`: the interactive viewer (winit window, the wgpu renderer, an egui panel).
//!
//! Every frame recomputes the camera's near/far and the adaptive integration radius from the
//! scene's bounding sphere (the note's `MAX_LENGTH`), renders the four passes with
//! `ssrao_wgpu::Renderer`, and draws the chosen buffer with the panel on top.

pub mod args;
mod blit;
mod capture;
mod draw;
mod gfx;
mod input;
mod loading;
pub(crate) mod orbit;
mod panel;
mod state;

use crate::common::{load_scene, CliError};
use crate::output::{write_all, FileFormat, ImageData, OutputImage};
use args::ViewerArgs;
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
    /// The camera asked for on the command line (`--eye`, `--target`, `--up`, `--fov`,
    /// `--ortho`), applied when the first scene loads.
    initial_view: Option<ssrao_scene::ViewRequest>,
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
    let screenshots: Vec<&std::path::Path> = [&args.screenshot, &args.window_screenshot]
        .into_iter()
        .filter_map(|path| path.as_deref())
        .collect();
    let mut inputs = args.scene.inputs();
    inputs.extend(args.state.as_deref());
    crate::output::check_outputs(&screenshots, &inputs)?;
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
        outline: false,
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
            args::ShowArg::Final => Shown::Final,
            args::ShowArg::Ao => Shown::Ao,
            args::ShowArg::Depth => Shown::Depth,
            args::ShowArg::Normal => Shown::Normal,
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
        initial_view: (args.eye.is_some()
            || args.target.is_some()
            || args.up.is_some()
            || args.fov != 45.0
            || args.ortho)
            .then_some(ssrao_scene::ViewRequest {
                width: args.width,
                height: args.height,
                eye: args.eye,
                target: args.target,
                up: args.up,
                fov_deg: args.fov,
                ortho: args.ortho,
            }),
        // A small window (a thumbnail) starts with the whole window for the view.
        panel_open: match args.panel {
            args::PanelArg::Auto => args.width as f32 >= 3.0 * panel::PANEL_WIDTH,
            args::PanelArg::Shown => true,
            args::PanelArg::Hidden => false,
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
        if self.state.outline {
            options.outline = ssrao_core::Outline::default_for(height / scale, self.bounds.1).scaled(scale);
        }
        (guarded, options, guard)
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
            outline: ssrao_core::Outline::NONE,
        }
    }

    /// True once `--frames N` frames of the loaded scene have been shown.
    fn done_frames(&self) -> bool {
        self.args
            .frames
            .is_some_and(|n| self.scene.is_some() && self.frames_with_scene >= n.max(1))
    }
}

/// The window right of a panel `panel_width_px` wide, at least one pixel.
fn view_size(config: &wgpu::SurfaceConfiguration, panel_width_px: u32) -> (u32, u32) {
    (config.width.saturating_sub(panel_width_px).max(1), config.height.max(1))
}

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match self.create_gfx(event_loop) {
            Ok(gfx) => {
                if gfx.renderer.ctx.adapter_info.device_type == wgpu::DeviceType::Cpu {
                    let mut chosen = Vec::new();
                    if self.args.render_scale.is_none() {
                        self.render_scale = 0.5;
                        chosen.push("half-scale frames (--render-scale)");
                    }
                    // Half-resolution AO costs a third of the AO pass, most of a software
                    // adapter's frame; a saved state or `--resolution` says otherwise.
                    if self.args.ao.given("resolution").is_none() && self.args.state.is_none() {
                        self.state.ao.resolution = ssrao_core::Resolution::Half;
                        chosen.push("half-resolution AO (--resolution)");
                    }
                    if !chosen.is_empty() {
                        crate::output::report!(
                            "ssrao view: {} is a software adapter: {}",
                            gfx.renderer.ctx.adapter_info.name,
                            chosen.join(" and ")
                        );
                    }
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
