//! Every knob of the note and of its author's implementation, with the equation it belongs to.
//!
//! Equation numbers refer to Varetto, *Notes on Real-time Ambient Occlusion with screen space
//! ray-casting* (2009): (1) average over N directions, (2) average along a ray, (3) the occlusion
//! of one sample, (4) the falloff `f(d) = B d^2 + 1`.

use std::fmt;
use std::str::FromStr;

/// Which quantity is estimated from the marched samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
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
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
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
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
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
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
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
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Normalization {
    /// The author's code: divide each ray's sum by the number of samples that contributed
    /// (`max(1, hits)`).
    Hits,
    /// The note's Eq. 2: divide by the number of steps `S` of the ray.
    Steps,
}

/// How the averaged occlusion becomes the output value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum OutputMapping {
    /// The author's code: `1 - smoothstep(0, 1, occlusion * factor)`.
    Smoothstep,
    /// `1 - clamp(occlusion * factor, 0, 1)`.
    Linear,
}

/// Where the vector `O - P` of Eq. 3 is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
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
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum NormalSource {
    /// The G-buffer's normals (default).
    GBuffer,
    /// Estimated from depth ("computed on the fly from the tangent space").
    Depth,
}

/// Parameters of the ambient-occlusion estimator. One struct, shared by the CPU reference and
/// the GPU shader. Output convention: **ambient accessibility**, 1 = open, 0 = fully occluded.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub struct AoParams {
    /// The estimator (the note's, or the truth-matched horizon integral).
    pub estimator: Estimator,
    /// Eq. 1: direction layout.
    pub layout: DirectionLayout,
    /// Eq. 1: number of directions N (`Even`), or the author's `num_samples` (`SquarePerimeter`).
    pub directions: u32,
    /// Eq. 1: rotate the evenly spaced directions per pixel by a 4x4 interleaved pattern, and
    /// offset the samples along each ray by a second one ([`crate::directions::step_jitter`]):
    /// turns the banding of fixed directions and distances into high-frequency noise that the
    /// blur removes.
    pub rotate_per_pixel: bool,
    /// Eq. 2: the most steps `S` a ray takes.
    pub steps: u32,
    /// Eq. 2: base step in pixels (the author's `dstep`); 0 = `pixel_radius / steps`.
    pub step_px: f32,
    /// Varying step `step(d) = step_px + k d^2` (d in pixels along the ray); 0 = constant step.
    pub step_growth: f32,
    /// The integration radius (`MAX_LENGTH`) and its mode.
    pub radius: RadiusMode,
    /// The pixel radius is clamped to `[1, max_radius_px]`; the world radius is scaled by the same
    /// factor so that B (Eq. 4) stays consistent. A clamp above [`MAX_PIXEL_RADIUS`] (after the
    /// frame-height scaling) acts as that: no ray that long stays in any image.
    pub max_radius_px: f32,
    /// `max_radius_px` counts pixels of a frame this many pixels high: a taller frame scales the
    /// clamp by `height / clamp_reference_height` ([`AoParams::max_radius_px_for`]), so that a
    /// figure rendered at 4K or 8K shows the AO of the same view at the reference size, only
    /// sharper (at the same taps per pixel), instead of the contact shadows alone that a fixed
    /// pixel clamp leaves at high resolution. Shorter frames keep `max_radius_px` (a clamp of a
    /// few pixels shows no AO). 0 = the clamp is absolute (the author's shader, and saved
    /// parameter sets that predate this field: they render as they did).
    #[cfg_attr(feature = "serde", serde(default))]
    pub clamp_reference_height: f32,
    /// Eq. 4: `occ(d_max) / occ(0)`; B is chosen so this holds. The author's value is `1 / 1.9`.
    pub falloff_target: f32,
    /// Eq. 3: which vector the direction is dotted with.
    pub term: OcclusionTerm,
    /// Eq. 3: a sample counts only where its cosine term exceeds this (author: 0.2, about 78
    /// degrees from the normal). It also rejects the near-tangent samples that depth precision
    /// produces on flat surfaces.
    pub min_cos_angle: f32,
    /// Eq. 2: per-ray averaging.
    pub normalization: Normalization,
    /// Multiplier on the averaged occlusion before the output mapping (author: 1; presets other
    /// than `author` use 3, chosen by measurement).
    pub occlusion_factor: f32,
    /// Output mapping.
    pub mapping: OutputMapping,
    /// Space in which `O - P` is formed.
    pub space: ComputeSpace,
    /// Source of the shaded point's normal.
    pub normals: NormalSource,
    /// Horizon integral: how far behind its visible surface an occluder is assumed to
    /// extend, in units of the world radius R. A depth buffer holds front surfaces only; a
    /// sample whose front surface lies beyond R can still hide the shaded point if its solid
    /// part reaches into the radius (a sphere's hidden top over the slab it touches). 0 counts
    /// visible surfaces only; a large value is the height-field assumption (dark halos behind
    /// every silhouette). Default 0.75, chosen by measurement (BENCHMARKS.md); scenes of thin
    /// structures (fences, foliage) want less.
    #[cfg_attr(feature = "serde", serde(default = "default_thickness"))]
    pub thickness: f32,
    /// Visibility bitmask: how deep an occluder is assumed to reach behind its visible surface,
    /// as a multiple of its extent along the march (see [`Estimator::VisibilityBitmask`]).
    /// Default 2, chosen by measurement (BENCHMARKS.md, "Visibility bitmask"); larger values
    /// tend towards the horizon integral's solid occluders, smaller ones towards shells.
    #[cfg_attr(feature = "serde", serde(default = "default_depth_ratio"))]
    pub depth_ratio: f32,
}

