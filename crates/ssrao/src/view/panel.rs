//! The egui panel: every AO parameter, grouped, each with a one-sentence tooltip; the HUD.

use super::{Shown, Viewer};
use ssrao_core::params::{
    ComputeSpace, DirectionLayout, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping, RadiusMode,
};
use ssrao_core::{Preset, ShadingMode, PROBES};
use std::path::PathBuf;

/// The panel's default width, in points.
pub const PANEL_WIDTH: f32 = 300.0;

/// What the panel asked for this frame (applied after drawing).
#[derive(Default)]
pub struct Actions {
    /// Frame the bounding sphere again.
    pub reset_view: bool,
    /// Open this file.
    pub open: Option<PathBuf>,
    /// Screenshot at this scale.
    pub screenshot: Option<u32>,
    /// Save the state to the state path.
    pub save_state: bool,
    /// Load the state from the state path.
    pub load_state: bool,
    /// Show the panel if hidden, hide it if shown.
    pub toggle_panel: bool,
    /// The width the shown panel takes at the window's left, in physical pixels (the 3D view is
    /// the rest of the window); `None` where the panel is hidden.
    pub panel_width_px: Option<u32>,
}

fn combo<T: PartialEq + Copy>(ui: &mut egui::Ui, label: &str, tip: &str, value: &mut T, options: &[(T, &str)]) {
    let current = options.iter().find(|(v, _)| v == value).map_or("?", |(_, name)| *name);
    ui.horizontal(|ui| {
        ui.label(label).on_hover_text(tip);
        egui::ComboBox::from_id_salt(label)
            .selected_text(current)
            .show_ui(ui, |ui| {
                for (v, name) in options {
                    ui.selectable_value(value, *v, *name);
                }
            })
            .response
            .on_hover_text(tip);
    });
}

fn slider<N: egui::emath::Numeric>(
    ui: &mut egui::Ui,
    label: &str,
    tip: &str,
    value: &mut N,
    range: std::ops::RangeInclusive<N>,
) {
    ui.add(egui::Slider::new(value, range).text(label)).on_hover_text(tip);
}

/// Draws the panel, docked at the window's left, and the HUD; or, hidden, a button that shows it.
pub fn show(ui: &mut egui::Ui, viewer: &mut Viewer) -> Actions {
    let mut actions = Actions::default();
    let pixels_per_point = ui.ctx().pixels_per_point();
    if viewer.panel_open {
        // At most 60% of the window, so that the 3D view keeps some of a small one.
        let max_width = (ui.ctx().content_rect().width() * 0.6).max(1.0);
        let response = egui::Panel::left("ssrao")
            .resizable(true)
            .default_size(PANEL_WIDTH.min(max_width))
            .max_size(max_width)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.strong("ssrao");
                    let hide = ui.small_button("hide");
                    if hide
                        .on_hover_text("Hide the panel (H): the 3D view takes the whole window")
                        .clicked()
                    {
                        actions.toggle_panel = true;
                    }
                });
                egui::ScrollArea::vertical().auto_shrink(false).show(ui, |ui| {
                    hud(ui, viewer);
                    ui.separator();
                    file_section(ui, viewer, &mut actions);
                    view_section(ui, viewer, &mut actions);
                    ao_section(ui, viewer);
                    blur_and_shading(ui, viewer);
                });
            });
        actions.panel_width_px = Some((response.response.rect.right() * pixels_per_point).round().max(0.0) as u32);
    } else {
        egui::Area::new(egui::Id::unique("ssrao show panel"))
            .fixed_pos([8.0, 8.0])
            .show(ui.ctx(), |ui| {
                if ui.button("ssrao panel").on_hover_text("Show the panel (H)").clicked() {
                    actions.toggle_panel = true;
                }
            });
    }
    actions
}

fn hud(ui: &mut egui::Ui, viewer: &Viewer) {
    let (width, height) = viewer.view_size();
    let (frame_width, frame_height) = viewer.frame_size();
    let size = if (frame_width, frame_height) == (width, height) {
        format!("{width} x {height}")
    } else {
        format!("{width} x {height} (rendered at {frame_width} x {frame_height})")
    };
    ui.label(format!("{:.1} fps   {size}", viewer.fps));
    match &viewer.timings {
        Some(t) => {
            ui.monospace(format!(
                "gbuffer {:.2} | ao {:.2} | blur {:.2} | composite {:.2} ms",
                t.gbuffer_ms.unwrap_or(0.0),
                t.ao_ms,
                t.blur_ms,
                t.composite_ms
            ));
        }
        None => {
            ui.label("GPU pass times: no timestamp queries on this adapter");
        }
    }
    if !viewer.scene_label.is_empty() {
        ui.label(format!("{}: {}", viewer.scene_label, viewer.counts));
    }
    ui.label(&viewer.radius_readout);
    if let Some(loading) = &viewer.loading {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!(
                "loading {} ({:.1} s)",
                loading.path.display(),
                loading.started.elapsed().as_secs_f64()
            ));
        });
    }
    if !viewer.message.is_empty() {
        ui.label(&viewer.message);
    }
}

