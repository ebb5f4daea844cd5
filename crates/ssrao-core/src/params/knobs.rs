//! The knob table: every parameter of [`AoParams`] described once, with its name (the command
//! line's `--name`, the key of a saved state, the name an error gives), what it holds and the
//! values it takes, its one-line and long documentation, and where the viewer's panel shows it.
//! Validation ([`AoParams::validate`]), the CLI's flags and help, the viewer's widgets and
//! tooltips and the TOML form of a parameter set are all derived from [`KNOBS`]; a preset's
//! value of a knob is [`Knob::get`] of the preset's parameters. ARCHITECTURE.md ("Adding a
//! parameter") names the other places a new knob touches: the kernel, the shader, the uniform.

use super::{
    AoParams, ComputeSpace, DirectionLayout, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping,
    ParamError, RadiusMode, Resolution, MAX_DIRECTIONS, MAX_STEPS,
};

/// The value of one knob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KnobValue {
    /// A whole number ([`Domain::Count`]).
    Count(u32),
    /// A real number ([`Domain::Real`]).
    Real(f32),
    /// On or off ([`Domain::Flag`]).
    Flag(bool),
    /// One of the options of a [`Domain::Choice`], by index.
    Choice(usize),
}

/// The values a knob takes.
#[derive(Clone, Copy, Debug)]
pub enum Domain {
    /// A whole number in `min..=max`; the viewer's slider spans `slider`.
    Count {
        /// Smallest value.
        min: u32,
        /// Largest value.
        max: u32,
        /// The viewer's slider range.
        slider: (u32, u32),
    },
    /// A finite real number in `range`.
    Real {
        /// The values allowed.
        range: Range,
        /// The viewer's slider.
        slider: Slider,
    },
    /// On or off.
    Flag,
    /// One of named options.
    Choice(&'static [Choice]),
}

/// The real numbers a [`Domain::Real`] knob allows (always finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// `x >= min`.
    AtLeast(f32),
    /// `x > min`.
    Above(f32),
    /// `low < x <= high`.
    AboveUpTo(f32, f32),
    /// `low <= x < high`.
    FromBelow(f32, f32),
}

impl Range {
    /// Whether `x` lies in the range (NaN and infinities never do).
    pub fn contains(self, x: f32) -> bool {
        x.is_finite()
            && match self {
                Range::AtLeast(min) => x >= min,
                Range::Above(min) => x > min,
                Range::AboveUpTo(low, high) => x > low && x <= high,
                Range::FromBelow(low, high) => x >= low && x < high,
            }
    }

    /// The range in words, as an error states it ("a finite number >= 0", "in (0, 1]").
    pub fn expected(self) -> String {
        match self {
            Range::AtLeast(min) => format!("a finite number >= {min}"),
            Range::Above(min) => format!("a finite number > {min}"),
            Range::AboveUpTo(low, high) => format!("in ({low}, {high}]"),
            Range::FromBelow(low, high) => format!("in [{low}, {high})"),
        }
    }
}

/// How the viewer's panel edits a real knob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Slider {
    /// A linear slider over `low..=high`.
    Linear(f32, f32),
    /// A logarithmic slider over `low..=high`.
    Log(f32, f32),
    /// A logarithmic slider over `low..=high` times the scene's bounding radius (a length in the
    /// scene's units).
    SceneRadius(f32, f32),
    /// Not in the panel.
    Hidden,
}

/// One option of a [`Domain::Choice`].
#[derive(Clone, Copy, Debug)]
pub struct Choice {
    /// Its name on the command line and in saved states.
    pub name: &'static str,
    /// Older names still read from saved states.
    pub aliases: &'static [&'static str],
    /// Its label in the viewer.
    pub label: &'static str,
    /// One line on what it does.
    pub doc: &'static str,
}

/// Where the viewer's panel shows a knob.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// The estimator and what it assumes of occluders.
    Estimator,
    /// Eq. 1 and 2: the directions and the steps along them.
    Directions,
    /// The integration radius (`MAX_LENGTH`) and its clamp.
    Radius,
    /// Eq. 3 and 4, the per-ray average and the output mapping.
    Occlusion,
}

