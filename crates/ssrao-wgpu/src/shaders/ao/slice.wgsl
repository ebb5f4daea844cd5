// The slice integrals of both visibility estimators on the GPU. WGSL twin of
// `ssrao_core::kernel::spec::slice` (the half-slice's sectors and their closed-form measure).
// BITMASK_SECTORS is generated from the core's.

// sectors_below
fn sectors_below(count: u32) -> u32 {
    return select((1u << min(count, 31u)) - 1u, 0xffffffffu, count >= 32u);
}

// HalfSlice: one half-slice of the visibility estimators.
struct HalfSlice {
    normal_on_view: f32,
    normal_on_ortho: f32,
    gamma: f32,
    limit_cos: f32,
    sector_scale: f32,   // 0 = a vanishing side (the CPU's infinity)
    open: f32,
    valid: bool,
}

// HalfSlice::new
fn half_slice_of(screen_dir: vec2<f32>, view: vec3<f32>, normal: vec3<f32>) -> HalfSlice {
    var slice: HalfSlice;
    let dir = vec2<f32>(screen_dir.x, -screen_dir.y);
    let normal_on_view = dot(normal, view);
    let dir_on_view = dir.x * view.x + dir.y * view.y;
    let ortho_sq = dot(dir, dir) - dir_on_view * dir_on_view;
    var normal_on_ortho = 0.0;
    if ortho_sq > 0.0 {
        normal_on_ortho = (normal.x * dir.x + normal.y * dir.y - normal_on_view * dir_on_view) / sqrt(ortho_sq);
    }
    let projected_length = sqrt(normal_on_view * normal_on_view + normal_on_ortho * normal_on_ortho);
    slice.valid = projected_length > 1e-6;
    if !slice.valid {
        return slice;
    }
    let cos_gamma = clamp(normal_on_view / projected_length, -1.0, 1.0);
    slice.normal_on_view = normal_on_view;
    slice.normal_on_ortho = normal_on_ortho;
    slice.gamma = acos(cos_gamma) * select(1.0, -1.0, normal_on_ortho < 0.0);
    slice.limit_cos = clamp(-normal_on_ortho / projected_length, -1.0, 1.0);
    let span = 1.0 - slice.limit_cos;
    slice.sector_scale = select(0.0, f32(BITMASK_SECTORS) / span, span > 1e-6);
    slice.open = 0.25 * (2.0 * normal_on_view + (2.0 * slice.gamma + PI) * normal_on_ortho);
    return slice;
}

// HalfSlice::sector
fn slice_sector(slice: HalfSlice, cos_theta: f32) -> u32 {
    return u32(clamp((1.0 - cos_theta) * slice.sector_scale + 0.5, 0.0, f32(BITMASK_SECTORS) + 0.5));
}

// HalfSlice::antiderivative
fn slice_antiderivative(slice: HalfSlice, cos_theta: f32, sin_theta: f32, theta: f32) -> f32 {
    let weighted = (2.0 * cos_theta * cos_theta - 1.0) * slice.normal_on_view
        + (2.0 * cos_theta * sin_theta) * slice.normal_on_ortho;
    return 0.25 * (2.0 * theta * slice.normal_on_ortho - weighted);
}

// HalfSlice::antiderivative_at
fn slice_antiderivative_at(slice: HalfSlice, i: u32) -> f32 {
    if i >= BITMASK_SECTORS {
        let sin_limit = sqrt(max(1.0 - slice.limit_cos * slice.limit_cos, 0.0));
        return slice_antiderivative(slice, slice.limit_cos, sin_limit, slice.gamma + FRAC_PI_2);
    }
    let cos_theta = clamp(1.0 - f32(i) / slice.sector_scale, -1.0, 1.0);
    let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
    return slice_antiderivative(slice, cos_theta, sin_theta, acos(cos_theta));
}

// HalfSlice::occluded
fn slice_occluded(slice: HalfSlice, mask_in: u32) -> f32 {
    var mask = mask_in;
    var total = 0.0;
    while mask != 0u {
        let run_start = countTrailingZeros(mask);
        let run_end = run_start + countTrailingZeros(~(mask >> run_start));
        total += slice_antiderivative_at(slice, run_end) - slice_antiderivative_at(slice, run_start);
        mask &= ~sectors_below(run_end);
    }
    return clamp(total, 0.0, max(slice.open, 0.0));
}

