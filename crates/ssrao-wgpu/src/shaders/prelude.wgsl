// The prelude of every ssrao shader module. Before it come the generated declarations
// (`ssrao_wgpu::shaders`): the enum codes and constants of the core (ESTIMATOR_SEED,
// TANGENT_EPSILON, ...) and the module's uniform structs, each from its one Rust definition.
//
// Conventions of every pass (`ssrao_core::camera`, `ssrao_core::gbuffer`):
// - view space is right-handed, -Z forward; linear depth is -z_view;
// - image rows grow downwards, row 0 at the top; pixel (x, y) covers [x, x + 1) x [y, y + 1);
// - the G-buffer targets hold linear depth (0 = background, where the CPU's depth is infinite),
//   view-space positions (xyz, 1), unit view-space normals facing the eye (xyz, 0) and linear
//   albedo; AO targets hold ambient accessibility, 1 = open, 0 = fully occluded.

const PI: f32 = 3.14159265358979;
const FRAC_PI_2: f32 = 1.5707963267948966;

// GBuffer::is_covered, on the linear-depth target.
fn is_covered(depth: f32) -> bool {
    return depth > 0.0;
}

// Camera::pixel_center_ndc: the NDC of the centre of pixel `p` of an image of `size` pixels.
fn pixel_center_ndc(p: vec2<f32>, size: vec2<f32>) -> vec2<f32> {
    return vec2<f32>((2.0 * p.x + 1.0 - size.x) / size.x, (size.y - 2.0 * p.y - 1.0) / size.y);
}

// Camera::unproject: the view-space point at linear `depth` on the ray through `ndc`, for a
// projection whose half extents are `half` (tangents of the half fields of view, or half sizes).
fn unproject_ndc(ndc: vec2<f32>, depth: f32, half: vec2<f32>, perspective: bool) -> vec3<f32> {
    if perspective {
        return vec3<f32>(ndc.x * half.x * depth, ndc.y * half.y * depth, -depth);
    }
    return vec3<f32>(ndc.x * half.x, ndc.y * half.y, -depth);
}

// glam's Vec3::normalize_or_zero.
fn normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    if l > 0.0 && l < 3.0e38 {
        return v / l;
    }
    return vec3<f32>(0.0);
}
