// The horizon integral on the GPU. WGSL twin of `ssrao_core::kernel::spec::horizon`.

// Frame::horizon_integral (with Frame::scalar_horizon and half_slice): cosine-weighted
// visibility, hard cutoff at the world radius, normalised by the open-hemisphere sum. Samples'
// positions are reconstructed from their depth (VisibilityMarch::sample_position), horizons kept
// as the key c|c| (VisibilityMarch::key).
fn horizon_visibility(s: Shaded, set_index: u32, base: u32, count: u32, world_radius: f32) -> f32 {
    let m = march_of(s, world_radius);
    let view = m.view;
    let radius_sq = m.radius_sq;
    let thickness_sq = (u.thickness * world_radius) * (u.thickness * world_radius);
    let line_scale = 1.0 / max(-s.position.z, 1.17549435e-38);
    var visibility = 0.0;
    var open = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let screen_dir = directions[set_index * u.directions + d];
        var horizon_key = -1.0;
        for (var j = 0u; j < count; j++) {
            let offset = sample_offset(screen_dir, distances[base + 1u + j]);
            if offset.x == 0 && offset.y == 0 {
                continue;
            }
            if !in_image(s.pixel + offset) {
                break;
            }
            let sample = sample_front(s, m, offset);
            if sample.w == 0.0 {
                continue;
            }
            let front = sample.xyz;
            var to_sample = front - s.position;
            var distance_sq = dot(to_sample, to_sample);
            // VisibilityMarch::occluder: beyond the radius, the first point of the line of sight
            // behind the front surface (within the thickness) inside it, as |l|^2 times its
            // offset (squared length |l|^4 R^2).
            if distance_sq > radius_sq {
                if thickness_sq <= 0.0 {
                    continue;
                }
                var line = vec3<f32>(0.0, 0.0, -1.0);
                if u.perspective == 1u {
                    line = front * line_scale;
                }
                let line_sq = dot(line, line);
                let along = dot(line, to_sample);
                let discriminant = along * along - line_sq * (distance_sq - radius_sq);
                let entry = -along - sqrt(max(discriminant, 0.0));
                if !(along < 0.0 && discriminant >= 0.0 && entry * entry <= thickness_sq * line_sq) {
                    continue;
                }
                to_sample = to_sample * line_sq + line * entry;
                distance_sq = (line_sq * line_sq) * radius_sq;
            }
            if distance_sq <= 0.0 {
                continue;
            }
            let above = dot(to_sample, s.normal);
            if above <= 0.0 || above * above <= TANGENT_EPSILON * TANGENT_EPSILON * distance_sq {
                continue;
            }
            let toward_view = dot(to_sample, view);
            horizon_key = max(horizon_key, toward_view * abs(toward_view) / distance_sq);
        }
        let cos_theta = clamp(select(sqrt(horizon_key), -sqrt(-horizon_key), horizon_key < 0.0), -1.0, 1.0);
        // half_slice: |n_p| cos(gamma) = n . view, |n_p| sin(gamma) = n . u.
        let slice = half_slice_of(screen_dir, view, s.normal);
        if !slice.valid {
            continue;
        }
        let normal_on_view = slice.normal_on_view;
        let normal_on_ortho = slice.normal_on_ortho;
        let gamma = slice.gamma;
        let theta = acos(cos_theta);
        let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
        let clamped = theta - gamma >= FRAC_PI_2;
        let h_end = select(theta, gamma + FRAC_PI_2, clamped);
        let weighted_cos = select(
            (2.0 * cos_theta * cos_theta - 1.0) * normal_on_view + (2.0 * cos_theta * sin_theta) * normal_on_ortho,
            -normal_on_view,
            clamped,
        );
        visibility += 0.25 * (normal_on_view - weighted_cos + 2.0 * h_end * normal_on_ortho);
        open += slice.open;
    }
    if open > 0.0 {
        return clamp(visibility / open, 0.0, 1.0);
    }
    return 1.0;
}
