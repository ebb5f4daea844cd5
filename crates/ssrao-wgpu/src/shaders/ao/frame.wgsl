// The AO pass, what every estimator shares: the bindings, the shaded point's set-up and the
// sample placement. WGSL twin of `ssrao_core::kernel::{frame, taps}` (CPU specification): every
// function names the CPU function it mirrors. Tap distances come precomputed from the host
// (`ssrao_core::tap_distances_jittered` per direction set and quarter-pixel radius slot) so both
// sides place samples at the same pixels; offsets are rounded half away from zero as on the CPU.

// `AoUniforms` (generated from `ssrao_wgpu::uniforms::AoUniforms`).
@group(0) @binding(0) var<uniform> u: AoUniforms;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;     // linear depth, 0 = background
@group(0) @binding(2) var position_tex: texture_2d<f32>;  // view-space position (MRT path)
@group(0) @binding(3) var normal_tex: texture_2d<f32>;    // view-space unit normal
@group(0) @binding(4) var<storage, read> directions: array<vec2<f32>>;
// Per direction set r and radius slot s: distances[(r * radius_slots + s) * (steps + 1)] = sample
// count, then the distances in pixels.
@group(0) @binding(5) var<storage, read> distances: array<f32>;
@group(0) @binding(6) var ao_out: texture_storage_2d<r32float, write>;

// The orthographic background's horizon key (the CPU's -infinity): below every real key.
const BACKGROUND_ORTHO_KEY: f32 = -3.0e38;

fn load_depth(p: vec2<i32>) -> f32 {
    return textureLoad(depth_tex, p, 0).x;
}

fn in_image(p: vec2<i32>) -> bool {
    return p.x >= 0 && p.y >= 0 && p.x < i32(u.width) && p.y < i32(u.height);
}

// frame::horizon_key
fn horizon_key(depth: f32) -> f32 {
    if u.perspective == 1u {
        return select(0.0, 1.0 / depth, is_covered(depth));
    }
    return select(BACKGROUND_ORTHO_KEY, -depth, is_covered(depth));
}

// Camera::unproject
fn unproject(p: vec2<i32>, depth: f32) -> vec3<f32> {
    let ndc = pixel_center_ndc(vec2<f32>(p), vec2<f32>(f32(u.width), f32(u.height)));
    return unproject_ndc(ndc, depth, vec2<f32>(u.half_x, u.half_y), u.perspective == 1u);
}

// GBuffer::position_at
fn position_at(p: vec2<i32>) -> vec3<f32> {
    if u.stored_positions == 1u {
        return textureLoad(position_tex, p, 0).xyz;
    }
    return unproject(p, load_depth(p));
}

// One axis of GBuffer::normals_from_depth: the neighbour difference with the smaller depth step.
fn depth_tangent(center: vec3<f32>, a: vec2<i32>, b: vec2<i32>, found: ptr<function, bool>) -> vec3<f32> {
    let a_ok = in_image(a) && is_covered(load_depth(a));
    let b_ok = in_image(b) && is_covered(load_depth(b));
    *found = a_ok || b_ok;
    if a_ok && b_ok {
        let da = position_at(a) - center;
        let db = center - position_at(b);
        return select(db, da, abs(da.z) <= abs(db.z));
    }
    if a_ok {
        return position_at(a) - center;
    }
    if b_ok {
        return center - position_at(b);
    }
    return vec3<f32>(0.0);
}

// GBuffer::normals_from_depth at one pixel.
fn normal_from_depth(p: vec2<i32>) -> vec3<f32> {
    let center = position_at(p);
    var has_x = false;
    var has_y = false;
    let dx = depth_tangent(center, p + vec2<i32>(1, 0), p - vec2<i32>(1, 0), &has_x);
    // Rows grow downwards, so "up" in view space is the previous row.
    let dy = depth_tangent(center, p - vec2<i32>(0, 1), p + vec2<i32>(0, 1), &has_y);
    var toward_camera = vec3<f32>(0.0, 0.0, 1.0);
    if u.perspective == 1u {
        toward_camera = normalize_or_zero(-center);
    }
    var n = toward_camera;
    if has_x && has_y {
        n = normalize_or_zero(cross(dx, dy));
    }
    return select(n, -n, dot(n, toward_camera) < 0.0);
}

fn normal_at(p: vec2<i32>) -> vec3<f32> {
    if u.normal_source == NORMALS_GBUFFER {
        return textureLoad(normal_tex, p, 0).xyz;
    }
    return normal_from_depth(p);
}

struct Radius {
    pixels: f32,
    world: f32,
}

// frame::integration_radius_at
fn integration_radius(pixels_per_unit: f32) -> Radius {
    var world: f32;
    var pixels: f32;
    switch u.radius_mode {
        case RADIUS_OBJECT_FRACTION: {
            world = u.radius_value * u.bounding_radius;
            pixels = world * pixels_per_unit;
        }
        case RADIUS_VIEW_FRACTION: {
            pixels = u.radius_value * u.diagonal;
            world = pixels / pixels_per_unit;
        }
        default: {
            world = u.radius_value;
            pixels = world * pixels_per_unit;
        }
    }
    let clamped = clamp(pixels, 1.0, u.max_radius_px);
    return Radius(clamped, world * clamped / max(pixels, 1e-30));
}

// f32::round: halves away from zero (WGSL's round() goes to even).
fn round_away(x: f32) -> f32 {
    let a = abs(x);
    let f = floor(a);
    let r = select(f, f + 1.0, a - f >= 0.5);
    return select(r, -r, x < 0.0);
}

// taps::sample_offset
fn sample_offset(dir: vec2<f32>, t: f32) -> vec2<i32> {
    return vec2<i32>(i32(round_away(dir.x * t)), i32(round_away(dir.y * t)));
}

// frame::map_occlusion
fn map_occlusion(occlusion: f32) -> f32 {
    let x = clamp(occlusion * u.occlusion_factor, 0.0, 1.0);
    if u.mapping == MAPPING_SMOOTHSTEP {
        return 1.0 - x * x * (3.0 - 2.0 * x);
    }
    return 1.0 - x;
}

// frame::Shaded, with frame::ScreenFrame's fields.
struct Shaded {
    pixel: vec2<i32>,
    key: f32,
    position: vec3<f32>,
    normal: vec3<f32>,
    falloff_b: f32,
    pixels_per_unit: f32,
    // ScreenFrame
    key_scale: f32,
    depth: f32,
    screen_normal: vec3<f32>,
}

// ScreenFrame::normal_of
fn screen_normal_of(s: Shaded, n: vec3<f32>, x: vec3<f32>) -> vec3<f32> {
    if u.perspective == 1u {
        return normalize_or_zero(vec3<f32>(n.x, n.y, -dot(n, x) / s.depth));
    }
    return n;
}
