// Half-resolution AO: the reduced frame and the depth-aware upsample. WGSL twin of
// `ssrao_core::kernel::half` (CPU specification; its module documentation says why one corner of
// each 2x2 block is kept, and how the upsample weighs its values). Depth here is the G-buffer
// target's: linear, 0 = background.

// `HalfUniforms` (generated from `ssrao_wgpu::uniforms::HalfUniforms`).
@group(0) @binding(0) var<uniform> u: HalfUniforms;
@group(0) @binding(1) var full_depth: texture_2d<f32>;
@group(0) @binding(2) var full_normal: texture_2d<f32>;
@group(0) @binding(3) var half_depth: texture_2d<f32>;    // unused by the downsample
@group(0) @binding(4) var half_kept: texture_2d<f32>;     // kept normal xyz; unused by the downsample
@group(0) @binding(5) var half_ao: texture_2d<f32>;       // unused by the downsample
@group(0) @binding(6) var depth_out: texture_storage_2d<r32float, write>;    // reduced depth
@group(0) @binding(7) var kept_out: texture_storage_2d<rgba32float, write>;  // kept normal
@group(0) @binding(8) var ao_out: texture_storage_2d<r32float, write>;       // the frame's AO

// frame::horizon_key, of a covered depth.
fn key_of(depth: f32) -> f32 {
    return select(-depth, 1.0 / depth, u.perspective == 1u);
}

// half::downsample: reduced pixel p keeps frame pixel 2p.
@compute @workgroup_size(8, 8)
fn downsample_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.half_width || id.y >= u.half_height {
        return;
    }
    let p = vec2<i32>(id.xy);
    let q = 2 * p;
    let depth = textureLoad(full_depth, q, 0).x;
    var normal = vec3<f32>(0.0);
    if is_covered(depth) && u.has_normals == 1u {
        normal = textureLoad(full_normal, q, 0).xyz;
    }
    textureStore(depth_out, p, vec4<f32>(depth, 0.0, 0.0, 1.0));
    textureStore(kept_out, p, vec4<f32>(normal, 0.0));
}

// half::continuation_weight
fn continuation_weight(miss: f32, cos_angle: f32) -> f32 {
    let depth = 1.0 - min(miss, 1.0);
    let c = max(cos_angle, 0.0);
    let c2 = c * c;
    return depth * depth * c2 * c2;
}

// The relative miss over the tolerance (`scale` = 1 / (|key| UPSAMPLE_TOLERANCE)) of covered
// reduced pixel h seen from frame pixel p, and the offset of the pixel it kept, 2h (yz).
fn miss_of(h: vec2<i32>, p: vec2<i32>, key: f32, scale: f32) -> vec3<f32> {
    let miss = abs(key_of(textureLoad(half_depth, h, 0).x) - key) * scale;
    return vec3<f32>(miss, vec2<f32>(2 * h - p));
}

// half::upsample, half::upsample_cells (the per-pixel part: `Frames::pixel`)
@compute @workgroup_size(8, 8)
fn upsample_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.full_width || id.y >= u.full_height {
        return;
    }
    let p = vec2<i32>(id.xy);
    let depth = textureLoad(full_depth, p, 0).x;
    var value = 1.0;
    let cell = p / 2;
    if is_covered(depth) && all((p & vec2<i32>(1)) == vec2<i32>(0)) {
        // The kept corner of its cell takes the cell's value.
        value = textureLoad(half_ao, cell, 0).x;
    } else if is_covered(depth) {
        let key = key_of(depth);
        let scale = 1.0 / (abs(key) * UPSAMPLE_TOLERANCE);
        var normal = vec3<f32>(0.0);
        if u.has_normals == 1u {
            normal = textureLoad(full_normal, p, 0).xyz;
        }
        let cells = vec2<i32>(i32(u.half_width), i32(u.half_height));
        let low = p / 2;
        let high = select(low, min(low + 1, cells - 1), (p & vec2<i32>(1)) == vec2<i32>(1));
        var total = 0.0;
        var weight_sum = 0.0;
        for (var hy = low.y; hy <= high.y; hy++) {
            for (var hx = low.x; hx <= high.x; hx++) {
                let h = vec2<i32>(hx, hy);
                if !is_covered(textureLoad(half_depth, h, 0).x) {
                    continue;
                }
                let m = miss_of(h, p, key, scale);
                let tent = max(1.0 - abs(m.y) * 0.5, 0.0) * max(1.0 - abs(m.z) * 0.5, 0.0);
                let kept_normal = textureLoad(half_kept, h, 0).xyz;
                var cos_angle = 1.0;
                if any(normal != vec3<f32>(0.0)) && any(kept_normal != vec3<f32>(0.0)) {
                    cos_angle = dot(normal, kept_normal);
                }
                let weight = tent * continuation_weight(m.x, cos_angle);
                total += weight * textureLoad(half_ao, h, 0).x;
                weight_sum += weight;
            }
        }
        if weight_sum > UPSAMPLE_MIN_WEIGHT {
            value = total / weight_sum;
        } else {
            // Nothing nearby continues the pixel's surface: the value that comes closest.
            var best_miss = 3.0e38;
            let around_low = max(p / 2 - 1, vec2<i32>(0));
            let around_high = min(p / 2 + 1, cells - 1);
            for (var hy = around_low.y; hy <= around_high.y; hy++) {
                for (var hx = around_low.x; hx <= around_high.x; hx++) {
                    let h = vec2<i32>(hx, hy);
                    if is_covered(textureLoad(half_depth, h, 0).x) {
                        let m = miss_of(h, p, key, scale);
                        if m.x < best_miss {
                            best_miss = m.x;
                            value = textureLoad(half_ao, h, 0).x;
                        }
                    }
                }
            }
        }
    }
    textureStore(ao_out, p, vec4<f32>(value, 0.0, 0.0, 1.0));
}
