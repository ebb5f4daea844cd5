// Pass 3: one direction of the edge-aware separable blur. WGSL twin of `ssrao_core::blur`.

// `BlurUniforms` (generated from `ssrao_wgpu::uniforms::BlurUniforms`).
@group(0) @binding(0) var<uniform> u: BlurUniforms;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;
@group(0) @binding(2) var normal_tex: texture_2d<f32>;
@group(0) @binding(3) var source: texture_2d<f32>;
@group(0) @binding(4) var destination: texture_storage_2d<r32float, write>;

// blur::blur_weight
fn blur_weight(offset: i32, depth_p: f32, depth_q: f32, normal_dot: f32) -> f32 {
    let sigma = f32(u.radius) * 0.5 + 0.5;
    let spatial = exp(-f32(offset * offset) / (2.0 * sigma * sigma));
    let relative = (depth_q - depth_p) / max(u.depth_sigma * depth_p, 1e-30);
    let depth_w = exp(-0.5 * relative * relative);
    // pow(0, p) is undefined in WGSL; the CPU's powf gives 0 there.
    var normal_w = 0.0;
    if normal_dot > 0.0 {
        normal_w = pow(normal_dot, u.normal_power);
    }
    return spatial * depth_w * normal_w;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.width || id.y >= u.height {
        return;
    }
    let p = vec2<i32>(id.xy);
    let center = textureLoad(source, p, 0).x;
    let depth_p = textureLoad(depth_tex, p, 0).x;
    if !is_covered(depth_p) {
        textureStore(destination, p, vec4<f32>(center, 0.0, 0.0, 1.0));
        return;
    }
    let normal_p = textureLoad(normal_tex, p, 0).xyz;
    let r = i32(u.radius);
    var sum = 0.0;
    var weight = 0.0;
    for (var o = -r; o <= r; o++) {
        var q = vec2<i32>(p.x, p.y + o);
        if u.horizontal == 1u {
            q = vec2<i32>(p.x + o, p.y);
        }
        if q.x < 0 || q.y < 0 || q.x >= i32(u.width) || q.y >= i32(u.height) {
            continue;
        }
        let depth_q = textureLoad(depth_tex, q, 0).x;
        if !is_covered(depth_q) {
            continue;
        }
        let w = blur_weight(o, depth_p, depth_q, dot(normal_p, textureLoad(normal_tex, q, 0).xyz));
        sum += w * textureLoad(source, q, 0).x;
        weight += w;
    }
    var value = center;
    if weight > 0.0 {
        value = sum / weight;
    }
    textureStore(destination, p, vec4<f32>(value, 0.0, 0.0, 1.0));
}
