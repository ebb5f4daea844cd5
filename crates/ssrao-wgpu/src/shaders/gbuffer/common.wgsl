// Pass 1 (G-buffer), shared by every geometry kind: the camera and the render targets (the
// prelude's conventions; clip depth in [0, 1]).

// `FrameUniforms` (generated from `ssrao_wgpu::uniforms::FrameUniforms`).
@group(0) @binding(0) var<uniform> frame: FrameUniforms;

// The multiple render targets of the note's MRT path.
struct GBufferOut {
    @location(0) linear_depth: f32,
    @location(1) position: vec4<f32>,
    @location(2) normal: vec4<f32>,
    @location(3) albedo: vec4<f32>,
    @builtin(frag_depth) frag_depth: f32,
}

struct ViewRay {
    origin: vec3<f32>,
    dir: vec3<f32>,
}

// Camera::view_ray through the centre of the pixel under `frag_xy` (which is that centre).
fn view_ray(frag_xy: vec2<f32>) -> ViewRay {
    let ndc = pixel_center_ndc(floor(frag_xy), vec2<f32>(frame.width, frame.height));
    if frame.perspective == 1u {
        return ViewRay(vec3<f32>(0.0), normalize(vec3<f32>(ndc.x * frame.half_x, ndc.y * frame.half_y, -1.0)));
    }
    return ViewRay(vec3<f32>(ndc.x * frame.half_x, ndc.y * frame.half_y, 0.0), vec3<f32>(0.0, 0.0, -1.0));
}

// ssrao_core::gbuffer::bend_to_eye: a unit normal on the eye's side of its surface, seen along
// the unit `ray`, turned towards the eye where its cosine with the direction to the eye is less
// than MIN_EYE_COS (generated from the core's), to that cosine (interpolated and estimated
// normals face away at silhouettes).
fn bend_to_eye(normal: vec3<f32>, ray: vec3<f32>) -> vec3<f32> {
    let away = dot(normal, ray);
    if away <= -MIN_EYE_COS {
        return normal;
    }
    let across = normal - ray * away;
    let length_sq = dot(across, across);
    if length_sq > 0.0 {
        return across * (inverseSqrt(length_sq) * sqrt(1.0 - MIN_EYE_COS * MIN_EYE_COS)) - ray * MIN_EYE_COS;
    }
    return -ray;
}

// Writes a surface point found by a fragment shader (impostors, volumes); false when it lies
// outside the near/far range, as the CPU G-buffer drops such hits.
fn surface_out(position: vec3<f32>, normal: vec3<f32>, color: vec3<f32>, out: ptr<function, GBufferOut>) -> bool {
    let depth = -position.z;
    if depth < frame.near || depth > frame.far {
        return false;
    }
    let clip = frame.proj * vec4<f32>(position, 1.0);
    (*out).linear_depth = depth;
    (*out).position = vec4<f32>(position, 1.0);
    (*out).normal = vec4<f32>(normal, 0.0);
    (*out).albedo = vec4<f32>(color, 1.0);
    (*out).frag_depth = clamp(clip.z / clip.w, 0.0, 1.0);
    return true;
}
