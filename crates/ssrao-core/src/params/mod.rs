//! Every knob of the note and of its author's implementation, with the equation it belongs to.
//!
//! Equation numbers refer to Varetto, *Notes on Real-time Ambient Occlusion with screen space
//! ray-casting* (2009): (1) average over N directions, (2) average along a ray, (3) the occlusion
//! of one sample, (4) the falloff `f(d) = B d^2 + 1`.

mod knobs;
mod presets;
#[cfg(feature = "serde")]
mod serde;

pub use knobs::{knob, Choice, Domain, Knob, KnobValue, Range, Section, Slider, KNOBS};
pub use presets::Preset;

/// Which quantity is estimated from the marched samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimator {
    /// The note's estimator: Eq. 3 over the samples that rise above the horizon, Eq. 2 and Eq. 1.
    Seed,
    /// The quantity ray-traced AO measures, cosine-weighted visibility with a hard cutoff at the
    /// world radius: per direction, the horizon from every sample within R, then the visible arc
    /// integrated in closed form about the normal projected into the slice (Jimenez et al. 2016,
    /// "Practical Real-Time Strategies for Accurate Indirect Occlusion"). Occlusion = 1 -
    /// visibility, then `occlusion_factor` and the mapping as for the seed estimator.
    HorizonIntegral,
    /// Cosine-weighted visibility with a hard cutoff at the world radius, like
    /// [`Estimator::HorizonIntegral`], but each half-slice keeps a visibility bitmask of 32
    /// sectors instead of one horizon (Therrien, Levesque & Gilet 2023, "Screen Space Indirect
    /// Lighting with Visibility Bitmask"): a sample occludes only the sectors between its front
    /// surface and a point behind it, so a thin occluder (a railing, a wall lamp, a bond stick)
    /// hides only its own angular extent, where a horizon hides everything below it. How deep
    /// behind its surface an occluder reaches is not in a depth buffer; ssrao estimates it per
    /// occluder: consecutive samples of a march that lie on one continuous surface form one
    /// occluder, assumed [`AoParams::depth_ratio`] times as deep as its extent along the march
    /// (a sphere is as deep as it is wide, a bar seen across is thin). The occluded sector runs
    /// are integrated in closed form.
    VisibilityBitmask,
}

impl Estimator {
    /// Whether the estimator integrates cosine-weighted visibility (the horizon integral or the
    /// bitmask), as opposed to the note's Eq. 1-4.
    pub fn is_visibility(self) -> bool {
        matches!(self, Estimator::HorizonIntegral | Estimator::VisibilityBitmask)
    }
}

/// How the screen-space directions of Eq. 1 are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectionLayout {
    /// `directions` rays at evenly spaced angles `2 pi i / N` (optionally rotated per pixel).
    Even,
    /// The author's layout: integer points on the perimeter of a square of half-width
    /// `hw = max(1, directions / 8)`. ssrao traces the symmetric set of `8 hw - 2` rays that the
    /// author's shader divides by: every perimeter point except the horizontal-axis pair
    /// `(+-hw, 0)` (see ARCHITECTURE.md for why, and for the author's loop bug it replaces).
    SquarePerimeter,
}

/// Where the integration radius (the note's `MAX_LENGTH`) comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadiusMode {
    /// World radius `R = fraction * scene bounding-sphere radius`, projected to pixels at the
    /// shaded point (the author's default, recomputed every frame).
    ObjectFraction(f32),
    /// Pixel radius `= fraction * viewport diagonal`; `R` is unprojected at the shaded point.
    ViewFraction(f32),
    /// An absolute world radius `R`, projected at the shaded point (used to compare with
    /// ray-traced AO at a matched radius).
    World(f32),
}

/// Which vector Eq. 3 dots with the sample direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OcclusionTerm {
    /// `max(0, N_P . (O - P) / |O - P|)`: the note's Eq. 3 as written (default).
    Direction,
    /// The note's variant "the normal at O can be used instead": `max(0, N_O . (P - O) / |P - O|)`,
    /// i.e. how squarely the occluder faces the shaded point. This reading leaves an open plane
    /// unoccluded (`N_O` is perpendicular to in-plane offsets) and darkens creases.
    OccluderNormal,
}

/// How the samples of one ray are averaged (Eq. 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Normalization {
    /// The author's code: divide each ray's sum by the number of samples that contributed
    /// (`max(1, hits)`).
    Hits,
    /// The note's Eq. 2: divide by the number of steps `S` of the ray.
    Steps,
}

/// How the averaged occlusion becomes the output value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputMapping {
    /// The author's code: `1 - smoothstep(0, 1, occlusion * factor)`.
    Smoothstep,
    /// `1 - clamp(occlusion * factor, 0, 1)`.
    Linear,
}

