//! What the mouse and keys do: orbit, pan, zoom, fly, picking a point, the original viewer's keys,
//! and the panel's requests.

use super::*;

impl Viewer {
    pub(super) fn handle_actions(&mut self, actions: panel::Actions) {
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

    pub(super) fn apply_fly_keys(&mut self, dt: f32) {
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
    pub(super) fn key(&mut self, key: &Key) {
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
            // The knobs the keys change, as the panel and `--help` name them.
            let knobs: Vec<String> = [
                "radius-fraction",
                "radius-world",
                "step-px",
                "occlusion-factor",
                "max-radius-px",
                "directions",
                "min-cos-angle",
            ]
            .iter()
            .filter_map(|name| {
                let knob = ssrao_core::params::knob(name)?;
                Some(format!("{} {}", knob.name, knob.format(knob.get(p)?)))
            })
            .collect();
            crate::output::report!(
                "ao {} | colours {} | {}",
                if self.state.ao_enabled { "on" } else { "off" },
                if self.state.colors_enabled { "on" } else { "off" },
                knobs.join(" | ")
            );
        }
    }

    /// Double-click: re-centre the orbit on the surface point under the cursor.
    pub(super) fn pick(&mut self) {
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
pub(super) fn target_pixel(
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

pub(super) fn adjust_radius(p: &mut AoParams, delta: f32) {
    use ssrao_core::params::RadiusMode;
    p.radius = match p.radius {
        RadiusMode::ObjectFraction(f) => RadiusMode::ObjectFraction((f + delta).max(0.001)),
        RadiusMode::ViewFraction(f) => RadiusMode::ViewFraction((f + delta).max(0.001)),
        RadiusMode::World(r) => RadiusMode::World((r * (1.0 + delta * 10.0)).max(f32::MIN_POSITIVE)),
    };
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
