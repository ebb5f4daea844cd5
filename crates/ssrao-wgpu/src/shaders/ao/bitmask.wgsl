// The visibility bitmask on the GPU. WGSL twin of `ssrao_core::kernel::spec::bitmask`
// (segment_sectors, Frame::sector_mask, Frame::bitmask_visibility). RUN_LINK is generated from
// the core's.

// segment_sectors
fn segment_sectors(s: Shaded, m: March, slice: HalfSlice, front: vec3<f32>, thickness: f32) -> u32 {
    let to_sample = front - s.position;
    let front_above = dot(to_sample, s.normal);
    let epsilon_sq = TANGENT_EPSILON * TANGENT_EPSILON;
    if front_above <= 0.0 || front_above * front_above <= epsilon_sq * dot(to_sample, to_sample) {
        return 0u;
    }
    var line = vec3<f32>(0.0, 0.0, -1.0);
    if u.perspective == 1u {
        line = front * (1.0 / length(front));
    }
    let along = dot(line, to_sample);
    let discriminant = along * along - (dot(to_sample, to_sample) - m.radius_sq);
    if discriminant < 0.0 {
        return 0u;
    }
    let root = sqrt(discriminant);
    let near = max(-along - root, 0.0);
    let far = min(-along + root, thickness);
    if near >= far {
        return 0u;
    }
    let first = to_sample + line * near;
    let last = to_sample + line * far;
    let first_sq = dot(first, first);
    let last_sq = dot(last, last);
    // A front surface inside the ball is the segment's first point, already tested above.
    if near > 0.0 {
        let above = dot(first, s.normal);
        if above <= 0.0 || above * above <= TANGENT_EPSILON * TANGENT_EPSILON * first_sq {
            return 0u;
        }
    }
    if last_sq <= 0.0 {
        return 0u;
    }
    let first_cos = dot(first, m.view) / sqrt(first_sq);
    let last_cos = dot(last, m.view) / sqrt(last_sq);
    let nearest = slice_sector(slice, max(first_cos, last_cos));
    let farthest = slice_sector(slice, min(first_cos, last_cos));
    return sectors_below(farthest) & ~sectors_below(nearest);
}

// The second visit of Frame::sector_mask's `emit`: the samples of taps start..end of one
// occluder (from its first sample above the tangent plane to its last), each hiding `thickness`
// of its line of sight.
fn run_sectors(
    s: Shaded,
    m: March,
    slice: HalfSlice,
    screen_dir: vec2<f32>,
    base: u32,
    start: u32,
    end: u32,
    thickness: f32,
) -> u32 {
    var mask = 0u;
    for (var j = start; j < end; j++) {
        let offset = sample_offset(screen_dir, distances[base + 1u + j]);
        if offset.x == 0 && offset.y == 0 {
            continue;
        }
        let front = sample_front(s, m, offset);
        if front.w > 0.0 {
            mask |= segment_sectors(s, m, slice, front.xyz, thickness);
        }
    }
    return mask;
}

// Frame::bitmask_visibility with Frame::sector_mask.
fn bitmask_visibility(s: Shaded, set_index: u32, base: u32, count: u32, world_radius: f32) -> f32 {
    let m = march_of(s, world_radius);
    var visibility = 0.0;
    var open = 0.0;
    for (var d = 0u; d < u.directions; d++) {
        let screen_dir = directions[set_index * u.directions + d];
        let slice = half_slice_of(screen_dir, m.view, s.normal);
        if !slice.valid {
            continue;
        }
        var mask = 0u;
        if slice.sector_scale > 0.0 {
            // The open occluder (Run): the offset of its latest sample, the spacing
            // at its first sample, and its first and latest samples above the tangent plane
            // (Above: offsets and tap indices; has_above: any yet).
            var run_open = false;
            var run_last = vec3<f32>(0.0);
            var run_spacing = 0.0;
            var has_above = false;
            var above_first = vec3<f32>(0.0);
            var above_last = vec3<f32>(0.0);
            var above_first_j = 0u;
            var above_last_j = 0u;
            var previous = vec2<i32>(0, 0);
            for (var j = 0u; j < count; j++) {
                let offset = sample_offset(screen_dir, distances[base + 1u + j]);
                if offset.x == 0 && offset.y == 0 {
                    continue;
                }
                if !in_image(s.pixel + offset) {
                    break;
                }
                let step = length(vec2<f32>(offset - previous));
                previous = offset;
                let front = sample_front(s, m, offset);
                if front.w == 0.0 {
                    if run_open && has_above {
                        let thickness = u.depth_ratio * max(length(above_last - above_first), run_spacing);
                        mask |= run_sectors(s, m, slice, screen_dir, base, above_first_j, above_last_j + 1u, thickness);
                    }
                    run_open = false;
                    continue;
                }
                let to_sample = front.xyz - s.position;
                let units_per_pixel = 1.0 / u.pixel_scale;
                var spacing = step * units_per_pixel;
                if u.perspective == 1u {
                    spacing = step * (-front.z) * units_per_pixel;
                }
                let link = RUN_LINK * spacing;
                let gap = to_sample - run_last;
                if run_open && dot(gap, gap) <= link * link {
                    run_last = to_sample;
                } else {
                    if run_open && has_above {
                        let thickness = u.depth_ratio * max(length(above_last - above_first), run_spacing);
                        mask |= run_sectors(s, m, slice, screen_dir, base, above_first_j, above_last_j + 1u, thickness);
                    }
                    run_open = true;
                    run_last = to_sample;
                    run_spacing = spacing;
                    has_above = false;
                }
                let rise = dot(to_sample, s.normal);
                if rise > 0.0 && rise * rise > TANGENT_EPSILON * TANGENT_EPSILON * dot(to_sample, to_sample) {
                    if !has_above {
                        above_first = to_sample;
                        above_first_j = j;
                    }
                    above_last = to_sample;
                    above_last_j = j;
                    has_above = true;
                }
            }
            if run_open && has_above {
                let thickness = u.depth_ratio * max(length(above_last - above_first), run_spacing);
                mask |= run_sectors(s, m, slice, screen_dir, base, above_first_j, above_last_j + 1u, thickness);
            }
        }
        visibility += slice.open - slice_occluded(slice, mask);
        open += slice.open;
    }
    if open > 0.0 {
        return clamp(visibility / open, 0.0, 1.0);
    }
    return 1.0;
}