fn file_section(ui: &mut egui::Ui, viewer: &mut Viewer, actions: &mut Actions) {
    egui::CollapsingHeader::new("File").default_open(false).show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.text_edit_singleline(&mut viewer.open_path)
                .on_hover_text("Path of a molecule, mesh or volume file (or drop a file on the window).");
            if ui.button("Open").clicked() && !viewer.open_path.trim().is_empty() {
                actions.open = Some(PathBuf::from(viewer.open_path.trim()));
            }
        });
        ui.horizontal(|ui| {
            ui.text_edit_singleline(&mut viewer.state_path)
                .on_hover_text("TOML file holding the parameters and the camera.");
            if ui.button("Save").clicked() {
                actions.save_state = true;
            }
            if ui.button("Load").clicked() {
                actions.load_state = true;
            }
        });
        ui.horizontal(|ui| {
            ui.text_edit_singleline(&mut viewer.screenshot_path)
                .on_hover_text("PNG written by the screenshot button (or the P / F12 key).");
        });
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut viewer.screenshot_scale, 1..=8).text("x window"))
                .on_hover_text("Screenshot size as a multiple of the window: rendered offscreen, for figures.");
            if ui.button("Screenshot").clicked() {
                actions.screenshot = Some(viewer.screenshot_scale);
            }
        });
    });
}

fn view_section(ui: &mut egui::Ui, viewer: &mut Viewer, actions: &mut Actions) {
    egui::CollapsingHeader::new("View").default_open(true).show(ui, |ui| {
        ui.horizontal(|ui| {
            for (shown, name, tip) in [
                (Shown::Final, "final", "Shading x AO."),
                (Shown::Ao, "AO", "Ambient accessibility alone (white = open)."),
                (Shown::Depth, "depth", "Linear depth, near = white."),
                (Shown::Normal, "normal", "View-space normals as colours."),
            ] {
                ui.selectable_value(&mut viewer.shown, shown, name).on_hover_text(tip);
            }
        });
        ui.horizontal(|ui| {
            if ui
                .button("Reset view")
                .on_hover_text("Frame the scene's bounding sphere again (R).")
                .clicked()
            {
                actions.reset_view = true;
            }
            ui.checkbox(&mut viewer.state.camera.orthographic, "orthographic")
                .on_hover_text("Orthographic instead of perspective projection (O).");
            ui.checkbox(&mut viewer.fly, "fly")
                .on_hover_text("First-person: WASD moves, Q/E down/up, drag looks around (F).");
        });
        slider(
            ui,
            "field of view",
            "Vertical field of view in degrees.",
            &mut viewer.state.camera.fov_y_deg,
            10.0..=100.0,
        );
        slider(
            ui,
            "render scale",
            "The 3D view rendered at this fraction of its size and scaled up, for speed (0.5 by \
             default on a software adapter); screenshots are always rendered at full size.",
            &mut viewer.render_scale,
            0.25..=1.0,
        );
        ui.label("drag: rotate | right/middle drag: pan | wheel: zoom | double-click: centre on point")
            .on_hover_text("Keys of the original viewer: a AO, t colours, Up/Down radius, Left/Right step, PgUp/PgDn factor, Home/End max radius, ,/. directions, -/+ min cos.");
    });
}

