// The AO pass's entry points: the estimator of the pipeline (the override ESTIMATOR, one
// pipeline per estimator) at every covered pixel (`main`), or at every mesh vertex (the author's
// per-vertex variant, `vertex_main`).

override ESTIMATOR: u32 = ESTIMATOR_SEED;

// spec::shade_point: accessibility of a shaded point (view-space position, normal, linear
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
    if u.space == SPACE_SCREEN {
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
    switch ESTIMATOR {
        case ESTIMATOR_HORIZON: {
            return map_occlusion(1.0 - horizon_visibility(s, set_index, base, count, radius.world));
        }
        case ESTIMATOR_BITMASK: {
            return map_occlusion(1.0 - bitmask_visibility(s, set_index, base, count, radius.world));
        }
        default: {
            return seed_accessibility(s, set_index, base, count);
        }
    }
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

// The author's per-vertex variant (kernel::spec::vertex): AO of each mesh vertex, evaluated at
// the pixel it projects to with the vertex's own position and normal as the shaded point.
// `VertexFrame` is generated from `ssrao_wgpu::uniforms::VertexFrame`.
@group(1)
 @binding(0) var<uniform> vertex_frame: VertexFrame;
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

