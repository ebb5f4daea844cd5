// Hardware depth (standard or reverse Z, perspective or orthographic) to the linear view depth
// the AO kernel reads: unproject the pixel centre with the inverse projection. The far plane's
// value (1 standard, 0 reverse) is background and becomes 0.

// `LinearizeUniforms` (generated from `ssrao_wgpu::uniforms::LinearizeUniforms`).
@group(0) @binding(0) var<uniform> u: LinearizeUniforms;
@group(0) @binding(1) var depth: texture_depth_2d;
@group(0) @binding(2) var linear_out: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.width || id.y >= u.height {
        return;
    }
    let p = vec2<i32>(id.xy);
    let d = textureLoad(depth, p, 0);
    var linear = 0.0;
    if d != u.background_depth {
        let ndc = vec4<f32>(pixel_center_ndc(vec2<f32>(p), vec2<f32>(f32(u.width), f32(u.height))), d, 1.0);
        let v = u.inverse_projection * ndc;
        linear = -v.z / v.w;
    }
    textureStore(linear_out, p, vec4<f32>(linear, 0.0, 0.0, 1.0));
}
