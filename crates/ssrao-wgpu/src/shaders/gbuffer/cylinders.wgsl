// Pass 1 for bonds: a box around each cylinder whose fragment shader intersects the open
// cylinder exactly (`ssrao_trace::intersect::cylinder`).

struct CylinderInstance {
    @location(0) a: vec3<f32>,
    @location(1) radius: f32,
    @location(2) b: vec3<f32>,
    @location(3) color: vec3<f32>,
}

struct CylinderVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) a: vec3<f32>,
    @location(1) @interpolate(flat) b: vec3<f32>,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) color: vec3<f32>,
}

// The 36 corners (12 triangles) of a unit cube, as bits: x = bit 0, y = bit 1, z = bit 2.
const CUBE = array<u32, 36>(
    0u, 1u, 3u, 0u, 3u, 2u, 4u, 6u, 7u, 4u, 7u, 5u,
    0u, 4u, 5u, 0u, 5u, 1u, 2u, 3u, 7u, 2u, 7u, 6u,
    0u, 2u, 6u, 0u, 6u, 4u, 1u, 5u, 7u, 1u, 7u, 3u,
);

@vertex
fn vs_main(@builtin(vertex_index) corner: u32, c: CylinderInstance) -> CylinderVarying {
    let a = (frame.view * vec4<f32>(c.a, 1.0)).xyz;
    let b = (frame.view * vec4<f32>(c.b, 1.0)).xyz;
    var out: CylinderVarying;
    out.a = a;
    out.b = b;
    out.radius = c.radius;
    out.color = c.color;
    let axis = b - a;
    let axis_length = length(axis);
    if axis_length <= 0.0 {
        out.clip = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        return out;
    }
    let unit = axis / axis_length;
    var helper = vec3<f32>(0.0, 1.0, 0.0);
    if abs(unit.y) > 0.9 {
        helper = vec3<f32>(1.0, 0.0, 0.0);
    }
    let e1 = normalize(cross(unit, helper)) * c.radius * 1.01;
    let e2 = normalize(cross(unit, e1)) * c.radius * 1.01;
    let bits = CUBE[corner];
    let sx = f32(bits & 1u) * 2.0 - 1.0;
    let sy = f32((bits >> 1u) & 1u) * 2.0 - 1.0;
    let along = select(a, b, (bits & 4u) != 0u);
    out.clip = frame.proj * vec4<f32>(along + e1 * sx + e2 * sy, 1.0);
    return out;
}

@fragment
fn fs_main(in: CylinderVarying) -> GBufferOut {
    let ray = view_ray(in.clip.xy);
    let axis = in.b - in.a;
    let axis_length = length(axis);
    let u = axis / axis_length;
    let w = ray.origin - in.a;
    let d_perp = ray.dir - u * dot(ray.dir, u);
    let w_perp = w - u * dot(w, u);
    let qa = dot(d_perp, d_perp);
    if qa <= 1e-12 {
        discard;
    }
    let qb = dot(w_perp, d_perp);
    let disc = qb * qb - qa * (dot(w_perp, w_perp) - in.radius * in.radius);
    if disc < 0.0 {
        discard;
    }
    let root = sqrt(disc);
    let roots = array<f32, 2>((-qb - root) / qa, (-qb + root) / qa);
    for (var i = 0; i < 2; i++) {
        let t = roots[i];
        if t <= 0.0 {
            continue;
        }
        let along = dot(w + ray.dir * t, u);
        if along >= 0.0 && along <= axis_length {
            let p = ray.origin + ray.dir * t;
            var out: GBufferOut;
            if !surface_out(p, (p - (in.a + u * along)) / in.radius, in.color, &out) {
                discard;
            }
            return out;
        }
    }
    discard;
}
