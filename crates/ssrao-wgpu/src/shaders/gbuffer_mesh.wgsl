// Pass 1 for triangle meshes (and boxes, tessellated): rasterised, per-vertex normals
// interpolated and renormalised as `ssrao_trace::intersect::mesh_triangle` does.

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
}

struct MeshVarying {
    // Invariant so the per-vertex variant's second draw lands on exactly these depths.
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) view_position: vec3<f32>,
    @location(1) view_normal: vec3<f32>,
    @location(2) color: vec3<f32>,
}

@vertex
fn vs_main(v: MeshVertex) -> MeshVarying {
    let view_position = (frame.view * vec4<f32>(v.position, 1.0)).xyz;
    var out: MeshVarying;
    out.clip = frame.proj * vec4<f32>(view_position, 1.0);
    out.view_position = view_position;
    out.view_normal = (frame.view * vec4<f32>(v.normal, 0.0)).xyz;
    out.color = v.color;
    return out;
}

struct MeshOut {
    @location(0) linear_depth: f32,
    @location(1) position: vec4<f32>,
    @location(2) normal: vec4<f32>,
    @location(3) albedo: vec4<f32>,
}

@fragment
fn fs_main(in: MeshVarying) -> MeshOut {
    var out: MeshOut;
    out.linear_depth = -in.view_position.z;
    out.position = vec4<f32>(in.view_position, 1.0);
    out.normal = vec4<f32>(normalize(in.view_normal), 0.0);
    out.albedo = vec4<f32>(in.color, 1.0);
    return out;
}
