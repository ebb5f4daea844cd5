//! The viewer's parameter set and camera, saved and loaded as a small TOML file.

use super::orbit::OrbitCamera;
use ssrao_core::{AoParams, BlurParams, ShadingMode};

/// What the panel controls, as saved.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct ViewState {
    /// AO on (off shows the shading alone).
    pub ao_enabled: bool,
    /// Surface colours on (off: white, like the original viewer's texture toggle).
    pub colors_enabled: bool,
    /// Shading mode, as on the command line (`ao`, `flat`, `lambert`, `sh:PROBE`).
    pub shading: String,
    /// Blur radius in pixels (0 = off).
    pub blur_radius: u32,
    /// Blur depth tolerance (relative).
    pub blur_depth_sigma: f32,
    /// Blur normal exponent.
    pub blur_normal_power: f32,
    /// The per-vertex variant on meshes.
    pub per_vertex: bool,
    /// Every AO parameter.
    pub ao: AoParams,
    /// The camera.
    pub camera: OrbitCamera,
    /// Background colour, linear RGB (white in states saved before it was kept).
    #[serde(default = "white")]
    pub background: [f32; 3],
    /// Silhouette outlines (as render --outline; off in states saved before they were kept).
    #[serde(default)]
    pub outline: bool,
}

fn white() -> [f32; 3] {
    [1.0; 3]
}

impl ViewState {
    /// The blur parameters.
    pub fn blur(&self) -> BlurParams {
        BlurParams {
            radius: self.blur_radius,
            depth_sigma: self.blur_depth_sigma,
            normal_power: self.blur_normal_power,
        }
    }

    /// The shading mode (Lambert if the saved name is unknown).
    pub fn shading_mode(&self) -> ShadingMode {
        self.shading.parse().unwrap_or(ShadingMode::Lambert)
    }

    /// TOML text of the state.
    pub fn to_toml(&self) -> Result<String, String> {
        toml::to_string_pretty(self).map_err(|e| e.to_string())
    }

    /// Parses a saved state; the error names what is wrong.
    pub fn from_toml(text: &str) -> Result<ViewState, String> {
        let state: ViewState = toml::from_str(text).map_err(|e| e.to_string())?;
        state.ao.validate().map_err(|e| e.to_string())?;
        Ok(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ssrao_core::params::RadiusMode;

    #[test]
    fn state_round_trips_through_toml() {
        let scene = ssrao_scene::builtin::room();
        let state = ViewState {
            ao_enabled: true,
            colors_enabled: false,
            shading: "sh:st-peters".into(),
            blur_radius: 3,
            blur_depth_sigma: 0.05,
            blur_normal_power: 4.0,
            per_vertex: false,
            ao: AoParams {
                radius: RadiusMode::World(0.75),
                directions: 12,
                ..ssrao_core::Preset::Author.params()
            },
            camera: OrbitCamera::framing(&scene, 640, 480),
            background: [0.0, 0.1, 0.2],
            outline: true,
        };
        let text = state.to_toml().unwrap();
        assert!(text.contains("directions = 12"), "{text}");
        assert_eq!(ViewState::from_toml(&text).unwrap(), state);
        // A state saved before the background was kept loads with white.
        let mut table: toml::Table = toml::from_str(&text).unwrap();
        assert!(table.remove("background").is_some(), "{text}");
        let without = toml::to_string(&table).unwrap();
        assert_eq!(ViewState::from_toml(&without).unwrap().background, [1.0; 3]);
        // ... and one saved before outlines were kept, without them.
        assert!(table.remove("outline").is_some(), "{text}");
        let without = toml::to_string(&table).unwrap();
        assert!(!ViewState::from_toml(&without).unwrap().outline);
        let broken = text.replace("directions = 12", "directions = 0");
        assert!(ViewState::from_toml(&broken).unwrap_err().contains("directions"));
        assert!(ViewState::from_toml("not toml [").is_err());
    }

    /// A state as the viewer saved it before the knob table (serde's field names: the radius as a
    /// table, `rotate-per-pixel`, long option names), and one that predates the clamp's reference
    /// height, load with their parameters; a misspelt knob is refused by name.
    #[test]
    fn states_saved_in_the_older_form_still_load() {
        let older = r#"
ao-enabled = true
colors-enabled = true
shading = "lambert"
blur-radius = 1
blur-depth-sigma = 0.01
blur-normal-power = 8.0
per-vertex = false

[ao]
estimator = "visibility-bitmask"
layout = "square-perimeter"
directions = 8
rotate-per-pixel = false
steps = 32
step-px = 1.0
step-growth = 0.0
max-radius-px = 32.0
falloff-target = 0.5263158
term = "occluder-normal"
min-cos-angle = 0.2
normalization = "steps"
occlusion-factor = 1.0
mapping = "smoothstep"
space = "screen"
normals = "g-buffer"

[ao.radius]
view-fraction = 0.05

[camera]
"#;
        let camera = toml::to_string(&OrbitCamera::framing(&ssrao_scene::builtin::room(), 64, 48)).unwrap();
        let state = ViewState::from_toml(&format!("{older}{camera}")).unwrap();
        let expected = AoParams {
            estimator: ssrao_core::Estimator::VisibilityBitmask,
            layout: ssrao_core::DirectionLayout::SquarePerimeter,
            rotate_per_pixel: false,
            steps: 32,
            step_px: 1.0,
            radius: RadiusMode::ViewFraction(0.05),
            // Older than the field: an absolute clamp, as it rendered then.
            clamp_reference_height: 0.0,
            term: ssrao_core::OcclusionTerm::OccluderNormal,
            normalization: ssrao_core::Normalization::Steps,
            occlusion_factor: 1.0,
            mapping: ssrao_core::OutputMapping::Smoothstep,
            space: ssrao_core::ComputeSpace::Screen,
            ..ssrao_core::Preset::Default.params()
        };
        assert_eq!(state.ao, expected);
        assert_eq!(state.background, [1.0; 3]);
        let misspelt = format!("{older}{camera}").replace("steps = 32", "stepz = 32");
        let error = ViewState::from_toml(&misspelt).unwrap_err();
        assert!(error.contains("unknown parameter 'stepz'"), "{error}");
    }
}
