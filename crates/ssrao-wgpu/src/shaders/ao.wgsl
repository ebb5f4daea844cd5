// Pass 2: the AO kernel. WGSL twin of `ssrao_core::kernel` (CPU reference): every function here
// names the CPU function it mirrors. Tap distances come precomputed from the host
// (`ssrao_core::tap_distances` per quarter-pixel radius slot) so both sides place samples at the
// same pixels; offsets are rounded half away from zero as on the CPU.

struct AoUniforms {
    width: u32,
    height: u32,
    perspective: u32,
    estimator: u32,          // 0 = seed (Eq. 1-4), 1 = horizon integral, 2 = visibility bitmask
    directions: u32,
    set_count: u32,          // 1, or 16 with the per-pixel rotation
    steps: u32,
    stored_positions: u32,   // 1 = MRT positions, 0 = unproject depth
    half_x: f32,             // tan(fov/2) * aspect (perspective) or half width (orthographic)
    half_y: f32,
    pixel_scale: f32,        // pixels per world unit at depth 1 (perspective) or everywhere
    diagonal: f32,
    radius_mode: u32,        // 0 = object fraction, 1 = view fraction, 2 = world
    radius_value: f32,
    max_radius_px: f32,
    falloff_target: f32,
    term: u32,               // 0 = direction, 1 = occluder normal
    min_cos_angle: f32,
    normalization: u32,      // 0 = hits (author), 1 = steps (Eq. 2)
    occlusion_factor: f32,
    mapping: u32,            // 0 = smoothstep (author), 1 = linear
    space: u32,              // 0 = world, 1 = screen
    normal_source: u32,      // 0 = G-buffer, 1 = from depth
    bounding_radius: f32,
    radius_slots: u32,
    thickness: f32,          // horizon integral: occluder thickness behind its surface, x R
    depth_ratio: f32,        // visibility bitmask: occluder depth / its extent along the march
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> u: AoUniforms;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;     // linear depth, 0 = background
@group(0) @binding(2) var position_tex: texture_2d<f32>;  // view-space position (MRT path)
@group(0) @binding(3) var normal_tex: texture_2d<f32>;    // view-space unit normal
@group(0) @binding(4) var<storage, read> directions: array<vec2<f32>>;
// Per direction set r and radius slot s: distances[(r * radius_slots + s) * (steps + 1)] = sample
// count, then the distances in pixels.
@group(0) @binding(5) var<storage, read> distances: array<f32>;
@group(0) @binding(6) var ao_out: texture_storage_2d<r32float, write>;

const ROTATION_PATTERN = array<u32, 16>(0u, 8u, 2u, 10u, 12u, 4u, 14u, 6u, 3u, 11u, 1u, 9u, 15u, 7u, 13u, 5u);
const TANGENT_EPSILON: f32 = 0.01;
const FRAC_PI_2: f32 = 1.5707963267948966;
const PI: f32 = 3.14159265358979;
const BACKGROUND_ORTHO_KEY: f32 = -3.0e38;

fn load_depth(p: vec2<i32>) -> f32 {
    return textureLoad(depth_tex, p, 0).x;
}

fn is_covered(depth: f32) -> bool {
    return depth > 0.0;
}

fn in_image(p: vec2<i32>) -> bool {
    return p.x >= 0 && p.y >= 0 && p.x < i32(u.width) && p.y < i32(u.height);
}

// kernel::horizon_key
fn horizon_key(depth: f32) -> f32 {
    if u.perspective == 1u {
        return select(0.0, 1.0 / depth, is_covered(depth));
    }
    return select(BACKGROUND_ORTHO_KEY, -depth, is_covered(depth));
}

// Camera::unproject
fn unproject(p: vec2<i32>, depth: f32) -> vec3<f32> {
    let w = f32(u.width);
    let h = f32(u.height);
    let ndc = vec2<f32>((2.0 * f32(p.x) + 1.0 - w) / w, (h - 2.0 * f32(p.y) - 1.0) / h);
    if u.perspective == 1u {
        return vec3<f32>(ndc.x * u.half_x * depth, ndc.y * u.half_y * depth, -depth);
    }
    return vec3<f32>(ndc.x * u.half_x, ndc.y * u.half_y, -depth);
}

// GBuffer::position_at
fn position_at(p: vec2<i32>) -> vec3<f32> {
    if u.stored_positions == 1u {
        return textureLoad(position_tex, p, 0).xyz;
    }
    return unproject(p, load_depth(p));
}

fn normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    if l > 0.0 && l < 3.0e38 {
        return v / l;
    }
    return vec3<f32>(0.0);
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
    if u.normal_source == 0u {
        return textureLoad(normal_tex, p, 0).xyz;
    }
    return normal_from_depth(p);
}

