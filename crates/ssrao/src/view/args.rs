//! The arguments of `ssrao view`.

use crate::args::{AoArgs, FrameArgs, SceneArgs};
use clap::{Parser, ValueEnum};
use ssrao_core::ShadingMode;
use std::path::PathBuf;

/// Arguments of `ssrao view`.
#[derive(Debug, Clone, Parser)]
pub struct ViewerArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub ao: AoArgs,
    /// Window width in pixels.
    #[arg(help_heading = "Camera and window", long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(64..=16384))]
    pub width: u32,
    /// Window height in pixels.
    #[arg(help_heading = "Camera and window", long, default_value_t = 800, value_parser = clap::value_parser!(u32).range(64..=16384))]
    pub height: u32,
    /// Camera position x,y,z in the file's coordinates, as `render --eye` takes it (default:
    /// frame the scene from its preferred side). Applies to the file given here; R reframes.
    #[arg(help_heading = "Camera and window", long, value_parser = crate::args::parse_point, allow_hyphen_values = true)]
    pub eye: Option<glam::DVec3>,
    /// Point looked at x,y,z in the file's coordinates (default: the scene's centre).
    #[arg(help_heading = "Camera and window", long, value_parser = crate::args::parse_point, allow_hyphen_values = true)]
    pub target: Option<glam::DVec3>,
    /// Up vector x,y,z (default: the scene's own up; 0,1,0 with --eye).
    #[arg(help_heading = "Camera and window", long, value_parser = crate::args::parse_vec3, allow_hyphen_values = true)]
    pub up: Option<glam::Vec3>,
    /// Vertical field of view in degrees (perspective).
    #[arg(help_heading = "Camera and window", long, default_value_t = 45.0)]
    pub fov: f32,
    /// Orthographic projection instead of perspective.
    #[arg(help_heading = "Camera and window", long)]
    pub ortho: bool,
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Shading: ao, flat, lambert, sh, sh:PROBE.
    #[arg(help_heading = "Viewer", long, default_value = "lambert")]
    pub shading: ShadingMode,
    /// Start from a parameter set and camera saved by the viewer (TOML).
    #[arg(help_heading = "Viewer", long)]
    pub state: Option<PathBuf>,
    /// Buffer shown at start: final (shading x AO), ao, depth, normal.
    #[arg(help_heading = "Viewer", long, value_enum, default_value = "final")]
    pub show: ShowArg,
    /// The panel at start: auto (shown in a window at least 900 pixels wide), shown, hidden.
    /// H or its button shows and hides it; shown, it docks at the left and the 3D view is the
    /// rest of the window.
    #[arg(help_heading = "Viewer", long, value_enum, default_value = "auto")]
    pub panel: PanelArg,
    /// The 3D view rendered at this fraction of its size and scaled up to it (0.25-1), for speed;
    /// screenshots are always rendered at full size. Default: 1, or 0.5 on a software adapter
    /// (llvmpipe), where a full-size frame takes about a second; there the AO also runs at half
    /// resolution unless `--resolution` (or `--state`) says otherwise.
    #[arg(help_heading = "Viewer", long, value_parser = parse_render_scale)]
    pub render_scale: Option<f32>,
    /// Test hook: render this many frames of the loaded scene, then exit.
    #[arg(help_heading = "Viewer", long)]
    pub frames: Option<u32>,
    /// With --frames: write the rendered image (the 3D view's size, no panel) here before exiting.
    #[arg(help_heading = "Viewer", long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// --screenshot at this many times the 3D view's size, with its look (as the panel's
    /// screenshot scale).
    #[arg(help_heading = "Viewer", long, default_value_t = 1, requires = "screenshot", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub screenshot_scale: u32,
    /// With --frames: write the whole window (panel included) here before exiting.
    #[arg(help_heading = "Viewer", long, requires = "frames")]
    pub window_screenshot: Option<PathBuf>,
}

/// Buffers the viewer can show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShowArg {
    /// Shading x AO.
    Final,
    /// AO alone.
    Ao,
    /// Linear depth.
    Depth,
    /// Normals.
    Normal,
}

/// Whether the viewer's panel is shown at start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PanelArg {
    /// Shown in a window at least 900 pixels wide (three panel widths), else hidden.
    Auto,
    /// Shown.
    Shown,
    /// Hidden.
    Hidden,
}

/// `--render-scale`: a fraction in 0.25..=1.
fn parse_render_scale(text: &str) -> Result<f32, String> {
    let scale: f32 = text.parse().map_err(|_| format!("'{text}' is not a number"))?;
    if (0.25..=1.0).contains(&scale) {
        Ok(scale)
    } else {
        Err(format!("{scale} is outside 0.25..=1"))
    }
}