/// [`AoParams::depth_ratio`] of the presets (and of saved parameter sets that predate it).
pub const DEFAULT_DEPTH_RATIO: f32 = 2.0;

#[cfg(feature = "serde")]
fn default_depth_ratio() -> f32 {
    DEFAULT_DEPTH_RATIO
}

/// [`AoParams::thickness`] of the presets (and of saved parameter sets that predate it).
pub const DEFAULT_THICKNESS: f32 = 0.75;

/// The largest pixel radius the kernels take, whatever the clamp: 65536 pixels, nearly three
/// times the diagonal of the largest frame (16384 x 16384). The CPU kernel keeps one tap table
/// slot per quarter pixel of radius, so a clamp of 10^7 (meant as "no clamp") would otherwise
/// ask for tens of gigabytes.
pub const MAX_PIXEL_RADIUS: f32 = 65536.0;

/// The presets' [`AoParams::clamp_reference_height`]: their clamps were measured and tuned on
/// 720-pixel-high frames (BENCHMARKS.md), where the object-fraction radius of a framed object
/// (about 27 pixels) stays inside the 32-pixel clamp.
pub const CLAMP_REFERENCE_HEIGHT: f32 = 720.0;

#[cfg(feature = "serde")]
fn default_thickness() -> f32 {
    DEFAULT_THICKNESS
}

impl Default for AoParams {
    fn default() -> Self {
        Preset::Default.params()
    }
}

/// Named parameter sets, chosen by measurement against reference AO (BENCHMARKS.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// The note's estimator, 4 directions x 8 steps (the cheapest).
    Fast,
    /// The note's estimator, 8 directions x 16 steps, rotated per pixel, occlusion factor 3.
    Seed,
    /// The truth-matched horizon integral, 8 directions x 16 steps, rotated per pixel: about a
    /// third of the seed estimator's error, at about the bitmask's cost; occluders are solid
    /// below their horizon, so thin structures (bonds, railings) come out too dark.
    Horizon,
    /// The truth-matched visibility bitmask, 8 directions x 16 steps, rotated per pixel: the
    /// closest to ray-traced AO on solid and thin structures alike (BENCHMARKS.md); on the GPU
    /// about as fast as `horizon`, and on the CPU too (its SIMD paths skip the directions where
    /// nothing rises above the tangent plane).
    Default,
    /// The visibility bitmask with 16 directions x 32 steps and a larger pixel-radius cap.
    High,
    /// The author's shader: the note's estimator, square layout with 8 samples (6 rays), 1-pixel
    /// steps, radius fraction 0.1, no rotation, occlusion factor 1.
    Author,
}

impl Preset {
    /// All presets, in order of cost.
    pub const ALL: [Preset; 6] = [
        Preset::Fast,
        Preset::Seed,
        Preset::Horizon,
        Preset::Default,
        Preset::High,
        Preset::Author,
    ];