struct Radius {
    pixels: f32,
    world: f32,
}

// kernel::integration_radius_at
fn integration_radius(pixels_per_unit: f32) -> Radius {
    var world: f32;
    var pixels: f32;
    switch u.radius_mode {
        case 0u: {
            world = u.radius_value * u.bounding_radius;
            pixels = world * pixels_per_unit;
        }
        case 1u: {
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

// kernel::sample_offset
fn sample_offset(dir: vec2<f32>, t: f32) -> vec2<i32> {
    return vec2<i32>(i32(round_away(dir.x * t)), i32(round_away(dir.y * t)));
}

// kernel::map_occlusion
fn map_occlusion(occlusion: f32) -> f32 {
    let x = clamp(occlusion * u.occlusion_factor, 0.0, 1.0);
    if u.mapping == 0u {
        return 1.0 - x * x * (3.0 - 2.0 * x);
    }
    return 1.0 - x;
}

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

// Frame::visible_sample: Eq. 3 and 4 for a sample above the horizon; returns (contribution, hit).
fn visible_sample(s: Shaded, q: vec2<i32>, key_q: f32) -> vec2<f32> {
    var dot_value: f32;
    var len: f32;
    var distance_sq: f32;
    if u.space == 0u {
        let to_occluder = position_at(q) - s.position;
        distance_sq = dot(to_occluder, to_occluder);
        if u.term == 0u {
            dot_value = dot(s.normal, to_occluder);
        } else {
            dot_value = -dot(normal_at(q), to_occluder);
        }
        len = sqrt(distance_sq);
    } else {
        let offset = q - s.pixel;
        let to_occluder = vec3<f32>(f32(offset.x), -f32(offset.y), (key_q - s.key) * s.key_scale);
        let length_sq = dot(to_occluder, to_occluder);
        if u.term == 0u {
            dot_value = dot(s.screen_normal, to_occluder);
        } else {
            dot_value = -dot(screen_normal_of(s, normal_at(q), position_at(q)), to_occluder);
        }
        len = sqrt(length_sq);
        distance_sq = length_sq / (s.pixels_per_unit * s.pixels_per_unit);
    }
    if len > 0.0 && dot_value > u.min_cos_angle * len {
        return vec2<f32>(dot_value / (len * (s.falloff_b * distance_sq + 1.0)), 1.0);
    }
    return vec2<f32>(0.0, 0.0);
}

// seed_total for the common configuration (world space, direction term): Eq. 3 and 4 for every
// sample without a divergent branch or calls, kept only where the sample rose (the same
// arithmetic as visible_sample). Kept apart from the general loop so that the shader compiler
// does not allocate registers for every option inside it.
fn seed_total_common(s: Shaded, set_index: u32, base: u32, count: u32) -> f32 {
    let planned = f32(max(count, 1u));
    var total = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let dir = directions[set_index * u.directions + d];
        var horizon = 0.0;
        var sum = 0.0;
        var hits = 0.0;
        for (var j = 0u; j < count; j++) {
            let offset = sample_offset(dir, distances[base + 1u + j]);
            if offset.x == 0 && offset.y == 0 {
                continue;
            }
            let q = s.pixel + offset;
            // Offsets grow along the ray, so the first sample outside the image ends it.
            if !in_image(q) {
                break;
            }
            let depth_q = load_depth(q);
            let key_q = horizon_key(depth_q);
            let inv_distance = 1.0 / length(vec2<f32>(offset));
            let coefficient = (key_q - s.key) * inv_distance;
            let rose = coefficient > horizon;
            horizon = max(horizon, coefficient);
            {
                var to_occluder: vec3<f32>;
                if u.stored_positions == 1u {
                    to_occluder = textureLoad(position_tex, q, 0).xyz - s.position;
                } else {
                    to_occluder = unproject(q, depth_q) - s.position;
                }
                let distance_sq = dot(to_occluder, to_occluder);
                let dot_value = dot(s.normal, to_occluder);
                let len = sqrt(distance_sq);
                let counted = rose && len > 0.0 && dot_value > u.min_cos_angle * len;
                sum += select(0.0, dot_value / (len * (s.falloff_b * distance_sq + 1.0)), counted);
                hits += select(0.0, 1.0, counted);
            }
        }
        if u.normalization == 0u {
            total += sum / max(hits, 1.0);
        } else {
            total += sum / planned;
        }
    }
    return total;
}

// Frame::scalar_pixel + ray_value: the note's estimator summed over directions.
fn seed_total(s: Shaded, set_index: u32, base: u32, count: u32) -> f32 {
    let planned = f32(max(count, 1u));
    var total = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let dir = directions[set_index * u.directions + d];
        var horizon = 0.0;
        var sum = 0.0;
        var hits = 0.0;
        for (var j = 0u; j < count; j++) {
            let offset = sample_offset(dir, distances[base + 1u + j]);
            if offset.x == 0 && offset.y == 0 {
                continue;
            }
            let q = s.pixel + offset;
            // Offsets grow along the ray, so the first sample outside the image ends it.
            if !in_image(q) {
                break;
            }
            let depth_q = load_depth(q);
            let key_q = horizon_key(depth_q);
            let inv_distance = 1.0 / length(vec2<f32>(offset));
            let coefficient = (key_q - s.key) * inv_distance;
            let rose = coefficient > horizon;
            horizon = max(horizon, coefficient);
            if rose {
                let contribution = visible_sample(s, q, key_q);
                sum += contribution.x;
                hits += contribution.y;
            }
        }
        if u.normalization == 0u {
            total += sum / max(hits, 1.0);
        } else {
            total += sum / planned;
        }
    }
    return total;
}

// Frame::horizon_integral (with Frame::scalar_horizon and half_slice): cosine-weighted
// visibility, hard cutoff at the world radius, normalised by the open-hemisphere sum. Samples'
// positions are reconstructed from their depth (HorizonMarch::sample_position), horizons kept as
// the key c|c| (HorizonMarch::key).
fn horizon_visibility(s: Shaded, set_index: u32, base: u32, count: u32, world_radius: f32) -> f32 {
    let m = march_of(s, world_radius);
    let view = m.view;
    let radius_sq = m.radius_sq;
    let thickness_sq = (u.thickness * world_radius) * (u.thickness * world_radius);
    let line_scale = 1.0 / max(-s.position.z, 1.17549435e-38);
    var visibility = 0.0;
    var open = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let screen_dir = directions[set_index * u.directions + d];
        var horizon_key = -1.0;
        for (var j = 0u; j < count; j++) {
            let offset = sample_offset(screen_dir, distances[base + 1u + j]);
            if offset.x == 0 && offset.y == 0 {
                continue;
            }
            if !in_image(s.pixel + offset) {
                break;
            }
            let sample = sample_front(s, m, offset);
            if sample.w == 0.0 {
                continue;
            }
            let front = sample.xyz;
            var to_sample = front - s.position;
            var distance_sq = dot(to_sample, to_sample);
            // HorizonMarch::occluder: beyond the radius, the first point of the line of sight
            // behind the front surface (within the thickness) inside it, as |l|^2 times its
            // offset (squared length |l|^4 R^2).
            if distance_sq > radius_sq {
                if thickness_sq <= 0.0 {
                    continue;
                }
                var line = vec3<f32>(0.0, 0.0, -1.0);
                if u.perspective == 1u {
                    line = front * line_scale;
                }
                let line_sq = dot(line, line);
                let along = dot(line, to_sample);
                let discriminant = along * along - line_sq * (distance_sq - radius_sq);
                let entry = -along - sqrt(max(discriminant, 0.0));
                if !(along < 0.0 && discriminant >= 0.0 && entry * entry <= thickness_sq * line_sq) {
                    continue;
                }
                to_sample = to_sample * line_sq + line * entry;
                distance_sq = (line_sq * line_sq) * radius_sq;
            }
            if distance_sq <= 0.0 {
                continue;
            }
            let above = dot(to_sample, s.normal);
            if above <= 0.0 || above * above <= TANGENT_EPSILON * TANGENT_EPSILON * distance_sq {
                continue;
            }
            let toward_view = dot(to_sample, view);
            horizon_key = max(horizon_key, toward_view * abs(toward_view) / distance_sq);
        }
        let cos_theta = clamp(select(sqrt(horizon_key), -sqrt(-horizon_key), horizon_key < 0.0), -1.0, 1.0);
        // half_slice: |n_p| cos(gamma) = n . view, |n_p| sin(gamma) = n . u.
        let slice = half_slice_of(screen_dir, view, s.normal);
        if !slice.valid {
            continue;
        }
        let normal_on_view = slice.normal_on_view;
        let normal_on_ortho = slice.normal_on_ortho;
        let gamma = slice.gamma;
        let theta = acos(cos_theta);
        let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
        let clamped = theta - gamma >= FRAC_PI_2;
        let h_end = select(theta, gamma + FRAC_PI_2, clamped);
        let weighted_cos = select(
            (2.0 * cos_theta * cos_theta - 1.0) * normal_on_view + (2.0 * cos_theta * sin_theta) * normal_on_ortho,
            -normal_on_view,
            clamped,
        );
        visibility += 0.25 * (normal_on_view - weighted_cos + 2.0 * h_end * normal_on_ortho);
        open += slice.open;
    }
    if open > 0.0 {
        return clamp(visibility / open, 0.0, 1.0);
    }
    return 1.0;
}