/// One parameter of [`AoParams`].
#[derive(Clone, Copy)]
pub struct Knob {
    /// Its name: `--name` on the command line, the key of a saved state, the name errors give.
    pub name: &'static str,
    /// Older names still read from saved states.
    pub aliases: &'static [&'static str],
    /// Its label in the viewer's panel.
    pub label: &'static str,
    /// The viewer's section.
    pub section: Section,
    /// The values it takes.
    pub domain: Domain,
    /// One line: the tooltip and the short help.
    pub summary: &'static str,
    /// The long help.
    pub doc: &'static str,
    /// The value a saved state that predates the knob means (else the `default` preset's).
    pub absent: Option<KnobValue>,
    /// Its value in a parameter set; `None` where it is not in effect (a fraction under a world
    /// radius, and the other way round).
    get: Getter,
    /// Gives it a value (of its domain, checked by [`Knob::set`]).
    set: Setter,
    /// Takes it out of effect, for knobs that may be (`None` for the others).
    unset: Option<fn(&mut AoParams)>,
}

impl std::fmt::Debug for Knob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Knob").field("name", &self.name).finish_non_exhaustive()
    }
}

impl Knob {
    /// Its value in `params`, `None` where it is not in effect.
    pub fn get(&self, params: &AoParams) -> Option<KnobValue> {
        (self.get)(params)
    }

    /// Gives it `value` in `params`; an error (naming the knob) for a value outside its domain.
    pub fn set(&self, params: &mut AoParams, value: KnobValue) -> Result<(), ParamError> {
        self.check_value(value)?;
        (self.set)(params, value);
        Ok(())
    }

    /// Whether it can be taken out of effect ([`Knob::unset`]).
    pub fn is_optional(&self) -> bool {
        self.unset.is_some()
    }

    /// Takes it out of effect in `params`, where it may be; false where it may not.
    pub fn unset(&self, params: &mut AoParams) -> bool {
        self.unset.map(|unset| unset(params)).is_some()
    }

    /// Its value checked against its domain, if in effect.
    pub fn check(&self, params: &AoParams) -> Result<(), ParamError> {
        self.get(params).map_or(Ok(()), |value| self.check_value(value))
    }

    /// `value` checked against the domain.
    pub fn check_value(&self, value: KnobValue) -> Result<(), ParamError> {
        let out_of_range = |expected: String, value: String| ParamError::OutOfRange {
            name: self.name,
            expected,
            value,
        };
        match (self.domain, value) {
            (Domain::Count { min, max, .. }, KnobValue::Count(v)) if !(min..=max).contains(&v) => {
                Err(out_of_range(format!("between {min} and {max}"), v.to_string()))
            }
            (Domain::Real { range, .. }, KnobValue::Real(v)) if !range.contains(v) => {
                Err(out_of_range(range.expected(), v.to_string()))
            }
            (Domain::Choice(options), KnobValue::Choice(i)) if i >= options.len() => {
                Err(out_of_range(self.expected(), i.to_string()))
            }
            (Domain::Count { .. }, KnobValue::Count(_))
            | (Domain::Real { .. }, KnobValue::Real(_))
            | (Domain::Flag, KnobValue::Flag(_))
            | (Domain::Choice(_), KnobValue::Choice(_)) => Ok(()),
            (_, value) => Err(out_of_range(self.expected(), format!("{value:?}"))),
        }
    }

    /// The domain in words.
    pub fn expected(&self) -> String {
        match self.domain {
            Domain::Count { min, max, .. } => format!("a whole number between {min} and {max}"),
            Domain::Real { range, .. } => range.expected(),
            Domain::Flag => "true or false".into(),
            Domain::Choice(options) => {
                let names: Vec<&str> = options.iter().map(|option| option.name).collect();
                format!("one of {}", names.join(", "))
            }
        }
    }

