// The per-vertex variant's second half: the mesh drawn again over the G-buffer's depth, the
// vertices' AO interpolated across each triangle by the rasteriser.

// `frame` comes from gbuffer/common.wgsl, composed before this file.
@group(1) @binding(0) var<storage, read> vertex_ao: array<f32>;

struct Varying {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) ao: f32,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32, @location(0) position: vec3<f32>) -> Varying {
    let view_position = (frame.view * vec4<f32>(position, 1.0)).xyz;
    var out: Varying;
    out.clip = frame.proj * vec4<f32>(view_position, 1.0);
    out.ao = vertex_ao[index];
    return out;
}

@fragment
fn fs_main(in: Varying) -> @location(0) vec4<f32> {
    return vec4<f32>(in.ao, 0.0, 0.0, 1.0);
}