const BITMASK_SECTORS: u32 = 32u;

// sectors_below
fn sectors_below(count: u32) -> u32 {
    return select((1u << min(count, 31u)) - 1u, 0xffffffffu, count >= 32u);
}

// HalfSlice (kernel.rs): one half-slice of the visibility bitmask.
struct HalfSlice {
    normal_on_view: f32,
    normal_on_ortho: f32,
    gamma: f32,
    limit_cos: f32,
    sector_scale: f32,   // 0 = a vanishing side (the CPU's infinity)
    open: f32,
    valid: bool,
}

// HalfSlice::new
fn half_slice_of(screen_dir: vec2<f32>, view: vec3<f32>, normal: vec3<f32>) -> HalfSlice {
    var slice: HalfSlice;
    let dir = vec2<f32>(screen_dir.x, -screen_dir.y);
    let normal_on_view = dot(normal, view);
    let dir_on_view = dir.x * view.x + dir.y * view.y;
    let ortho_sq = dot(dir, dir) - dir_on_view * dir_on_view;
    var normal_on_ortho = 0.0;
    if ortho_sq > 0.0 {
        normal_on_ortho = (normal.x * dir.x + normal.y * dir.y - normal_on_view * dir_on_view) / sqrt(ortho_sq);
    }
    let projected_length = sqrt(normal_on_view * normal_on_view + normal_on_ortho * normal_on_ortho);
    slice.valid = projected_length > 1e-6;
    if !slice.valid {
        return slice;
    }
    let cos_gamma = clamp(normal_on_view / projected_length, -1.0, 1.0);
    slice.normal_on_view = normal_on_view;
    slice.normal_on_ortho = normal_on_ortho;
    slice.gamma = acos(cos_gamma) * select(1.0, -1.0, normal_on_ortho < 0.0);
    slice.limit_cos = clamp(-normal_on_ortho / projected_length, -1.0, 1.0);
    let span = 1.0 - slice.limit_cos;
    slice.sector_scale = select(0.0, f32(BITMASK_SECTORS) / span, span > 1e-6);
    slice.open = 0.25 * (2.0 * normal_on_view + (2.0 * slice.gamma + PI) * normal_on_ortho);
    return slice;
}