fn ao_section(ui: &mut egui::Ui, viewer: &mut Viewer) {
    egui::CollapsingHeader::new("Ambient occlusion")
        .default_open(true)
        .show(ui, |ui| {
            let state = &mut viewer.state;
            ui.horizontal(|ui| {
                ui.checkbox(&mut state.ao_enabled, "AO")
                    .on_hover_text("Multiply the shading by AO (a).");
                ui.checkbox(&mut state.per_vertex, "per vertex")
                    .on_hover_text("The author's per-vertex variant: AO at mesh vertices, interpolated (meshes only).");
            });
            ui.horizontal(|ui| {
                ui.label("preset")
                    .on_hover_text("Replace every parameter below by a preset's values.");
                for preset in Preset::ALL {
                    if ui.button(preset.name()).on_hover_text("Apply this preset (and its estimator's blur).").clicked() {
                        state.ao = preset.params();
                        let blur = ssrao_core::BlurParams::for_estimator(state.ao.estimator);
                        (state.blur_radius, state.blur_depth_sigma) = (blur.radius, blur.depth_sigma);
                    }
                }
            });
            let p = &mut state.ao;
            combo(
                ui,
                "estimator",
                "The note's estimator (Eq. 1-4), the truth-matched horizon integral, or the visibility bitmask (each occluder only `depth ratio` times as deep as it is wide).",
                &mut p.estimator,
                &[
                    (Estimator::Seed, "seed (note)"),
                    (Estimator::HorizonIntegral, "horizon integral"),
                    (Estimator::VisibilityBitmask, "visibility bitmask"),
                ],
            );
            ui.label("Directions and steps");
            combo(
                ui,
                "layout",
                "Evenly spaced angles, or the author's square-perimeter layout (8 hw - 2 rays).",
                &mut p.layout,
                &[
                    (DirectionLayout::Even, "even"),
                    (DirectionLayout::SquarePerimeter, "square"),
                ],
            );
            slider(
                ui,
                "directions",
                "Number of screen-space directions N (Eq. 1).",
                &mut p.directions,
                1..=64,
            );
            ui.checkbox(&mut p.rotate_per_pixel, "rotate per pixel")
                .on_hover_text("Rotate the directions and offset the samples along them in 4x4 patterns (trades banding for noise the blur removes).");
            slider(ui, "steps", "Samples per direction at most.", &mut p.steps, 1..=128);
            slider(
                ui,
                "step px",
                "Base step in pixels; 0 spreads the steps over the radius.",
                &mut p.step_px,
                0.0..=16.0,
            );
            slider(
                ui,
                "step growth k",
                "Steps grow as k d^2 (0 = constant step).",
                &mut p.step_growth,
                0.0..=0.2,
            );
            ui.label("Radius");
            let mut mode = match p.radius {
                RadiusMode::ObjectFraction(_) => 0,
                RadiusMode::ViewFraction(_) => 1,
                RadiusMode::World(_) => 2,
            };
            let value = match p.radius {
                RadiusMode::ObjectFraction(v) | RadiusMode::ViewFraction(v) | RadiusMode::World(v) => v,
            };
            combo(
                ui,
                "radius mode",
                "MAX_LENGTH as a fraction of the projected bounding sphere, of the view diagonal, or a world radius.",
                &mut mode,
                &[(0, "object fraction"), (1, "view fraction"), (2, "world")],
            );
            let mut value = value;
            let range = if mode == 2 {
                viewer.bounds.1 * 1e-4..=viewer.bounds.1
            } else {
                0.001..=1.0
            };
            ui.add(egui::Slider::new(&mut value, range).logarithmic(true).text("radius"))
                .on_hover_text("The integration radius d_radius in the mode above.");
            p.radius = match mode {
                0 => RadiusMode::ObjectFraction(value),
                1 => RadiusMode::ViewFraction(value),
                _ => RadiusMode::World(value),
            };
            slider(
                ui,
                "max pixel radius",
                "Clamp of the ray length in pixels of a 720-row frame, scaled up for taller windows (the world radius scales with it).",
                &mut p.max_radius_px,
                1.0..=256.0,
            );
            ui.label("Occlusion term");
            slider(
                ui,
                "falloff target",
                "occ(d_max) / occ(0): sets B of Eq. 4.",
                &mut p.falloff_target,
                0.01..=1.0,
            );
            slider(
                ui,
                "min cos angle",
                "Samples closer than this to the tangent plane do not count (Eq. 3).",
                &mut p.min_cos_angle,
                -0.99..=0.99,
            );
            slider(
                ui,
                "thickness",
                "Horizon integral: how far behind its visible surface an occluder is assumed to extend, in units of the radius (0 = visible surfaces only).",
                &mut p.thickness,
                0.0..=4.0,
            );
            slider(
                ui,
                "depth ratio",
                "Visibility bitmask: how deep an occluder reaches behind its visible surface, as a multiple of its extent along the march.",
                &mut p.depth_ratio,
                0.0..=8.0,
            );
            slider(
                ui,
                "occlusion factor",
                "Scales the averaged occlusion before mapping.",
                &mut p.occlusion_factor,
                0.0..=8.0,
            );
            combo(
                ui,
                "normalisation",
                "Divide each ray by the samples that counted (author) or by the steps S (Eq. 2).",
                &mut p.normalization,
                &[
                    (Normalization::Hits, "hits (author)"),
                    (Normalization::Steps, "steps (Eq. 2)"),
                ],
            );
            combo(
                ui,
                "term",
                "N.(O-P)/|O-P| with the shaded normal, or with the occluder's normal.",
                &mut p.term,
                &[
                    (OcclusionTerm::Direction, "direction"),
                    (OcclusionTerm::OccluderNormal, "occluder normal"),
                ],
            );
            combo(
                ui,
                "mapping",
                "Occlusion to accessibility: 1 - smoothstep (author) or 1 - x.",
                &mut p.mapping,
                &[
                    (OutputMapping::Smoothstep, "smoothstep"),
                    (OutputMapping::Linear, "linear"),
                ],
            );
            combo(
                ui,
                "space",
                "Evaluate Eq. 3 with view-space positions or in screen space.",
                &mut p.space,
                &[(ComputeSpace::World, "world"), (ComputeSpace::Screen, "screen")],
            );
            combo(
                ui,
                "normals",
                "Shaded normals from the G-buffer or reconstructed from depth.",
                &mut p.normals,
                &[(NormalSource::GBuffer, "G-buffer"), (NormalSource::Depth, "from depth")],
            );
            if let Err(e) = p.validate() {
                ui.colored_label(egui::Color32::RED, e.to_string());
                *p = Preset::Default.params();
            }
        });
}