    /// Parses a value as the command line and saved states spell it (a number, `true`/`false`,
    /// an option's name or alias), checked against the domain.
    pub fn parse(&self, text: &str) -> Result<KnobValue, String> {
        let text = text.trim();
        let value = match self.domain {
            Domain::Count { .. } => text.parse().map(KnobValue::Count).ok(),
            Domain::Real { .. } => text.parse().map(KnobValue::Real).ok(),
            Domain::Flag => text.parse().map(KnobValue::Flag).ok(),
            Domain::Choice(options) => options
                .iter()
                .position(|option| option.name == text || option.aliases.contains(&text))
                .map(KnobValue::Choice),
        };
        let value = value.ok_or_else(|| format!("'{text}' is not {}", self.expected()))?;
        self.check_value(value).map_err(|error| error.to_string())?;
        Ok(value)
    }

    /// A value as [`Knob::parse`] reads it back.
    pub fn format(&self, value: KnobValue) -> String {
        match (self.domain, value) {
            (Domain::Choice(options), KnobValue::Choice(i)) => options.get(i).map_or("?", |o| o.name).into(),
            (_, KnobValue::Count(v)) => v.to_string(),
            (_, KnobValue::Real(v)) => v.to_string(),
            (_, KnobValue::Flag(v)) => v.to_string(),
            (_, KnobValue::Choice(i)) => i.to_string(),
        }
    }
}

/// The knob named `name` (or an older name of it).
pub fn knob(name: &str) -> Option<&'static Knob> {
    KNOBS
        .iter()
        .find(|knob| knob.name == name || knob.aliases.contains(&name))
}

/// The `(get, set)` accessors of a field of one type.
macro_rules! field {
    (count $field:ident) => {
        (|p: &AoParams| Some(KnobValue::Count(p.$field)), |p: &mut AoParams, v| {
            if let KnobValue::Count(v) = v {
                p.$field = v
            }
        })
    };
    (real $field:ident) => {
        (|p: &AoParams| Some(KnobValue::Real(p.$field)), |p: &mut AoParams, v| {
            if let KnobValue::Real(v) = v {
                p.$field = v
            }
        })
    };
    (flag $field:ident) => {
        (|p: &AoParams| Some(KnobValue::Flag(p.$field)), |p: &mut AoParams, v| {
            if let KnobValue::Flag(v) = v {
                p.$field = v
            }
        })
    };
    (choice $field:ident: [$($variant:expr),*]) => {
        (
            |p: &AoParams| [$($variant),*].iter().position(|v| *v == p.$field).map(KnobValue::Choice),
            |p: &mut AoParams, v| {
                if let KnobValue::Choice(i) = v {
                    if let Some(variant) = [$($variant),*].get(i) {
                        p.$field = *variant;
                    }
                }
            },
        )
    };
}

/// How a knob reads its value from a parameter set (`None`: not in effect).
type Getter = fn(&AoParams) -> Option<KnobValue>;
/// How a knob writes its value into a parameter set.
type Setter = fn(&mut AoParams, KnobValue);

/// A knob of the field the accessors `(get, set)` reach, taken into effect always.
const fn plain(
    name: &'static str,
    label: &'static str,
    section: Section,
    domain: Domain,
    (summary, doc): (&'static str, &'static str),
    (get, set): (Getter, Setter),
) -> Knob {
    Knob {
        name,
        aliases: &[],
        label,
        section,
        domain,
        summary,
        doc,
        absent: None,
        get,
        set,
        unset: None,
    }
}

/// The fraction of the two fraction modes, or `None` under a world radius.
fn radius_fraction(params: &AoParams) -> Option<f32> {
    match params.radius {
        RadiusMode::ObjectFraction(f) | RadiusMode::ViewFraction(f) => Some(f),
        RadiusMode::World(_) => None,
    }
}

/// The radius fraction the `default` preset uses, where a world radius gives way to a fraction.
const DEFAULT_RADIUS_FRACTION: f32 = 0.1;