// HalfSlice::sector
fn slice_sector(slice: HalfSlice, cos_theta: f32) -> u32 {
    return u32(clamp((1.0 - cos_theta) * slice.sector_scale + 0.5, 0.0, f32(BITMASK_SECTORS) + 0.5));
}

// HalfSlice::antiderivative
fn slice_antiderivative(slice: HalfSlice, cos_theta: f32, sin_theta: f32, theta: f32) -> f32 {
    let weighted = (2.0 * cos_theta * cos_theta - 1.0) * slice.normal_on_view + (2.0 * cos_theta * sin_theta) * slice.normal_on_ortho;
    return 0.25 * (2.0 * theta * slice.normal_on_ortho - weighted);
}

// HalfSlice::antiderivative_at
fn slice_antiderivative_at(slice: HalfSlice, i: u32) -> f32 {
    if i >= BITMASK_SECTORS {
        let sin_limit = sqrt(max(1.0 - slice.limit_cos * slice.limit_cos, 0.0));
        return slice_antiderivative(slice, slice.limit_cos, sin_limit, slice.gamma + FRAC_PI_2);
    }
    let cos_theta = clamp(1.0 - f32(i) / slice.sector_scale, -1.0, 1.0);
    let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
    return slice_antiderivative(slice, cos_theta, sin_theta, acos(cos_theta));
}

