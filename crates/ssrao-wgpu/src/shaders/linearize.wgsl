// Hardware depth (standard or reverse Z, perspective or orthographic) to the linear view depth
// the AO kernel reads: unproject the pixel centre with the inverse projection. The far plane's
// value (1 standard, 0 reverse) is background and becomes 0.

struct LinearizeUniforms {
    inverse_projection: mat4x4<f32>,
    width: u32,
    height: u32,
    background_depth: f32,
    _pad: u32,
}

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
        let w = f32(u.width);
        let h = f32(u.height);
        let ndc = vec4<f32>((2.0 * f32(p.x) + 1.0 - w) / w, (h - 2.0 * f32(p.y) - 1.0) / h, d, 1.0);
        let v = u.inverse_projection * ndc;
        linear = -v.z / v.w;
    }
    textureStore(linear_out, p, vec4<f32>(linear, 0.0, 0.0, 1.0));
}
