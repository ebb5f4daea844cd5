// Pass 1 for triangle meshes (and boxes, tessellated): rasterised, per-vertex normals
// interpolated and renormalised as `ssrao_trace::intersect::mesh_triangle` does.

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
}

// A second vertex buffer: where each vertex lies on its mesh's cut-out mask.
struct MaskVertex {
    @location(3) uv: vec2<f32>,
    // The mask's layer in `masks`, or NO_MASK.
    @location(4) layer: u32,
}

const NO_MASK: u32 = 0xffffffffu;

// ssrao_scene::AlphaMask, one per layer: 1 where the surface is.
@group(1) @binding(0) var masks: texture_2d_array<u32>;

struct MeshVarying {
    // Invariant so the per-vertex variant's second draw lands on exactly these depths.
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) view_position: vec3<f32>,
    @location(1) view_normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) @interpolate(flat) layer: u32,
}

@vertex
fn vs_main(v: MeshVertex, m: MaskVertex) -> MeshVarying {
    let view_position = (frame.view * vec4<f32>(v.position, 1.0)).xyz;
    var out: MeshVarying;
    out.clip = frame.proj * vec4<f32>(view_position, 1.0);
    out.view_position = view_position;
    out.view_normal = (frame.view * vec4<f32>(v.normal, 0.0)).xyz;
    out.color = v.color;
    out.uv = m.uv;
    out.layer = m.layer;
    return out;
}

// ssrao_scene::AlphaMask::covers: the texel of `uv` (repeating), the same arithmetic.
fn covered(uv: vec2<f32>, layer: u32) -> bool {
    if layer == NO_MASK {
        return true;
    }
    let size = textureDimensions(masks).x;
    let texel = min(vec2<u32>((uv - floor(uv)) * f32(size)), vec2<u32>(size - 1u));
    return textureLoad(masks, texel, layer, 0).r != 0u;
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
    // ssrao_core::gbuffer::face_eye: the interpolated normal on the eye's side of the triangle
    // whatever its winding (the plane from the position's derivatives), then bent to face the eye.
    var ray = vec3<f32>(0.0, 0.0, -1.0);
    if frame.perspective == 1u {
        ray = normalize(in.view_position);
    }
    // Derivatives before the mask's discard, in uniform control flow.
    var eye_side = cross(dpdx(in.view_position), dpdy(in.view_position));
    if !covered(in.uv, in.layer) {
        discard;
    }
    if dot(eye_side, eye_side) == 0.0 {
        eye_side = -ray;
    }
    if dot(eye_side, ray) > 0.0 {
        eye_side = -eye_side;
    }
    var normal = normalize(in.view_normal);
    if dot(normal, eye_side) < 0.0 {
        normal = -normal;
    }
    out.normal = vec4<f32>(bend_to_eye(normal, ray), 0.0);
    out.albedo = vec4<f32>(in.color, 1.0);
    return out;
}