    /// The parameter set of this preset.
    pub fn params(self) -> AoParams {
        let seed = AoParams {
            estimator: Estimator::Seed,
            layout: DirectionLayout::Even,
            directions: 8,
            rotate_per_pixel: true,
            steps: 16,
            step_px: 0.0,
            step_growth: 0.0,
            radius: RadiusMode::ObjectFraction(0.1),
            max_radius_px: 32.0,
            clamp_reference_height: CLAMP_REFERENCE_HEIGHT,
            falloff_target: 1.0 / 1.9,
            term: OcclusionTerm::Direction,
            min_cos_angle: 0.2,
            normalization: Normalization::Hits,
            // Measured against reference AO (BENCHMARKS.md, "occlusion factor"): 3 minimises the
            // error of the note's estimator on the room and nearly so on sphere-on-plane; the
            // author's shader used 1.
            occlusion_factor: 3.0,
            mapping: OutputMapping::Smoothstep,
            space: ComputeSpace::World,
            normals: NormalSource::GBuffer,
            thickness: DEFAULT_THICKNESS,
            depth_ratio: DEFAULT_DEPTH_RATIO,
        };
        let horizon = AoParams {
            estimator: Estimator::HorizonIntegral,
            occlusion_factor: 1.0,
            mapping: OutputMapping::Linear,
            ..seed
        };
        let bitmask = AoParams {
            estimator: Estimator::VisibilityBitmask,
            ..horizon
        };
        match self {
            Preset::Fast => AoParams {
                directions: 4,
                steps: 8,
                ..seed
            },
            Preset::Seed => seed,
            Preset::Horizon => horizon,
            Preset::Default => bitmask,
            Preset::High => AoParams {
                directions: 16,
                steps: 32,
                max_radius_px: 64.0,
                ..bitmask
            },
            Preset::Author => AoParams {
                layout: DirectionLayout::SquarePerimeter,
                directions: 8,
                rotate_per_pixel: false,
                steps: 32,
                step_px: 1.0,
                occlusion_factor: 1.0,
                clamp_reference_height: 0.0,
                ..seed
            },
        }
    }

    /// Lower-case name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fast => "fast",
            Preset::Seed => "seed",
            Preset::Horizon => "horizon",
            Preset::Default => "default",
            Preset::High => "high",
            Preset::Author => "author",
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown preset '{s}' (expected fast, seed, horizon, default, high, author)"))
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
        expected: &'static str,
        /// The rejected value.
        value: String,
    },
}

/// Upper bound on steps per ray: keeps a mistyped value from hanging a frame.
pub const MAX_STEPS: u32 = 1024;
/// Upper bound on directions per pixel.
pub const MAX_DIRECTIONS: u32 = 256;

impl AoParams {
    /// Checks every field against its domain.
    pub fn validate(&self) -> Result<(), ParamError> {
        fn check(ok: bool, name: &'static str, expected: &'static str, value: f32) -> Result<(), ParamError> {
            if ok {
                Ok(())
            } else {
                Err(ParamError::OutOfRange {
                    name,
                    expected,
                    value: value.to_string(),
                })
            }
        }
        let d = self.directions as f32;
        check(
            (1..=MAX_DIRECTIONS).contains(&self.directions),
            "directions",
            "between 1 and 256",
            d,
        )?;
        check(
            (1..=MAX_STEPS).contains(&self.steps),
            "steps",
            "between 1 and 1024",
            self.steps as f32,
        )?;
        check(
            self.step_px.is_finite() && self.step_px >= 0.0,
            "step-px",
            "a finite number >= 0",
            self.step_px,
        )?;
        check(
            self.step_growth.is_finite() && self.step_growth >= 0.0,
            "step-growth",
            "a finite number >= 0",
            self.step_growth,
        )?;
        let (name, value) = match self.radius {
            RadiusMode::ObjectFraction(v) => ("radius-fraction", v),
            RadiusMode::ViewFraction(v) => ("radius-fraction", v),
            RadiusMode::World(v) => ("radius-world", v),
        };
        check(value.is_finite() && value > 0.0, name, "a finite number > 0", value)?;
        check(
            self.max_radius_px.is_finite() && self.max_radius_px >= 1.0,
            "max-radius-px",
            "a finite number >= 1",
            self.max_radius_px,
        )?;
        check(
            self.clamp_reference_height.is_finite() && self.clamp_reference_height >= 0.0,
            "clamp-reference-height",
            "a finite number >= 0",
            self.clamp_reference_height,
        )?;
        check(
            self.falloff_target > 0.0 && self.falloff_target <= 1.0,
            "falloff-target",
            "in (0, 1]",
            self.falloff_target,
        )?;
        check(
            (-1.0..1.0).contains(&self.min_cos_angle),
            "min-cos-angle",
            "in [-1, 1)",
            self.min_cos_angle,
        )?;
        check(
            self.occlusion_factor.is_finite() && self.occlusion_factor >= 0.0,
            "occlusion-factor",
            "a finite number >= 0",
            self.occlusion_factor,
        )?;
        check(
            self.thickness.is_finite() && self.thickness >= 0.0,
            "thickness",
            "a finite number >= 0",
            self.thickness,
        )?;
        check(
            self.depth_ratio.is_finite() && self.depth_ratio >= 0.0,
            "depth-ratio",
            "a finite number >= 0",
            self.depth_ratio,
        )?;
        Ok(())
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
