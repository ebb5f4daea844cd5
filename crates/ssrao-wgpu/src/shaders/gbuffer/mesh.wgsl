// Pass 1 for triangle meshes (and boxes, tessellated): rasterised, per-vertex normals
// interpolated and renormalised as `ssrao_trace::intersect::mesh_triangle` does.

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
}

// A second vertex buffer: where each vertex lies on its mesh's cut-out mask and colour texture.
struct SurfaceVertex {
    @location(3) uv: vec2<f32>,
    // The mask's layer in `masks`, or NO_LAYER.
    @location(4) mask: u32,
    // The colour texture's layer in `textures`, or NO_LAYER.
    @location(5) texture: u32,
}

const NO_LAYER: u32 = 0xffffffffu;

// ssrao_scene::AlphaMask, one per layer: 1 where the surface is.
@group(1) @binding(0) var masks: texture_2d_array<u32>;
// ssrao_scene::ColorTexture, one per layer: sRGB bytes.
@group(1) @binding(1) var textures: texture_2d_array<f32>;

struct MeshVarying {
    // Invariant so the per-vertex variant's second draw lands on exactly these depths.
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) view_position: vec3<f32>,
    @location(1) view_normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) @interpolate(flat) mask: u32,
    @location(5) @interpolate(flat) texture: u32,
}

@vertex
fn vs_main(v: MeshVertex, m: SurfaceVertex) -> MeshVarying {
    let view_position = (frame.view * vec4<f32>(v.position, 1.0)).xyz;
    var out: MeshVarying;
    out.clip = frame.proj * vec4<f32>(view_position, 1.0);
    out.view_position = view_position;
    out.view_normal = (frame.view * vec4<f32>(v.normal, 0.0)).xyz;
    out.color = v.color;
    out.uv = m.uv;
    out.mask = m.mask;
    out.texture = m.texture;
    return out;
}

// ssrao_scene::AlphaMask::covers: the texel of `uv` (repeating), the same arithmetic.
fn covered(uv: vec2<f32>, layer: u32) -> bool {
    if layer == NO_LAYER {
        return true;
    }
    let size = textureDimensions(masks).x;
    let texel = min(vec2<u32>((uv - floor(uv)) * f32(size)), vec2<u32>(size - 1u));
    return textureLoad(masks, texel, layer, 0).r != 0u;
}

// ssrao_core::shading::srgb_to_linear.
fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        return v / 12.92;
    }
    return pow((v + 0.055) / 1.055, 2.4);
}

fn texel_color(x: u32, y: u32, layer: u32) -> vec3<f32> {
    let c = textureLoad(textures, vec2<u32>(x, y), layer, 0);
    return vec3<f32>(srgb_to_linear(c.r), srgb_to_linear(c.g), srgb_to_linear(c.b));
}

// ssrao_scene::ColorTexture::sample: bilinear in linear RGB, repeating; white without a texture.
fn texture_color(uv: vec2<f32>, layer: u32) -> vec3<f32> {
    if layer == NO_LAYER {
        return vec3<f32>(1.0);
    }
    let size = textureDimensions(textures).x;
    let side = i32(size);
    let x = (uv - floor(uv)) * f32(size) - 0.5;
    let low = floor(x);
    let first = vec2<u32>(((vec2<i32>(low) % side) + side) % side);
    let second = (first + 1u) % size;
    let f = x - low;
    let top = texel_color(first.x, first.y, layer) * (1.0 - f.x) + texel_color(second.x, first.y, layer) * f.x;
    let bottom = texel_color(first.x, second.y, layer) * (1.0 - f.x) + texel_color(second.x, second.y, layer) * f.x;
    return top * (1.0 - f.y) + bottom * f.y;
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
    if !covered(in.uv, in.mask) {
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
    out.albedo = vec4<f32>(in.color * texture_color(in.uv, in.texture), 1.0);
    return out;
}