// HalfSlice::occluded
fn slice_occluded(slice: HalfSlice, mask_in: u32) -> f32 {
    var mask = mask_in;
    var total = 0.0;
    while mask != 0u {
        let run_start = countTrailingZeros(mask);
        let run_end = run_start + countTrailingZeros(~(mask >> run_start));
        total += slice_antiderivative_at(slice, run_end) - slice_antiderivative_at(slice, run_start);
        mask &= ~sectors_below(run_end);
    }
    return clamp(total, 0.0, max(slice.open, 0.0));
}

// RUN_LINK (kernel.rs)
const RUN_LINK: f32 = 8.0;

// HorizonMarch (Frame::visibility_march): what both visibility marches need about the shaded
// point.
struct March {
    plane: vec2<f32>,
    plane_step: vec2<f32>,
    view: vec3<f32>,
    radius_sq: f32,
}

// Frame::visibility_march
fn march_of(s: Shaded, world_radius: f32) -> March {
    var m: March;
    m.view = vec3<f32>(0.0, 0.0, 1.0);
    if u.perspective == 1u {
        let l = length(s.position);
        m.view = select(vec3<f32>(0.0, 0.0, 1.0), -s.position / l, l > 0.0);
    }
    let w = f32(u.width);
    let h = f32(u.height);
    m.plane = vec2<f32>((2.0 * f32(s.pixel.x) + 1.0 - w) / w * u.half_x, (h - 2.0 * f32(s.pixel.y) - 1.0) / h * u.half_y);
    m.plane_step = vec2<f32>(2.0 * u.half_x / w, -2.0 * u.half_y / h);
    m.radius_sq = world_radius * world_radius;
    return m;
}

// HorizonMarch::sample_position of the sample `offset` pixels away; w = 0 for background.
fn sample_front(s: Shaded, m: March, offset: vec2<i32>) -> vec4<f32> {
    let depth_q = load_depth(s.pixel + offset);
    if !is_covered(depth_q) {
        return vec4<f32>(0.0);
    }
    var coords = m.plane + vec2<f32>(offset) * m.plane_step;
    if u.perspective == 1u {
        coords = coords * depth_q;
    }
    return vec4<f32>(coords, -depth_q, 1.0);
}

// segment_sectors
fn segment_sectors(s: Shaded, m: March, slice: HalfSlice, front: vec3<f32>, thickness: f32) -> u32 {
    let to_sample = front - s.position;
    let front_above = dot(to_sample, s.normal);
    if front_above <= 0.0 || front_above * front_above <= TANGENT_EPSILON * TANGENT_EPSILON * dot(to_sample, to_sample) {
        return 0u;
    }
    var line = vec3<f32>(0.0, 0.0, -1.0);
    if u.perspective == 1u {
        line = front * (1.0 / length(front));
    }
    let along = dot(line, to_sample);
    let discriminant = along * along - (dot(to_sample, to_sample) - m.radius_sq);
    if discriminant < 0.0 {
        return 0u;
    }
    let root = sqrt(discriminant);
    let near = max(-along - root, 0.0);
    let far = min(-along + root, thickness);
    if near >= far {
        return 0u;
    }
    let first = to_sample + line * near;
    let last = to_sample + line * far;
    let first_sq = dot(first, first);
    let last_sq = dot(last, last);
    // A front surface inside the ball is the segment's first point, already tested above.
    if near > 0.0 {
        let above = dot(first, s.normal);
        if above <= 0.0 || above * above <= TANGENT_EPSILON * TANGENT_EPSILON * first_sq {
            return 0u;
        }
    }
    if last_sq <= 0.0 {
        return 0u;
    }
    let first_cos = dot(first, m.view) / sqrt(first_sq);
    let last_cos = dot(last, m.view) / sqrt(last_sq);
    let nearest = slice_sector(slice, max(first_cos, last_cos));
    let farthest = slice_sector(slice, min(first_cos, last_cos));
    return sectors_below(farthest) & ~sectors_below(nearest);
}

