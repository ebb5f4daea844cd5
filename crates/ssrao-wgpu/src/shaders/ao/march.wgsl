// What both visibility estimators share about the shaded point on the GPU. WGSL twin of
// `ssrao_core::kernel::spec::march`.

// VisibilityMarch (Frame::visibility_march): what both visibility marches need about the shaded
// point.
struct March {
    plane: vec2<f32>,
    plane_step: vec2<f32>,
    view: vec3<f32>,
    radius_sq: f32,
}

// Frame::visibility_march
fn march_of(s: Shaded, world_radius: f32) -> March {
    var m: March;
    m.view = vec3<f32>(0.0, 0.0, 1.0);
    if u.perspective == 1u {
        let l = length(s.position);
        m.view = select(vec3<f32>(0.0, 0.0, 1.0), -s.position / l, l > 0.0);
    }
    let w = f32(u.width);
    let h = f32(u.height);
    m.plane = pixel_center_ndc(vec2<f32>(s.pixel), vec2<f32>(w, h)) * vec2<f32>(u.half_x, u.half_y);
    m.plane_step = vec2<f32>(2.0 * u.half_x / w, -2.0 * u.half_y / h);
    m.radius_sq = world_radius * world_radius;
    return m;
}

// VisibilityMarch::sample_position of the sample `offset` pixels away; w = 0 for background.
fn sample_front(s: Shaded, m: March, offset: vec2<i32>) -> vec4<f32> {
    let depth_q = load_depth(s.pixel + offset);
    if !is_covered(depth_q) {
        return vec4<f32>(0.0);
    }
    var coords = m.plane + vec2<f32>(offset) * m.plane_step;
    if u.perspective == 1u {
        coords = coords * depth_q;
    }
    return vec4<f32>(coords, -depth_q, 1.0);
}
