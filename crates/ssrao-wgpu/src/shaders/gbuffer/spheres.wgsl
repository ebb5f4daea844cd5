// Pass 1 for atoms: one camera-facing quad per sphere whose fragment shader intersects the
// sphere exactly (`ssrao_trace::intersect::sphere`) and writes true depth and normal.

struct SphereInstance {
    @location(0) center: vec3<f32>,
    @location(1) radius: f32,
    @location(2) color: vec3<f32>,
}

struct SphereVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) center: vec3<f32>,
    @location(1) @interpolate(flat) radius: f32,
    @location(2) @interpolate(flat) color: vec3<f32>,
}

const QUAD = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_main(@builtin(vertex_index) corner: u32, s: SphereInstance) -> SphereVarying {
    let center = (frame.view * vec4<f32>(s.center, 1.0)).xyz;
    var out: SphereVarying;
    out.center = center;
    out.radius = s.radius;
    out.color = s.color;
    // The quad lies in the plane through the centre perpendicular to the line of sight, sized to
    // the cross-section of the sphere's silhouette cone there: r d / sqrt(d^2 - r^2).
    var forward = vec3<f32>(0.0, 0.0, -1.0);
    var half_size = s.radius;
    if frame.perspective == 1u {
        let distance = length(center);
        if distance <= s.radius * 1.0001 {
            // The eye is inside the sphere: nothing sensible to draw (a degenerate quad).
            out.clip = vec4<f32>(0.0, 0.0, 0.0, 1.0);
            return out;
        }
        forward = center / distance;
        half_size = s.radius * distance / sqrt(distance * distance - s.radius * s.radius);
    }
    var helper = vec3<f32>(0.0, 1.0, 0.0);
    if abs(forward.y) > 0.9 {
        helper = vec3<f32>(1.0, 0.0, 0.0);
    }
    let right = normalize(cross(forward, helper));
    let up = cross(right, forward);
    // A 1% margin keeps rasterisation from clipping the silhouette's outermost pixels.
    let q = QUAD[corner] * half_size * 1.01;
    out.clip = frame.proj * vec4<f32>(center + right * q.x + up * q.y, 1.0);
    return out;
}

@fragment
fn fs_main(in: SphereVarying) -> GBufferOut {
    let ray = view_ray(in.clip.xy);
    let oc = ray.origin - in.center;
    let b = dot(oc, ray.dir);
    let perp = oc - b * ray.dir;
    let disc = in.radius * in.radius - dot(perp, perp);
    if disc < 0.0 {
        discard;
    }
    let root = sqrt(disc);
    let near = -b - root;
    let far = -b + root;
    let t = select(far, near, near > 0.0);
    if t <= 0.0 {
        discard;
    }
    let p = ray.origin + ray.dir * t;
    var out: GBufferOut;
    if !surface_out(p, (p - in.center) / in.radius, in.color, &out) {
        discard;
    }
    return out;
}