/// Where the vector `O - P` of Eq. 3 is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ComputeSpace {
    /// From view-space positions (stored or unprojected): exact (default).
    World,
    /// "All the computation can be carried on in screen space": `O - P` is built from the pixel
    /// offset and the horizon-key difference in a projective screen frame where planes stay
    /// planes (so open planes stay exactly unoccluded), with no per-sample unprojection; the
    /// falloff distance is the screen length over the shaded point's pixels-per-unit.
    Screen,
}

/// Where the shaded point's normal comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalSource {
    /// The G-buffer's normals (default).
    GBuffer,
    /// Estimated from depth ("computed on the fly from the tangent space").
    Depth,
}

/// At what resolution the AO is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resolution {
    /// Every pixel of the frame (default).
    Full,
    /// On a G-buffer of half the width and height (each pixel the same corner of the 2x2 it
    /// covers), then brought back to every pixel by a depth-aware upsample that takes no value
    /// from across a depth edge ([`crate::kernel::half`]): about a quarter of the cost.
    Half,
}

/// Parameters of the ambient-occlusion estimator. One struct, shared by the CPU reference and
/// the GPU shader. Output convention: **ambient accessibility**, 1 = open, 0 = fully occluded.
///
/// Each field is described once, in the knob table ([`KNOBS`]: its name on the command line and
/// in saved states, its domain, its documentation), from which validation, the CLI, the viewer's
/// panel and the TOML form of a parameter set are derived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AoParams {
    /// Knob `estimator`: the note's estimator or a truth-matched one.
    pub estimator: Estimator,
    /// Knob `resolution`: the AO at every pixel or on a half-resolution G-buffer, upsampled.
    pub resolution: Resolution,
    /// Knob `layout`: the direction layout of Eq. 1.
    pub layout: DirectionLayout,
    /// Knob `directions`: the number of directions N of Eq. 1 (`SquarePerimeter`: the author's
    /// `num_samples`).
    pub directions: u32,
    /// Knob `rotate`: rotate the directions, and offset the samples along them, per pixel
    /// ([`crate::directions::step_jitter`]).
    pub rotate_per_pixel: bool,
    /// Knob `steps`: the most steps `S` a ray takes (Eq. 2).
    pub steps: u32,
    /// Knob `step-px`: the base step in pixels (the author's `dstep`); 0 = `pixel_radius / steps`.
    pub step_px: f32,
    /// Knob `step-growth`: `k` of the varying step `step(d) = step_px + k d^2`.
    pub step_growth: f32,
    /// Knobs `radius-mode`, `radius-fraction`, `radius-world`: the integration radius
    /// (`MAX_LENGTH`) and its mode.
    pub radius: RadiusMode,
    /// Knob `max-radius-px`: the pixel radius is clamped to `[1, max_radius_px]` (the world radius
    /// scaled by the same factor); above [`MAX_PIXEL_RADIUS`] it acts as that.
    pub max_radius_px: f32,
    /// Knob `clamp-reference-height`: `max_radius_px` counts pixels of a frame this many pixels
    /// high ([`AoParams::max_radius_px_for`]); 0 = an absolute clamp.
    pub clamp_reference_height: f32,
    /// Knob `falloff-target`: `occ(d_max) / occ(0)` of Eq. 4, which sets B.
    pub falloff_target: f32,
    /// Knob `term`: which vector Eq. 3 dots the direction with.
    pub term: OcclusionTerm,
    /// Knob `min-cos-angle`: a sample counts only where its cosine term exceeds this (Eq. 3).
    pub min_cos_angle: f32,
    /// Knob `normalization`: the per-ray average of Eq. 2.
    pub normalization: Normalization,
    /// Knob `occlusion-factor`: multiplies the averaged occlusion before the output mapping.
    pub occlusion_factor: f32,
    /// Knob `mapping`: occlusion to accessibility.
    pub mapping: OutputMapping,
    /// Knob `space`: where `O - P` of Eq. 3 is formed.
    pub space: ComputeSpace,
    /// Knob `normals`: where the shaded point's normal comes from.
    pub normals: NormalSource,
    /// Knob `thickness`: the horizon integral's occluder thickness behind its visible surface, in
    /// units of the world radius.
    pub thickness: f32,
    /// Knob `depth-ratio`: the bitmask's occluder depth behind its visible surface, as a multiple
    /// of its extent along the march.
    pub depth_ratio: f32,
}

/// [`AoParams::depth_ratio`] of the presets (and of saved parameter sets that predate it).
pub const DEFAULT_DEPTH_RATIO: f32 = 2.0;

/// [`AoParams::thickness`] of the presets (and of saved parameter sets that predate it).
pub const DEFAULT_THICKNESS: f32 = 0.75;

