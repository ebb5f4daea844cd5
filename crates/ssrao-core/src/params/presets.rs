//! Named parameter sets, chosen by measurement against ray-traced AO (BENCHMARKS.md).

use super::{
    AoParams, ComputeSpace, DirectionLayout, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping,
    RadiusMode, Resolution, CLAMP_REFERENCE_HEIGHT, DEFAULT_DEPTH_RATIO, DEFAULT_THICKNESS,
};
use std::fmt;
use std::str::FromStr;

/// Named parameter sets, chosen by measurement against reference AO (BENCHMARKS.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// The note's estimator, 4 directions x 8 steps (the cheapest).
    Fast,
    /// The note's estimator, 8 directions x 16 steps, rotated per pixel, occlusion factor 3.
    Seed,
    /// The truth-matched horizon integral, 8 directions x 16 steps, rotated per pixel: about a
    /// third of the seed estimator's error; occluders are solid below their horizon, so thin
    /// structures (bonds, railings) come out too dark. About a third of the bitmask's cost on
    /// the GPU and, on real data, on the CPU.
    Horizon,
    /// The truth-matched visibility bitmask, 8 directions x 16 steps, rotated per pixel: the
    /// closest to ray-traced AO on solid and thin structures alike (BENCHMARKS.md). It costs
    /// about 3x the horizon integral on the GPU (lavapipe) and 2-3x on the CPU on real data;
    /// about as much as it on smooth synthetic scenes, whose empty directions its SIMD paths
    /// skip.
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
            resolution: Resolution::Full,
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
