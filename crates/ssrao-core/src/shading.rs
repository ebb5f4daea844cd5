//! Pass 4: shading modes of the author's viewer, each multiplied by AO.
//!
//! As in the author's shader, lighting is attached to the camera: Lambert uses a headlight
//! (`N . -normalize(P)` in view space) and the spherical-harmonic probes are evaluated with the
//! view-space normal, so a figure looks the same from every side of the object.

use crate::gbuffer::GBuffer;
use crate::kernel::AoImage;
use crate::outline::Outline;
use glam::Vec3;
use std::fmt;
use std::str::FromStr;

/// A published light probe: 9 SH irradiance coefficients per RGB channel (Ramamoorthi &
/// Hanrahan 2001, "An Efficient Representation for Irradiance Environment Maps"; probe images by
/// Debevec), plus the exposure the author's shader used for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightProbe {
    /// Name used on the command line.
    pub name: &'static str,
    /// Coefficients in the order L00, L1-1, L10, L11, L2-2, L2-1, L20, L21, L22.
    pub coefficients: [[f32; 3]; 9],
    /// Exposure scale applied to the irradiance.
    pub scale: f32,
}

/// The six probes of the author's viewer.
// The coefficients are kept digit for digit as published, even where f32 cannot hold them all.
#[allow(clippy::excessive_precision)]
pub const PROBES: [LightProbe; 6] = [
    LightProbe {
        name: "grace-cathedral",
        coefficients: [
            [0.78908, 0.43710, 0.54161],
            [0.39499, 0.34989, 0.60488],
            [-0.33974, -0.18236, -0.26940],
            [-0.29213, -0.05562, 0.00944],
            [-0.11141, -0.05090, -0.12231],
            [-0.26240, -0.22401, -0.47479],
            [-0.15570, -0.09471, -0.14733],
            [0.56014, 0.21444, 0.13915],
            [0.21205, -0.05432, -0.30374],
        ],
        scale: 1.0,
    },
    LightProbe {
        name: "st-peters",
        coefficients: [
            [0.3623915, 0.2624130, 0.2326261],
            [0.1759130, 0.1436267, 0.1260569],
            [-0.0247311, -0.0101253, -0.0010745],
            [0.0346500, 0.0223184, 0.0101350],
            [0.0198140, 0.0144073, 0.0043987],
            [-0.0469596, -0.0254485, -0.0117786],
            [-0.0898667, -0.0760911, -0.0740964],
            [0.0050194, 0.0038841, 0.0001374],
            [-0.0818750, -0.0321501, 0.0033399],
        ],
        scale: 1.7,
    },
    LightProbe {
        name: "galileos-tomb",
        coefficients: [
            [1.0351604, 0.7603549, 0.7074635],
            [0.4442150, 0.3430402, 0.3403777],
            [-0.2247797, -0.1828517, -0.1705181],
            [0.7110400, 0.5423169, 0.5587956],
            [0.6430452, 0.4971454, 0.5156357],
            [-0.1150112, -0.0936603, -0.0839287],
            [-0.3742487, -0.2755962, -0.2875017],
            [-0.1694954, -0.1343096, -0.1335315],
            [0.5515260, 0.4222179, 0.4162488],
        ],
        scale: 1.7,
    },
    LightProbe {
        name: "vine-street-kitchen",
        coefficients: [
            [0.6396604, 0.6740969, 0.7286833],
            [0.2828940, 0.3159227, 0.3313502],
            [0.4200835, 0.5994586, 0.7748295],
            [-0.0474917, -0.0372616, -0.0199377],
            [-0.0984616, -0.0765437, -0.0509038],
            [0.2496256, 0.3935312, 0.5333141],
            [0.3813504, 0.5424832, 0.7141644],
            [0.0583734, 0.0066377, -0.0234326],
            [-0.0325933, -0.0239167, -0.0330796],
        ],
        scale: 0.8,
    },
    LightProbe {
        name: "campus-sunset",
        coefficients: [
            [0.7870665, 0.9379944, 0.9799986],
            [0.4376419, 0.5579443, 0.7024107],
            [-0.1020717, -0.1824865, -0.2749662],
            [0.4543814, 0.3750162, 0.1968642],
            [0.1841687, 0.1396696, 0.0491580],
            [-0.1417495, -0.2186370, -0.3132702],
            [-0.3890121, -0.4033574, -0.3639718],
            [0.0872238, 0.0744587, 0.0353051],
            [0.6662600, 0.6706794, 0.5246173],
        ],
        scale: 1.0,
    },
    LightProbe {
        name: "funston-beach-sunset",
        coefficients: [
            [0.6841148, 0.6929004, 0.7069543],
            [0.3173355, 0.3694407, 0.4406839],
            [-0.1747193, -0.1737154, -0.1657420],
            [-0.4496467, -0.4155184, -0.3416573],
            [-0.1690202, -0.1703022, -0.1525870],
            [-0.0837808, -0.0940454, -0.1027518],
            [-0.0319670, -0.0214051, -0.0147691],
            [0.1641816, 0.1377558, 0.1010403],
            [0.3697189, 0.3097930, 0.2029923],
        ],
        scale: 1.8,
    },
];

impl LightProbe {
    /// Looks a probe up by name.
    pub fn by_name(name: &str) -> Option<&'static LightProbe> {
        PROBES.iter().find(|p| p.name == name)
    }

    /// Irradiance for unit normal `n` (Ramamoorthi & Hanrahan 2001, Eq. 13), times `scale`.
    pub fn irradiance(&self, n: Vec3) -> [f32; 3] {
        const C1: f32 = 0.429043;
        const C2: f32 = 0.511664;
        const C3: f32 = 0.743125;
        const C4: f32 = 0.886227;
        const C5: f32 = 0.247708;
        let l = &self.coefficients;
        let (x, y, z) = (n.x, n.y, n.z);
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let e = C1 * l[8][c] * (x * x - y * y) + C3 * l[6][c] * z * z + C4 * l[0][c] - C5 * l[6][c]
                + 2.0 * C1 * (l[4][c] * x * y + l[7][c] * x * z + l[5][c] * y * z)
                + 2.0 * C2 * (l[3][c] * x + l[1][c] * y + l[2][c] * z);
            *o = (e * self.scale).max(0.0);
        }
        out
    }
}