/// The largest pixel radius the kernels take, whatever the clamp: 65536 pixels, nearly three
/// times the diagonal of the largest frame (16384 x 16384). The CPU kernel keeps one tap table
/// slot per quarter pixel of radius, so a clamp of 10^7 (meant as "no clamp") would otherwise
/// ask for tens of gigabytes.
pub const MAX_PIXEL_RADIUS: f32 = 65536.0;

/// The pixel-radius clamp a radius given in world units runs with where no clamp is given (the
/// CLI's `--radius-world` without `--max-radius-px`, the Python package's `radius_world`
/// without `max_radius_px`): none in practice, so the radius asked for is the radius marched, as
/// the reference traces it. 4096 pixels keeps the GPU's table of sample distances within a
/// storage binding (17 MB for the default preset).
pub const WORLD_RADIUS_CLAMP: f32 = 4096.0;

/// The presets' [`AoParams::clamp_reference_height`]: their clamps were measured and tuned on
/// 720-pixel-high frames (BENCHMARKS.md), where the object-fraction radius of a framed object
/// (about 27 pixels) stays inside the 32-pixel clamp.
pub const CLAMP_REFERENCE_HEIGHT: f32 = 720.0;

impl Default for AoParams {
    fn default() -> Self {
        Preset::Default.params()
    }
}

/// A parameter value outside its domain.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A value outside its allowed range.
    #[error("{name} must be {expected}, got {value}")]
    OutOfRange {
        /// Parameter name as on the command line.
        name: &'static str,
        /// Human-readable domain.
        expected: String,
        /// The rejected value.
        value: String,
    },
}

/// Upper bound on steps per ray: keeps a mistyped value from hanging a frame.
pub const MAX_STEPS: u32 = 1024;
/// Upper bound on directions per pixel.
pub const MAX_DIRECTIONS: u32 = 256;

impl AoParams {
    /// Checks every parameter against its domain ([`KNOBS`]): the first out of range is the error.
    pub fn validate(&self) -> Result<(), ParamError> {
        KNOBS.iter().try_for_each(|knob| knob.check(self))
    }

    /// The pixel-radius clamp of a frame `height` pixels high: `max_radius_px`, scaled by
    /// `height / clamp_reference_height` where that exceeds 1, at most [`MAX_PIXEL_RADIUS`].
    pub fn max_radius_px_for(&self, height: u32) -> f32 {
        (self.max_radius_px * self.clamp_scale_for(height)).min(MAX_PIXEL_RADIUS)
    }

    /// How many times longer every pixel length is in a frame `height` pixels high than in the
    /// reference frame: `max_radius_px_for(height) / max_radius_px` (1 with an absolute clamp or
    /// a frame no taller than the reference). The blur radius scales by it
    /// ([`crate::BlurParams::scaled`]), so that a 4K figure is blurred as its 720-row preview is.
    pub fn clamp_scale_for(&self, height: u32) -> f32 {
        if self.clamp_reference_height > 0.0 {
            (height as f32 / self.clamp_reference_height).max(1.0)
        } else {
            1.0
        }
    }

    /// These parameters with the clamp of a frame `height` pixels high made absolute: what the
    /// kernels (CPU and WGSL) run with.
    pub fn with_clamp_for(&self, height: u32) -> AoParams {
        AoParams {
            max_radius_px: self.max_radius_px_for(height),
            clamp_reference_height: 0.0,
            ..*self
        }
    }

    /// The parameters that give a frame rendered `factor` times larger on each side (to be
    /// reduced to an `output_height`-row image) the look of the output frame: every length in
    /// pixels scales with the frame (the clamp of the output height, the base step) and the
    /// step growth `k` of `step(d) = k d^2` divides by the factor, so each sample lands where it
    /// lands in the output frame; the radius modes scale by themselves.
    pub fn for_supersampling(&self, output_height: u32, factor: u32) -> AoParams {
        let factor = factor.max(1) as f32;
        let output = self.with_clamp_for(output_height);
        AoParams {
            max_radius_px: (output.max_radius_px * factor).min(MAX_PIXEL_RADIUS),
            step_px: self.step_px * factor,
            step_growth: self.step_growth / factor,
            ..output
        }
    }

    /// The parameters that give the AO of a half-resolution G-buffer of a frame `height` pixels
    /// high (made by [`crate::kernel::half::downsample`]) the look of the full frame's, as
    /// [`AoParams::for_supersampling`] does the other way: lengths in pixels halve and the step
    /// growth doubles, so each sample lands where it lands in the full frame. The result computes
    /// at full resolution, of the reduced frame.
    pub fn for_half_resolution(&self, height: u32) -> AoParams {
        let full = self.with_clamp_for(height);
        AoParams {
            resolution: Resolution::Full,
            max_radius_px: (full.max_radius_px * 0.5).max(1.0),
            step_px: full.step_px * 0.5,
            step_growth: full.step_growth * 2.0,
            ..full
        }
    }