// The second visit of Frame::sector_mask's `emit`: the samples of taps start..end of one
// occluder (from its first sample above the tangent plane to its last), each hiding `thickness`
// of its line of sight.
fn run_sectors(s: Shaded, m: March, slice: HalfSlice, screen_dir: vec2<f32>, base: u32, start: u32, end: u32, thickness: f32) -> u32 {
    var mask = 0u;
    for (var j = start; j < end; j++) {
        let offset = sample_offset(screen_dir, distances[base + 1u + j]);
        if offset.x == 0 && offset.y == 0 {
            continue;
        }
        let front = sample_front(s, m, offset);
        if front.w > 0.0 {
            mask |= segment_sectors(s, m, slice, front.xyz, thickness);
        }
    }
    return mask;
}

// Frame::bitmask_visibility with Frame::sector_mask.
fn bitmask_visibility(s: Shaded, set_index: u32, base: u32, count: u32, world_radius: f32) -> f32 {
    let m = march_of(s, world_radius);
    var visibility = 0.0;
    var open = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let screen_dir = directions[set_index * u.directions + d];
        let slice = half_slice_of(screen_dir, m.view, s.normal);
        if !slice.valid {
            continue;
        }
        var mask = 0u;
        if slice.sector_scale > 0.0 {
            // The open occluder (Run): the offset of its latest sample, the spacing
            // at its first sample, and its first and latest samples above the tangent plane
            // (Above: offsets and tap indices; has_above: any yet).
            var run_open = false;
            var run_last = vec3<f32>(0.0);
            var run_spacing = 0.0;
            var has_above = false;
            var above_first = vec3<f32>(0.0);
            var above_last = vec3<f32>(0.0);
            var above_first_j = 0u;
            var above_last_j = 0u;
            var previous = vec2<i32>(0, 0);
            for (var j = 0u; j < count; j++) {
                let offset = sample_offset(screen_dir, distances[base + 1u + j]);
                if offset.x == 0 && offset.y == 0 {
                    continue;
                }
                if !in_image(s.pixel + offset) {
                    break;
                }
                let step = length(vec2<f32>(offset - previous));
                previous = offset;
                let front = sample_front(s, m, offset);
                if front.w == 0.0 {
                    if run_open && has_above {
                        let thickness = u.depth_ratio * max(length(above_last - above_first), run_spacing);
                        mask |= run_sectors(s, m, slice, screen_dir, base, above_first_j, above_last_j + 1u, thickness);
                    }
                    run_open = false;
                    continue;
                }
                let to_sample = front.xyz - s.position;
                let units_per_pixel = 1.0 / u.pixel_scale;
                var spacing = step * units_per_pixel;
                if u.perspective == 1u {
                    spacing = step * (-front.z) * units_per_pixel;
                }
                let link = RUN_LINK * spacing;
                let gap = to_sample - run_last;
                if run_open && dot(gap, gap) <= link * link {
                    run_last = to_sample;
                } else {
                    if run_open && has_above {
                        let thickness = u.depth_ratio * max(length(above_last - above_first), run_spacing);
                        mask |= run_sectors(s, m, slice, screen_dir, base, above_first_j, above_last_j + 1u, thickness);
                    }
                    run_open = true;
                    run_last = to_sample;
                    run_spacing = spacing;
                    has_above = false;
                }
                let rise = dot(to_sample, s.normal);
                if rise > 0.0 && rise * rise > TANGENT_EPSILON * TANGENT_EPSILON * dot(to_sample, to_sample) {
                    if !has_above {
                        above_first = to_sample;
                        above_first_j = j;
                    }
                    above_last = to_sample;
                    above_last_j = j;
                    has_above = true;
                }
            }
            if run_open && has_above {
                let thickness = u.depth_ratio * max(length(above_last - above_first), run_spacing);
                mask |= run_sectors(s, m, slice, screen_dir, base, above_first_j, above_last_j + 1u, thickness);
            }
        }
        visibility += slice.open - slice_occluded(slice, mask);
        open += slice.open;
    }
    if open > 0.0 {
        return clamp(visibility / open, 0.0, 1.0);
    }
    return 1.0;
}