/// Every parameter of [`AoParams`], in the order of the viewer's panel and of `--help`.
pub const KNOBS: &[Knob] = &[
    plain(
        "estimator",
        "estimator",
        Section::Estimator,
        Domain::Choice(&[
            Choice {
                name: "seed",
                aliases: &[],
                label: "seed (note)",
                doc: "The note's estimator (Eq. 1-4 over the samples that rise above the horizon).",
            },
            Choice {
                name: "horizon",
                aliases: &["horizon-integral"],
                label: "horizon integral",
                doc: "Cosine-weighted visibility with a hard cutoff at R (horizon integral).",
            },
            Choice {
                name: "bitmask",
                aliases: &["visibility-bitmask"],
                label: "visibility bitmask",
                doc: "Cosine-weighted visibility with a hard cutoff at R from a 32-sector visibility bitmask per \
                      half-slice: each occluder only --depth-ratio times as deep as it is wide, so thin structures \
                      (bonds, railings, lamps) stay thin.",
            },
        ]),
        (
            "The estimator: the note's (seed), the truth-matched horizon integral, or the truth-matched visibility \
             bitmask.",
            "Which quantity is estimated from the marched samples. `seed` is the note's Eq. 1-4. `horizon` and \
             `bitmask` estimate what ray-traced AO measures, cosine-weighted visibility within the world radius R: \
             `horizon` keeps one horizon per direction (Jimenez et al. 2016; occluders solid below it), `bitmask` \
             a 32-sector visibility bitmask (Therrien et al. 2023; each occluder --depth-ratio times as deep as it \
             is wide).",
        ),
        field!(choice estimator: [Estimator::Seed, Estimator::HorizonIntegral, Estimator::VisibilityBitmask]),
    ),
    plain(
        "resolution",
        "resolution",
        Section::Estimator,
        Domain::Choice(&[
            Choice {
                name: "full",
                aliases: &[],
                label: "full",
                doc: "Every pixel.",
            },
            Choice {
                name: "half",
                aliases: &[],
                label: "half",
                doc: "Half the width and height, then a depth-aware upsample: about a quarter of the cost.",
            },
        ]),
        (
            "The AO at every pixel (full) or at half the width and height, upsampled by depth (half).",
            "`half` computes the AO on a G-buffer of half the width and height (each pixel keeps the same corner of \
             the 2x2 it covers, so surfaces stay where they are), then gives every pixel the mean of the nearby \
             half-resolution values, each weighted by how well its depth continues the pixel's own surface: no \
             value crosses a depth edge. About a quarter of the cost of the AO; features one or two pixels wide \
             take their neighbours' AO. The per-vertex variant always runs at full resolution.",
        ),
        field!(choice resolution: [Resolution::Full, Resolution::Half]),
    ),
    plain(
        "thickness",
        "thickness",
        Section::Estimator,
        Domain::Real {
            range: Range::AtLeast(0.0),
            slider: Slider::Linear(0.0, 4.0),
        },
        (
            "Horizon integral: how far behind its visible surface an occluder is assumed to extend, in units of \
             the world radius; 0 = visible surfaces only (thin structures such as fences want little).",
            "A depth buffer holds front surfaces only; a sample whose front surface lies beyond R can still hide \
             the shaded point if its solid part reaches into the radius (a sphere's hidden top over the slab it \
             touches). 0 counts visible surfaces only; a large value is the height-field assumption (dark halos \
             behind every silhouette). 0.75 by measurement (BENCHMARKS.md).",
        ),
        field!(real thickness),
    ),
    plain(
        "depth-ratio",
        "depth ratio",
        Section::Estimator,
        Domain::Real {
            range: Range::AtLeast(0.0),
            slider: Slider::Linear(0.0, 8.0),
        },
        (
            "Visibility bitmask: how deep an occluder reaches behind its visible surface, as a multiple of its \
             extent along the march.",
            "Consecutive samples of a march on one continuous surface form one occluder, taken to reach this \
             many times its extent along the march behind its front surface (a sphere is as deep as it is wide, a \
             bar seen across is thin). 2 by measurement (BENCHMARKS.md); larger values tend towards the horizon \
             integral's solid occluders, smaller ones towards shells.",
        ),
        field!(real depth_ratio),
    ),
    plain(
        "layout",
        "layout",
        Section::Directions,
        Domain::Choice(&[
            Choice {
                name: "even",
                aliases: &[],
                label: "even",
                doc: "Evenly spaced angles.",
            },
            Choice {
                name: "square",
                aliases: &["square-perimeter"],
                label: "square",
                doc: "The author's square-perimeter layout (8 hw - 2 rays).",
            },
        ]),
        (
            "Direction layout of Eq. 1: evenly spaced angles, or the author's square perimeter.",
            "`even` traces `directions` rays at angles 2 pi i / N (rotated per pixel with --rotate). `square` is \
             the author's layout: the integer points on the perimeter of a square of half-width \
             hw = max(1, directions / 8), the 8 hw - 2 rays the author's shader divides by (ARCHITECTURE.md).",
        ),
        field!(choice layout: [DirectionLayout::Even, DirectionLayout::SquarePerimeter]),
    ),
    plain(
        "directions",
        "directions",
        Section::Directions,
        Domain::Count {
            min: 1,
            max: MAX_DIRECTIONS,
            slider: (1, 64),
        },
        (
            "Number of directions N (square layout: the author's num_samples).",
            "Eq. 1: the screen-space directions marched from each pixel.",
        ),
        field!(count directions),
    ),
    Knob {
        aliases: &["rotate-per-pixel"],
        ..plain(
            "rotate",
            "rotate per pixel",
            Section::Directions,
            Domain::Flag,
            (
                "Rotate directions and offset the samples along them per pixel, 4x4 patterns (--no-rotate: off).",
                "Eq. 1: rotating the directions per pixel by a 4x4 interleaved pattern, and offsetting the samples \
                 along each ray by a second one, turns the banding of fixed directions and distances into \
                 high-frequency noise that the blur removes.",
            ),
            field!(flag rotate_per_pixel),
        )
    },
    plain(
        "steps",
        "steps",
        Section::Directions,
        Domain::Count {
            min: 1,
            max: MAX_STEPS,
            slider: (1, 128),
        },
        (
            "Most steps per ray S.",
            "Eq. 2: the most samples a ray takes within the radius.",
        ),
        field!(count steps),
    ),
    plain(
        "step-px",
        "step px",
        Section::Directions,
        Domain::Real {
            range: Range::AtLeast(0.0),
            slider: Slider::Linear(0.0, 16.0),
        },
        (
            "Base step in pixels, 0 = radius / steps.",
            "Eq. 2: the base step in pixels (the author's `dstep`); 0 spreads the steps evenly over the radius.",
        ),
        field!(real step_px),
    ),
    plain(
        "step-growth",
        "step growth k",
        Section::Directions,
        Domain::Real {
            range: Range::AtLeast(0.0),
            slider: Slider::Linear(0.0, 0.2),
        },
        (
            "Step growth k in step(d) = step + k d^2, d in pixels.",
            "The note's varying step: each step is the base step plus k d^2 (d the distance along the ray in \
             pixels); 0 = constant steps.",
        ),
        field!(real step_growth),
    ),
    plain(
        "radius-mode",
        "radius mode",
        Section::Radius,
        Domain::Choice(&[
            Choice {
                name: "object",
                aliases: &["object-fraction"],
                label: "object fraction",
                doc: "Fraction of the scene bounding-sphere radius, projected at the shaded point.",
            },
            Choice {
                name: "view",
                aliases: &["view-fraction"],
                label: "view fraction",
                doc: "Fraction of the viewport diagonal.",
            },
        ]),
        (
            "Radius mode: object (bounding sphere) or view (viewport diagonal).",
            "Where MAX_LENGTH comes from: a fraction of the scene's bounding-sphere radius projected at the shaded \
             point (the author's, recomputed every frame), or a fraction of the viewport diagonal in pixels. \
             --radius-world gives an absolute world radius instead.",
        ),
        (
            |p| match p.radius {
                RadiusMode::ObjectFraction(_) => Some(KnobValue::Choice(0)),
                RadiusMode::ViewFraction(_) => Some(KnobValue::Choice(1)),
                RadiusMode::World(_) => None,
            },
            |p, v| {
                let fraction = radius_fraction(p).unwrap_or(DEFAULT_RADIUS_FRACTION);
                match v {
                    KnobValue::Choice(0) => p.radius = RadiusMode::ObjectFraction(fraction),
                    KnobValue::Choice(1) => p.radius = RadiusMode::ViewFraction(fraction),
                    _ => {}
                }
            },
        ),
    ),
    plain(
        "radius-fraction",
        "radius",
        Section::Radius,
        Domain::Real {
            range: Range::Above(0.0),
            slider: Slider::Log(0.001, 1.0),
        },
        (
            "Radius fraction d_radius.",
            "The integration radius as a fraction of the bounding-sphere radius or of the viewport diagonal (the \
             radius mode).",
        ),
        (
            |p| radius_fraction(p).map(KnobValue::Real),
            |p, v| {
                if let KnobValue::Real(f) = v {
                    p.radius = match p.radius {
                        RadiusMode::ViewFraction(_) => RadiusMode::ViewFraction(f),
                        RadiusMode::ObjectFraction(_) | RadiusMode::World(_) => RadiusMode::ObjectFraction(f),
                    };
                }
            },
        ),
    ),
    Knob {
        unset: Some(|p| p.radius = RadiusMode::ObjectFraction(DEFAULT_RADIUS_FRACTION)),
        ..plain(
            "radius-world",
            "world radius",
            Section::Radius,
            Domain::Real {
                range: Range::Above(0.0),
                slider: Slider::SceneRadius(1e-4, 1.0),
            },
            (
                "Absolute world radius R (overrides the radius mode).",
                "An absolute integration radius in the scene's units, projected at the shaded point: what ray-traced \
                 AO is compared at (`ssrao eval`), and what walkthroughs of interiors want.",
            ),
            (
                |p| match p.radius {
                    RadiusMode::World(r) => Some(KnobValue::Real(r)),
                    RadiusMode::ObjectFraction(_) | RadiusMode::ViewFraction(_) => None,
                },
                |p, v| {
                    if let KnobValue::Real(r) = v {
                        p.radius = RadiusMode::World(r);
                    }
                },
            ),
        )
    },
    plain(
        "max-radius-px",
        "max pixel radius",
        Section::Radius,
        Domain::Real {
            range: Range::AtLeast(1.0),
            slider: Slider::Linear(1.0, 256.0),
        },
        (
            "Pixel radius clamp, in pixels of a frame --clamp-reference-height high.",
            "The pixel radius is clamped to [1, max-radius-px] (scaled up in frames taller than \
             --clamp-reference-height); the world radius is scaled by the same factor so that B (Eq. 4) stays \
             consistent. A clamp above 65536 pixels acts as that: no ray that long stays in any image.",
        ),
        field!(real max_radius_px),
    ),
    Knob {
        absent: Some(KnobValue::Real(0.0)),
        ..plain(
            "clamp-reference-height",
            "clamp reference height",
            Section::Radius,
            Domain::Real {
                range: Range::AtLeast(0.0),
                slider: Slider::Hidden,
            },
            (
                "Frames taller than this scale --max-radius-px with their height, so 4K/8K images show the AO of the \
                 preview; 0 = absolute clamp.",
                "A taller frame scales the clamp by height / clamp-reference-height, so that a figure rendered at 4K \
                 or 8K shows the AO of the same view at the reference size, only sharper, instead of the contact \
                 shadows alone that a fixed pixel clamp leaves at high resolution. 0 = the clamp is absolute (the \
                 author's shader, and saved parameter sets that predate this knob: they render as they did).",
            ),
            field!(real clamp_reference_height),
        )
    },
    plain(
        "falloff-target",
        "falloff target",
        Section::Occlusion,
        Domain::Real {
            range: Range::AboveUpTo(0.0, 1.0),
            slider: Slider::Linear(0.01, 1.0),
        },
        (
            "Falloff target occ(d_max)/occ(0).",
            "Eq. 4: B of the falloff 1 / (B d^2 + 1) is chosen so that a sample at the radius counts this \
             fraction of one at the shaded point. The author's value is 1 / 1.9.",
        ),
        field!(real falloff_target),
    ),
    plain(
        "term",
        "term",
        Section::Occlusion,
        Domain::Choice(&[
            Choice {
                name: "direction",
                aliases: &[],
                label: "direction",
                doc: "N_P . (O - P) / |O - P|.",
            },
            Choice {
                name: "occluder-normal",
                aliases: &[],
                label: "occluder normal",
                doc: "N_O . (P - O) / |P - O|.",
            },
        ]),
        (
            "Occlusion term of Eq. 3: with the shaded point's normal, or with the occluder's.",
            "`direction` is the note's Eq. 3 as written, max(0, N_P . (O - P) / |O - P|); `occluder-normal` is \
             its variant \"the normal at O can be used instead\", max(0, N_O . (P - O) / |P - O|): how squarely \
             the occluder faces the shaded point (an open plane stays open, creases darken).",
        ),
        field!(choice term: [OcclusionTerm::Direction, OcclusionTerm::OccluderNormal]),
    ),
    plain(
        "min-cos-angle",
        "min cos angle",
        Section::Occlusion,
        Domain::Real {
            range: Range::FromBelow(-1.0, 1.0),
            slider: Slider::Linear(-0.99, 0.99),
        },
        (
            "Minimum cosine for a sample to count.",
            "Eq. 3: a sample counts only where its cosine term exceeds this (author: 0.2, about 78 degrees from \
             the normal); it also rejects the near-tangent samples that depth precision produces on flat surfaces.",
        ),
        field!(real min_cos_angle),
    ),
    plain(
        "normalization",
        "normalisation",
        Section::Occlusion,
        Domain::Choice(&[
            Choice {
                name: "hits",
                aliases: &[],
                label: "hits (author)",
                doc: "Divide by contributing samples (author).",
            },
            Choice {
                name: "steps",
                aliases: &[],
                label: "steps (Eq. 2)",
                doc: "Divide by the number of steps S (Eq. 2).",
            },
        ]),
        (
            "Per-ray normalisation.",
            "Eq. 2: each ray's sum is divided by the samples that contributed (the author's code) or by its steps \
             S (the note).",
        ),
        field!(choice normalization: [Normalization::Hits, Normalization::Steps]),
    ),
    plain(
        "occlusion-factor",
        "occlusion factor",
        Section::Occlusion,
        Domain::Real {
            range: Range::AtLeast(0.0),
            slider: Slider::Linear(0.0, 8.0),
        },
        (
            "Occlusion factor.",
            "A multiplier on the averaged occlusion before the output mapping (author: 1; the presets of the \
             note's estimator use 3, chosen by measurement).",
        ),
        field!(real occlusion_factor),
    ),
    plain(
        "mapping",
        "mapping",
        Section::Occlusion,
        Domain::Choice(&[
            Choice {
                name: "smoothstep",
                aliases: &[],
                label: "smoothstep",
                doc: "1 - smoothstep(0, 1, occ * factor) (author).",
            },
            Choice {
                name: "linear",
                aliases: &[],
                label: "linear",
                doc: "1 - clamp(occ * factor).",
            },
        ]),
        (
            "Output mapping of occlusion to accessibility.",
            "The author's code maps 1 - smoothstep(0, 1, occlusion x factor); `linear` is 1 - clamp(occlusion x \
             factor), what the visibility estimators use.",
        ),
        field!(choice mapping: [OutputMapping::Smoothstep, OutputMapping::Linear]),
    ),
    plain(
        "space",
        "space",
        Section::Occlusion,
        Domain::Choice(&[
            Choice {
                name: "world",
                aliases: &[],
                label: "world",
                doc: "View-space positions.",
            },
            Choice {
                name: "screen",
                aliases: &[],
                label: "screen",
                doc: "Pixel offsets and depth differences.",
            },
        ]),
        (
            "Space of O - P in Eq. 3.",
            "`world` forms O - P from view-space positions (exact); `screen` is the note's \"all the computation \
             can be carried on in screen space\": from the pixel offset and the horizon-key difference in a \
             projective frame where planes stay planes, with no per-sample unprojection.",
        ),
        field!(choice space: [ComputeSpace::World, ComputeSpace::Screen]),
    ),
    plain(
        "normals",
        "normals",
        Section::Occlusion,
        Domain::Choice(&[
            Choice {
                name: "gbuffer",
                aliases: &["g-buffer"],
                label: "G-buffer",
                doc: "G-buffer normals.",
            },
            Choice {
                name: "depth",
                aliases: &[],
                label: "from depth",
                doc: "Normals reconstructed from depth.",
            },
        ]),
        (
            "Normal source: the G-buffer's, or reconstructed from depth.",
            "Where the shaded point's normal comes from: the G-buffer, or estimated from depth (\"computed on the \
             fly from the tangent space\").",
        ),
        field!(choice normals: [NormalSource::GBuffer, NormalSource::Depth]),
    ),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn every_knob_reads_back_what_it_sets_in_every_preset() {
        for preset in Preset::ALL {
            let params = preset.params();
            for knob in KNOBS {
                if let Some(value) = knob.get(&params) {
                    let text = knob.format(value);
                    assert_eq!(knob.parse(&text), Ok(value), "{preset} {}: '{text}'", knob.name);
                    let mut copy = params;
                    knob.set(&mut copy, value).unwrap();
                    assert_eq!(copy, params, "{preset} {}", knob.name);
                }
            }
        }
    }

    #[test]
    fn names_are_unique_and_errors_name_the_knob() {
        let mut names: Vec<&str> = KNOBS
            .iter()
            .flat_map(|k| std::iter::once(k.name).chain(k.aliases.iter().copied()))
            .collect();
        let count = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), count, "a name or alias is used twice");
        let directions = knob("directions").unwrap();
        let error = directions.parse("0").unwrap_err();
        assert_eq!(error, "directions must be between 1 and 256, got 0");
        assert!(knob("falloff-target")
            .unwrap()
            .parse("0")
            .unwrap_err()
            .contains("in (0, 1]"));
        assert!(knob("min-cos-angle").unwrap().parse("1").is_err());
        assert!(knob("step-px").unwrap().parse("nan").is_err());
        assert_eq!(
            knob("estimator").unwrap().parse("visibility-bitmask"),
            Ok(KnobValue::Choice(2))
        );
        assert!(knob("estimator")
            .unwrap()
            .parse("bitmap")
            .unwrap_err()
            .contains("seed, horizon, bitmask"));
        assert!(knob("rotate-per-pixel").is_some());
    }

    #[test]
    fn the_radius_knobs_switch_between_fraction_and_world_radii() {
        let (mode, fraction, world) = (
            knob("radius-mode").unwrap(),
            knob("radius-fraction").unwrap(),
            knob("radius-world").unwrap(),
        );
        let mut p = Preset::Default.params();
        assert_eq!(world.get(&p), None);
        world.set(&mut p, KnobValue::Real(2.5)).unwrap();
        assert_eq!(p.radius, RadiusMode::World(2.5));
        assert_eq!((mode.get(&p), fraction.get(&p)), (None, None));
        assert!(world.unset(&mut p));
        assert_eq!(p.radius, RadiusMode::ObjectFraction(0.1));
        mode.set(&mut p, KnobValue::Choice(1)).unwrap();
        fraction.set(&mut p, KnobValue::Real(0.05)).unwrap();
        assert_eq!(p.radius, RadiusMode::ViewFraction(0.05));
        assert!(!fraction.unset(&mut p), "a fraction cannot be taken out of effect");
    }
}