fn blur_and_shading(ui: &mut egui::Ui, viewer: &mut Viewer) {
    let state = &mut viewer.state;
    egui::CollapsingHeader::new("Blur").default_open(false).show(ui, |ui| {
        let mut on = state.blur_radius > 0;
        if ui
            .checkbox(&mut on, "blur")
            .on_hover_text("Edge-aware blur of the AO (removes the noise of the per-pixel rotation and step offsets).")
            .changed()
        {
            state.blur_radius = if on {
                ssrao_core::BlurParams::default().radius
            } else {
                0
            };
        }
        slider(
            ui,
            "radius",
            "Edge-aware blur radius in pixels of a 720-row frame, scaled like the pixel-radius clamp in taller windows and screenshots (0 = off).",
            &mut state.blur_radius,
            0..=8,
        );
        slider(
            ui,
            "depth tolerance",
            "Relative depth difference that halves a tap's weight.",
            &mut state.blur_depth_sigma,
            0.001..=0.2,
        );
        slider(
            ui,
            "normal power",
            "Exponent on normal agreement: higher keeps creases sharper.",
            &mut state.blur_normal_power,
            0.0..=32.0,
        );
    });
    egui::CollapsingHeader::new("Shading")
        .default_open(true)
        .show(ui, |ui| {
            let mut mode = state.shading_mode();
            let mut kind = match mode {
                ShadingMode::AoOnly => 0,
                ShadingMode::Flat => 1,
                ShadingMode::Lambert => 2,
                ShadingMode::SphericalHarmonics(_) => 3,
            };
            combo(
                ui,
                "mode",
                "AO only, flat colour, Lambert headlight, or spherical-harmonic light probe (all x AO).",
                &mut kind,
                &[(0, "AO only"), (1, "flat"), (2, "Lambert"), (3, "light probe")],
            );
            let mut probe = match mode {
                ShadingMode::SphericalHarmonics(p) => PROBES.iter().position(|q| q.name == p.name).unwrap_or(0),
                _ => 0,
            };
            if kind == 3 {
                let names: Vec<(usize, &str)> = PROBES.iter().enumerate().map(|(i, p)| (i, p.name)).collect();
                combo(
                    ui,
                    "probe",
                    "Ramamoorthi & Hanrahan's irradiance probes.",
                    &mut probe,
                    &names,
                );
            }
            mode = match kind {
                0 => ShadingMode::AoOnly,
                1 => ShadingMode::Flat,
                2 => ShadingMode::Lambert,
                _ => ShadingMode::SphericalHarmonics(&PROBES[probe]),
            };
            state.shading = mode.to_string();
            ui.checkbox(&mut state.colors_enabled, "colours")
                .on_hover_text("Surface colours (off: white), the original viewer's texture toggle (t).");
            ui.horizontal(|ui| {
                ui.color_edit_button_rgb(&mut state.background)
                    .on_hover_text("Background colour of the view and of screenshots (as render --background).");
                ui.label("background");
            });
        });
}
