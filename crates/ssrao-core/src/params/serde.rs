//! A parameter set as a saved state holds it: a map from each knob's name to its value (numbers,
//! `true`/`false`, option names), derived from the knob table. Knobs not in effect (a fraction
//! under a world radius) are left out. Reading takes the `default` preset for absent knobs (or
//! what a knob says a state that predates it means), the knobs' older names, and the radius as
//! older states wrote it (`radius = { object-fraction = 0.1 }`); an unknown name is an error
//! that lists the known ones.

use super::{knob, AoParams, Domain, KnobValue, Preset, RadiusMode, KNOBS};
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

impl Serialize for AoParams {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let values: Vec<_> = KNOBS.iter().filter_map(|k| Some((k, k.get(self)?))).collect();
        let mut map = serializer.serialize_map(Some(values.len()))?;
        for (knob, value) in values {
            match (knob.domain, value) {
                (Domain::Choice(options), KnobValue::Choice(i)) => map.serialize_entry(knob.name, options[i].name)?,
                (_, KnobValue::Count(v)) => map.serialize_entry(knob.name, &v)?,
                (_, KnobValue::Real(v)) => map.serialize_entry(knob.name, &v)?,
                (_, KnobValue::Flag(v)) => map.serialize_entry(knob.name, &v)?,
                (_, KnobValue::Choice(i)) => map.serialize_entry(knob.name, &i)?,
            }
        }
        map.end()
    }
}

/// One value of a saved state, before its knob reads it.
#[derive(Deserialize)]
#[serde(untagged)]
enum Saved {
    Flag(bool),
    Whole(i64),
    Real(f64),
    Text(String),
    /// The radius as older states wrote it: `{ object-fraction = 0.1 }`.
    Radius(LegacyRadius),
}

#[derive(Deserialize)]
#[serde(rename_all = "kebab-case")]
enum LegacyRadius {
    ObjectFraction(f32),
    ViewFraction(f32),
    World(f32),
}

impl<'de> Deserialize<'de> for AoParams {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<AoParams, D::Error> {
        struct Params;
        impl<'de> Visitor<'de> for Params {
            type Value = AoParams;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table of AO parameters")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<AoParams, A::Error> {
                let mut params = Preset::Default.params();
                for knob in KNOBS {
                    if let Some(value) = knob.absent {
                        knob.set(&mut params, value).map_err(de::Error::custom)?;
                    }
                }
                while let Some(name) = map.next_key::<String>()? {
                    let saved: Saved = map.next_value()?;
                    if name == "radius" {
                        let Saved::Radius(radius) = saved else {
                            return Err(de::Error::custom(
                                "radius must be a table like { object-fraction = 0.1 }",
                            ));
                        };
                        params.radius = match radius {
                            LegacyRadius::ObjectFraction(f) => RadiusMode::ObjectFraction(f),
                            LegacyRadius::ViewFraction(f) => RadiusMode::ViewFraction(f),
                            LegacyRadius::World(r) => RadiusMode::World(r),
                        };
                        continue;
                    }
                    let Some(knob) = knob(&name) else {
                        let names: Vec<&str> = KNOBS.iter().map(|k| k.name).collect();
                        return Err(de::Error::custom(format!(
                            "unknown parameter '{name}' (known: {})",
                            names.join(", ")
                        )));
                    };
                    let value = match (knob.domain, saved) {
                        (Domain::Count { .. }, Saved::Whole(v)) => u32::try_from(v).ok().map(KnobValue::Count),
                        // A whole number where a real is expected (the other way round is an error).
                        (Domain::Real { .. }, Saved::Real(v)) => Some(KnobValue::Real(v as f32)),
                        (Domain::Real { .. }, Saved::Whole(v)) => Some(KnobValue::Real(v as f32)),
                        (Domain::Flag, Saved::Flag(v)) => Some(KnobValue::Flag(v)),
                        (Domain::Choice(_), Saved::Text(v)) => Some(knob.parse(&v).map_err(de::Error::custom)?),
                        _ => None,
                    };
                    let value =
                        value.ok_or_else(|| de::Error::custom(format!("{} must be {}", knob.name, knob.expected())))?;
                    knob.set(&mut params, value).map_err(de::Error::custom)?;
                }
                Ok(params)
            }
        }
        deserializer.deserialize_map(Params)
    }
}