// Frame::shade_point: accessibility of a shaded point (view-space position, normal, linear
// depth) sampled around pixel p.
fn accessibility(p: vec2<i32>, depth: f32, position: vec3<f32>, normal: vec3<f32>) -> f32 {
    var pixels_per_unit = u.pixel_scale;
    if u.perspective == 1u {
        pixels_per_unit = u.pixel_scale / depth;
    }
    let radius = integration_radius(pixels_per_unit);
    var s: Shaded;
    s.pixel = p;
    s.key = horizon_key(depth);
    s.position = position;
    s.normal = normal;
    s.falloff_b = (1.0 / u.falloff_target - 1.0) / max(radius.world * radius.world, 1e-30);
    s.pixels_per_unit = pixels_per_unit;
    s.depth = depth;
    if u.space == 1u {
        if u.perspective == 1u {
            s.key_scale = depth * depth * pixels_per_unit;
        } else {
            s.key_scale = pixels_per_unit;
        }
        s.screen_normal = screen_normal_of(s, normal, position);
    }
    var set_index = 0u;
    if u.set_count > 1u {
        set_index = ROTATION_PATTERN[(u32(p.y) & 3u) * 4u + (u32(p.x) & 3u)];
    }
    // quantized_radius: the pixel radius in quarter pixels (x4 is exact, as the CPU's /0.25).
    let slot = min(u32(round_away(radius.pixels * 4.0)), u.radius_slots - 1u);
    // Each direction set has its own distances (`ssrao_core::directions::step_jitter`).
    let base = (set_index * u.radius_slots + slot) * (u.steps + 1u);
    let count = u32(distances[base]);
    if u.estimator == 1u {
        return map_occlusion(1.0 - horizon_visibility(s, set_index, base, count, radius.world));
    }
    if u.estimator == 2u {
        return map_occlusion(1.0 - bitmask_visibility(s, set_index, base, count, radius.world));
    }
    if u.space == 0u && u.term == 0u {
        return map_occlusion(seed_total_common(s, set_index, base, count) / f32(u.directions));
    }
    return map_occlusion(seed_total(s, set_index, base, count) / f32(u.directions));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.width || id.y >= u.height {
        return;
    }
    let p = vec2<i32>(id.xy);
    let depth = load_depth(p);
    var value = 1.0;
    if is_covered(depth) {
        value = accessibility(p, depth, position_at(p), normal_at(p));
    }
    textureStore(ao_out, p, vec4<f32>(value, 0.0, 0.0, 1.0));
}

// The author's per-vertex variant (kernel::vertex_ao): AO of each mesh vertex, evaluated at the
// pixel it projects to with the vertex's own position and normal as the shaded point.
struct VertexFrame {
    view: mat4x4<f32>,
    proj: mat4x4<f32>,
    vertex_count: u32,
    near: f32,
    far: f32,
    _pad: u32,
}

@group(1) @binding(0) var<uniform> vertex_frame: VertexFrame;
// Position, normal, colour: 9 floats per vertex (the G-buffer pass's vertex buffer).
@group(1) @binding(1) var<storage, read> vertices: array<f32>;
@group(1) @binding(2) var<storage, read_write> vertex_ao: array<f32>;

@compute @workgroup_size(64)
fn vertex_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if v >= vertex_frame.vertex_count {
        return;
    }
    let b = v * 9u;
    let world = vec3<f32>(vertices[b], vertices[b + 1u], vertices[b + 2u]);
    let world_normal = vec3<f32>(vertices[b + 3u], vertices[b + 4u], vertices[b + 5u]);
    let position = (vertex_frame.view * vec4<f32>(world, 1.0)).xyz;
    let normal = normalize_or_zero((vertex_frame.view * vec4<f32>(world_normal, 0.0)).xyz);
    let depth = -position.z;
    var value = 1.0;
    if depth >= vertex_frame.near && depth <= vertex_frame.far {
        let clip = vertex_frame.proj * vec4<f32>(position, 1.0);
        let ndc = clip.xy / clip.w;
        let pixel = vec2<i32>(
            i32(floor((ndc.x + 1.0) * 0.5 * f32(u.width))),
            i32(floor((1.0 - ndc.y) * 0.5 * f32(u.height))),
        );
        if in_image(pixel) {
            value = accessibility(pixel, depth, position, normal);
        }
    }
    vertex_ao[v] = value;
}