/// Shading mode of pass 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShadingMode {
    /// Grey AO only.
    AoOnly,
    /// Albedo x AO.
    Flat,
    /// Albedo x (ambient + diffuse headlight) x AO.
    Lambert,
    /// Albedo x SH irradiance of a probe x AO.
    SphericalHarmonics(&'static LightProbe),
}

impl fmt::Display for ShadingMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShadingMode::AoOnly => f.write_str("ao"),
            ShadingMode::Flat => f.write_str("flat"),
            ShadingMode::Lambert => f.write_str("lambert"),
            ShadingMode::SphericalHarmonics(p) => write!(f, "sh:{}", p.name),
        }
    }
}

impl FromStr for ShadingMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ao" => Ok(ShadingMode::AoOnly),
            "flat" => Ok(ShadingMode::Flat),
            "lambert" => Ok(ShadingMode::Lambert),
            "sh" => Ok(ShadingMode::SphericalHarmonics(&PROBES[0])),
            _ => s
                .strip_prefix("sh:")
                .and_then(LightProbe::by_name)
                .map(ShadingMode::SphericalHarmonics)
                .ok_or_else(|| {
                    let names: Vec<_> = PROBES.iter().map(|p| p.name).collect();
                    format!(
                        "unknown shading '{s}' (expected ao, flat, lambert, sh or sh:PROBE with PROBE one of {})",
                        names.join(", ")
                    )
                }),
        }
    }
}

/// Lambert shading's ambient term (the headlight adds [`LAMBERT_DIFFUSE`] times the cosine).
pub const LAMBERT_AMBIENT: f32 = 0.25;
/// Lambert shading's diffuse weight.
pub const LAMBERT_DIFFUSE: f32 = 0.75;

/// Colour of one covered pixel before AO (linear RGB).
#[inline]
pub fn shade_pixel(mode: ShadingMode, albedo: [f32; 3], position: Vec3, normal: Vec3, perspective: bool) -> [f32; 3] {
    match mode {
        ShadingMode::AoOnly => [1.0; 3],
        ShadingMode::Flat => albedo,
        ShadingMode::Lambert => {
            let to_eye = if perspective {
                (-position).normalize_or_zero()
            } else {
                Vec3::Z
            };
            let l = LAMBERT_AMBIENT + LAMBERT_DIFFUSE * normal.dot(to_eye).max(0.0);
            albedo.map(|a| a * l)
        }
        ShadingMode::SphericalHarmonics(probe) => {
            let e = probe.irradiance(normal);
            [albedo[0] * e[0], albedo[1] * e[1], albedo[2] * e[2]]
        }
    }
}

/// Composites the final image: `shade(mode) x AO` on covered pixels, darkened by `outline`'s
/// line weight ([`Outline::weights`]: `colour x (1 - weight)`), and `background` elsewhere.
/// Returns linear RGB.
pub fn composite(
    gbuffer: &GBuffer,
    ao: &AoImage,
    camera: &crate::Camera,
    mode: ShadingMode,
    background: [f32; 3],
    outline: &Outline,
) -> Vec<[f32; 3]> {
    let line_weights = outline
        .is_on()
        .then(|| outline.weights(&gbuffer.depth, gbuffer.width, gbuffer.height));
    (0..gbuffer.len())
        .map(|i| {
            if !gbuffer.is_covered(i) {
                return background;
            }
            let (x, y) = ((i % gbuffer.width as usize) as u32, (i / gbuffer.width as usize) as u32);
            let position = gbuffer.position_at(camera, x, y);
            let c = shade_pixel(
                mode,
                gbuffer.albedo[i],
                position,
                gbuffer.normal[i],
                camera.is_perspective(),
            );
            let ink = line_weights.as_ref().map_or(1.0, |weights| 1.0 - weights[i]);
            c.map(|v| v * ao.data[i] * ink)
        })
        .collect()
}

/// Linear to sRGB transfer (for 8-bit output).
#[inline]
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.0031308 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB to linear transfer, the inverse of [`linear_to_srgb`] (for colours files store as
/// displayed).
#[inline]
pub fn srgb_to_linear(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probes_are_positive_and_coloured() {
        for probe in &PROBES {
            let up = probe.irradiance(Vec3::Y);
            let front = probe.irradiance(Vec3::Z);
            assert!(up.iter().chain(&front).all(|&v| v >= 0.0), "{}", probe.name);
            assert!(up.iter().chain(&front).any(|&v| v > 0.1), "{}", probe.name);
        }
        // Grace Cathedral is warm from above in the published fit: red exceeds blue for +Y... and
        // the constant term alone gives c4 * L00 for a normal where the other terms cancel.
        let grace = &PROBES[0];
        let e = grace.irradiance(Vec3::new(0.0, 0.0, 0.0));
        let expect = 0.886227 * 0.78908 - 0.247708 * -0.15570;
        assert!((e[0] - expect).abs() < 1e-5);
    }

    #[test]
    fn shading_names_round_trip() {
        for s in ["ao", "flat", "lambert", "sh:campus-sunset"] {
            let m: ShadingMode = s.parse().unwrap();
            assert_eq!(m.to_string(), s);
        }
        assert!("sh:nowhere".parse::<ShadingMode>().is_err());
    }
}
