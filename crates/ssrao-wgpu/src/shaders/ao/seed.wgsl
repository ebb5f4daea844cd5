// The note's estimator (Eq. 1-4) on the GPU. WGSL twin of `ssrao_core::kernel::spec::seed`
// (Frame::seed_rays, Frame::visible_sample, Frame::ray_value).

// Frame::visible_sample: Eq. 3 and 4 for a sample above the horizon; returns (contribution, hit).
fn visible_sample(s: Shaded, q: vec2<i32>, key_q: f32) -> vec2<f32> {
    var dot_value: f32;
    var len: f32;
    var distance_sq: f32;
    if u.space == SPACE_WORLD {
        let to_occluder = position_at(q) - s.position;
        distance_sq = dot(to_occluder, to_occluder);
        if u.term == TERM_DIRECTION {
            dot_value = dot(s.normal, to_occluder);
        } else {
            dot_value = -dot(normal_at(q), to_occluder);
        }
        len = sqrt(distance_sq);
    } else {
        let offset = q - s.pixel;
        let to_occluder = vec3<f32>(f32(offset.x), -f32(offset.y), (key_q - s.key) * s.key_scale);
        let length_sq = dot(to_occluder, to_occluder);
        if u.term == TERM_DIRECTION {
            dot_value = dot(s.screen_normal, to_occluder);
        } else {
            dot_value = -dot(screen_normal_of(s, normal_at(q), position_at(q)), to_occluder);
        }
        len = sqrt(length_sq);
        distance_sq = length_sq / (s.pixels_per_unit * s.pixels_per_unit);
    }
    if len > 0.0 && dot_value > u.min_cos_angle * len {
        return vec2<f32>(dot_value / (len * (s.falloff_b * distance_sq + 1.0)), 1.0);
    }
    return vec2<f32>(0.0, 0.0);
}

// seed_total for the common configuration (world space, direction term): Eq. 3 and 4 for every
// sample without a divergent branch or calls, kept only where the sample rose (the same
// arithmetic as visible_sample). Kept apart from the general loop so that the shader compiler
// does not allocate registers for every option inside it.
fn seed_total_common(s: Shaded, set_index: u32, base: u32, count: u32) -> f32 {
    let planned = f32(max(count, 1u));
    var total = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let dir = directions[set_index * u.directions + d];
        var horizon = 0.0;
        var sum = 0.0;
        var hits = 0.0;
        for (var j = 0u; j < count; j++) {
            let offset = sample_offset(dir, distances[base + 1u + j]);
            if offset.x == 0 && offset.y == 0 {
                continue;
            }
            let q = s.pixel + offset;
            // Offsets grow along the ray, so the first sample outside the image ends it.
            if !in_image(q) {
                break;
            }
            let depth_q = load_depth(q);
            let key_q = horizon_key(depth_q);
            let inv_distance = 1.0 / length(vec2<f32>(offset));
            let coefficient = (key_q - s.key) * inv_distance;
            let rose = coefficient > horizon;
            horizon = max(horizon, coefficient);
            {
                var to_occluder: vec3<f32>;
                if u.stored_positions == 1u {
                    to_occluder = textureLoad(position_tex, q, 0).xyz - s.position;
                } else {
                    to_occluder = unproject(q, depth_q) - s.position;
                }
                let distance_sq = dot(to_occluder, to_occluder);
                let dot_value = dot(s.normal, to_occluder);
                let len = sqrt(distance_sq);
                let counted = rose && len > 0.0 && dot_value > u.min_cos_angle * len;
                sum += select(0.0, dot_value / (len * (s.falloff_b * distance_sq + 1.0)), counted);
                hits += select(0.0, 1.0, counted);
            }
        }
        if u.normalization == NORMALIZATION_HITS {
            total += sum / max(hits, 1.0);
        } else {
            total += sum / planned;
        }
    }
    return total;
}

// Frame::seed_rays + Frame::ray_value: the note's estimator summed over directions.
fn seed_total(s: Shaded, set_index: u32, base: u32, count: u32) -> f32 {
    let planned = f32(max(count, 1u));
    var total = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let dir = directions[set_index * u.directions + d];
        var horizon = 0.0;
        var sum = 0.0;
        var hits = 0.0;
        for (var j = 0u; j < count; j++) {
            let offset = sample_offset(dir, distances[base + 1u + j]);
            if offset.x == 0 && offset.y == 0 {
                continue;
            }
            let q = s.pixel + offset;
            // Offsets grow along the ray, so the first sample outside the image ends it.
            if !in_image(q) {
                break;
            }
            let depth_q = load_depth(q);
            let key_q = horizon_key(depth_q);
            let inv_distance = 1.0 / length(vec2<f32>(offset));
            let coefficient = (key_q - s.key) * inv_distance;
            let rose = coefficient > horizon;
            horizon = max(horizon, coefficient);
            if rose {
                let contribution = visible_sample(s, q, key_q);
                sum += contribution.x;
                hits += contribution.y;
            }
        }
        if u.normalization == NORMALIZATION_HITS {
            total += sum / max(hits, 1.0);
        } else {
            total += sum / planned;
        }
    }
    return total;
}


// Frame::seed_accessibility: Eq. 1, the mean of the rays' values, mapped to accessibility.
fn seed_accessibility(s: Shaded, set_index: u32, base: u32, count: u32) -> f32 {
    if u.space == SPACE_WORLD && u.term == TERM_DIRECTION {
        return map_occlusion(seed_total_common(s, set_index, base, count) / f32(u.directions));
    }
    return map_occlusion(seed_total(s, set_index, base, count) / f32(u.directions));
}
