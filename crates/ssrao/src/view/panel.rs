//! The egui panel: every AO parameter, grouped, each with a one-sentence tooltip; the HUD.

use super::{Shown, Viewer};
use ssrao_core::params::{AoParams, Domain, Knob, KnobValue, Section, Slider, KNOBS};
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

/// The widget of one knob of the table: a slider, a checkbox or a combo box by its domain, its
/// label and tooltip from the table; an optional knob (a world radius) gets a checkbox that
/// takes it into and out of effect, switched on at a tenth of the scene radius. A knob not in
/// effect (a fraction under a world radius) is not shown.
fn knob_widget(ui: &mut egui::Ui, knob: &Knob, params: &mut AoParams, scene_radius: f32) {
    if knob.is_optional() {
        let mut on = knob.get(params).is_some();
        if ui.checkbox(&mut on, knob.label).on_hover_text(knob.summary).changed() {
            if on {
                let _ = knob.set(params, KnobValue::Real(0.1 * scene_radius));
            } else {
                knob.unset(params);
            }
        }
    }
    let Some(value) = knob.get(params) else {
        return;
    };
    let (label, tip) = (knob.label, knob.summary);
    let changed = match (knob.domain, value) {
        (Domain::Count { slider, .. }, KnobValue::Count(mut v)) => {
            slider_widget(ui, label, tip, &mut v, slider.0..=slider.1, false);
            KnobValue::Count(v)
        }
        (Domain::Real { slider, .. }, KnobValue::Real(mut v)) => {
            match slider {
                Slider::Linear(low, high) => slider_widget(ui, label, tip, &mut v, low..=high, false),
                Slider::Log(low, high) => slider_widget(ui, label, tip, &mut v, low..=high, true),
                Slider::SceneRadius(low, high) => {
                    slider_widget(ui, label, tip, &mut v, low * scene_radius..=high * scene_radius, true)
                }
                Slider::Hidden => return,
            }
            KnobValue::Real(v)
        }
        (Domain::Flag, KnobValue::Flag(mut v)) => {
            if knob.is_optional() {
                return;
            }
            ui.checkbox(&mut v, label).on_hover_text(tip);
            KnobValue::Flag(v)
        }
        (Domain::Choice(options), KnobValue::Choice(mut i)) => {
            let labels: Vec<(usize, &str)> = options.iter().map(|o| o.label).enumerate().collect();
            combo(ui, label, tip, &mut i, &labels);
            KnobValue::Choice(i)
        }
        _ => return,
    };
    if changed != value {
        // The widgets stay inside the knob's domain; a value outside it is not taken.
        let _ = knob.set(params, changed);
    }
}

fn slider_widget<N: egui::emath::Numeric>(
    ui: &mut egui::Ui,
    label: &str,
    tip: &str,
    value: &mut N,
    range: std::ops::RangeInclusive<N>,
    logarithmic: bool,
) {
    ui.add(egui::Slider::new(value, range).logarithmic(logarithmic).text(label))
        .on_hover_text(tip);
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
                (
                    Shown::Ao,
                    "AO",
                    "Ambient accessibility alone (white = open), on a grey background.",
                ),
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
            .on_hover_text(
                "Keys of the original viewer: a AO, t colours, Up/Down radius, \
                Left/Right step, PgUp/PgDn factor, Home/End max radius, ,/. directions, -/+ min \
                cos.",
            );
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
                    if ui
                        .button(preset.name())
                        .on_hover_text("Apply this preset (and its estimator's blur).")
                        .clicked()
                    {
                        state.ao = preset.params();
                        let blur = ssrao_core::BlurParams::for_estimator(state.ao.estimator);
                        (state.blur_radius, state.blur_depth_sigma) = (blur.radius, blur.depth_sigma);
                    }
                }
            });
            let p = &mut state.ao;
            for (section, heading) in [
                (Section::Estimator, None),
                (Section::Directions, Some("Directions and steps")),
                (Section::Radius, Some("Radius")),
                (Section::Occlusion, Some("Occlusion term")),
            ] {
                if let Some(heading) = heading {
                    ui.label(heading);
                }
                for knob in KNOBS.iter().filter(|knob| knob.section == section) {
                    knob_widget(ui, knob, p, viewer.bounds.1);
                }
            }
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
            "Edge-aware blur radius in pixels of a 720-row frame, scaled like the pixel-radius \
                clamp in taller windows and screenshots (0 = off).",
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
            ui.checkbox(&mut state.outline, "outlines").on_hover_text(
                "Depth-aware silhouette lines where the surface steps away from the one behind it \
                 (as render --outline).",
            );
            ui.horizontal(|ui| {
                ui.color_edit_button_rgb(&mut state.background)
                    .on_hover_text("Background colour of the view and of screenshots (as render --background).");
                ui.label("background");
            });
        });
}