    /// The parameters that give a frame rendered with a guard band (`guarded`, from
    /// [`crate::Camera::with_guard_band`] of `camera`) the radii of the frame itself: a
    /// view-fraction radius is a fraction of the viewport diagonal, which the guard band
    /// enlarges, and the clamp is fixed at the frame's (the guarded frame is taller); the other
    /// modes do not depend on the image size.
    pub fn for_guard_band(&self, camera: &crate::Camera, guarded: &crate::Camera) -> AoParams {
        let radius = match self.radius {
            RadiusMode::ViewFraction(fraction) => {
                RadiusMode::ViewFraction(fraction * camera.viewport_diagonal() / guarded.viewport_diagonal())
            }
            other => other,
        };
        AoParams {
            radius,
            ..self.with_clamp_for(camera.height)
        }
    }

    /// Eq. 4's coefficient: `B` such that `1 / (B d_max^2 + 1) = falloff_target`.
    pub fn falloff_b(&self, world_radius: f32) -> f32 {
        (1.0 / self.falloff_target - 1.0) / (world_radius * world_radius).max(1e-30)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Camera, Projection};
    use glam::Vec3;

    #[test]
    fn the_clamp_scales_above_its_reference_height_only() {
        let params = Preset::Default.params();
        assert_eq!(params.clamp_reference_height, CLAMP_REFERENCE_HEIGHT);
        assert_eq!(params.max_radius_px_for(160), 32.0);
        assert_eq!(params.max_radius_px_for(720), 32.0);
        assert_eq!(params.max_radius_px_for(1080), 48.0);
        assert_eq!(params.max_radius_px_for(4320), 192.0);
        let resolved = params.with_clamp_for(2160);
        assert_eq!((resolved.max_radius_px, resolved.clamp_reference_height), (96.0, 0.0));
        // Resolved once, it stays put.
        assert_eq!(resolved.with_clamp_for(4320), resolved);
        // A clamp meant as none is the largest radius the kernels take, at any height.
        let unclamped = AoParams {
            max_radius_px: 1e30,
            ..params
        };
        assert_eq!(unclamped.max_radius_px_for(160), MAX_PIXEL_RADIUS);
        assert_eq!(unclamped.with_clamp_for(16384).max_radius_px, MAX_PIXEL_RADIUS);
        assert_eq!(unclamped.for_supersampling(720, 4).max_radius_px, MAX_PIXEL_RADIUS);
        // The author's shader clamps in absolute pixels.
        assert_eq!(Preset::Author.params().max_radius_px_for(4320), 32.0);
        let invalid = AoParams {
            clamp_reference_height: -1.0,
            ..params
        };
        assert!(invalid.validate().is_err());
    }

    #[test]
    fn supersampling_keeps_every_sample_in_place() {
        let params = AoParams {
            step_px: 1.5,
            step_growth: 0.06,
            ..Preset::Author.params()
        };
        let fine = params.for_supersampling(480, 3);
        let (mut coarse_taps, mut fine_taps) = (Vec::new(), Vec::new());
        crate::tap_distances(&params, 30.0, &mut coarse_taps);
        crate::tap_distances(&fine, 90.0, &mut fine_taps);
        assert_eq!(coarse_taps.len(), fine_taps.len());
        for (c, f) in coarse_taps.iter().zip(&fine_taps) {
            assert!((f - 3.0 * c).abs() < 1e-3 * f, "{c} px -> {f} px");
        }
        assert_eq!(fine.max_radius_px, 96.0);
        // A preset's clamp is resolved at the output height first.
        assert_eq!(Preset::Default.params().for_supersampling(1080, 2).max_radius_px, 96.0);
    }

    #[test]
    fn the_clamp_scale_follows_frames_taller_than_the_reference() {
        let params = Preset::Default.params();
        assert_eq!(params.clamp_scale_for(480), 1.0);
        assert_eq!(params.clamp_scale_for(720), 1.0);
        assert_eq!(params.clamp_scale_for(1080), 1.5);
        assert_eq!(params.clamp_scale_for(2160), 3.0);
        assert_eq!(
            params.max_radius_px_for(2160),
            params.max_radius_px * params.clamp_scale_for(2160)
        );
        assert_eq!(Preset::Author.params().clamp_scale_for(2160), 1.0, "an absolute clamp");
    }

    #[test]
    fn a_guard_band_keeps_the_frames_clamp() {
        let camera = Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 45.0 },
            width: 3840,
            height: 2160,
            near: 0.1,
            far: 100.0,
        };
        let guarded = camera.with_guard_band(96);
        let params = Preset::Default.params().for_guard_band(&camera, &guarded);
        assert_eq!(params.max_radius_px_for(guarded.height), 96.0);
    }
}
