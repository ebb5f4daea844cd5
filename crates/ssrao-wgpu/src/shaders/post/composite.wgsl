// Pass 4: shading x AO, outlined. WGSL twin of `ssrao_core::shading` (shade_pixel, composite,
// LightProbe::irradiance) and `ssrao_core::outline` (Outline::row_maxima, Outline::weights,
// line_weight). Output is linear RGB; the host encodes it like the CPU path. With outlines on,
// `outline_rows_main` runs first: each pixel's deepest depth along its row within the line's
// width, which `main` takes the column maximum of.

// `CompositeUniforms` (generated from `ssrao_wgpu::uniforms::CompositeUniforms`).
@group(0) @binding(0) var<uniform> u: CompositeUniforms;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;
@group(0) @binding(2) var position_tex: texture_2d<f32>;
@group(0) @binding(3) var normal_tex: texture_2d<f32>;
@group(0) @binding(4) var albedo_tex: texture_2d<f32>;
@group(0) @binding(5) var ao_tex: texture_2d<f32>;
@group(0) @binding(6) var color_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(7) var rows_tex: texture_2d<f32>;                        // unused by outline_rows_main
@group(0) @binding(8) var rows_out: texture_storage_2d<r32float, write>;     // outline_rows_main's

// LightProbe::irradiance (Ramamoorthi & Hanrahan 2001, Eq. 13)
fn irradiance(n: vec3<f32>) -> vec3<f32> {
    let c1 = 0.429043;
    let c2 = 0.511664;
    let c3 = 0.743125;
    let c4 = 0.886227;
    let c5 = 0.247708;
    let l = u.probe;
    let e = c1 * l[8].xyz * (n.x * n.x - n.y * n.y) + c3 * l[6].xyz * n.z * n.z + c4 * l[0].xyz - c5 * l[6].xyz
        + 2.0 * c1 * (l[4].xyz * n.x * n.y + l[7].xyz * n.x * n.z + l[5].xyz * n.y * n.z)
        + 2.0 * c2 * (l[3].xyz * n.x + l[1].xyz * n.y + l[2].xyz * n.z);
    return max(e * u.probe_scale, vec3<f32>(0.0));
}

fn position_at(p: vec2<i32>, depth: f32) -> vec3<f32> {
    if u.stored_positions == 1u {
        return textureLoad(position_tex, p, 0).xyz;
    }
    let ndc = pixel_center_ndc(vec2<f32>(p), vec2<f32>(f32(u.width), f32(u.height)));
    return unproject_ndc(ndc, depth, vec2<f32>(u.half_x, u.half_y), u.perspective == 1u);
}

// shading::shade_pixel
fn shade(albedo: vec3<f32>, position: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {
    switch u.mode {
        case SHADING_AO_ONLY: {
            return vec3<f32>(1.0);
        }
        case SHADING_FLAT: {
            return albedo;
        }
        case SHADING_LAMBERT: {
            var to_eye = vec3<f32>(0.0, 0.0, 1.0);
            if u.perspective == 1u {
                let l = length(position);
                to_eye = select(vec3<f32>(0.0), -position / l, l > 0.0);
            }
            return albedo * (LAMBERT_AMBIENT + LAMBERT_DIFFUSE * max(dot(normal, to_eye), 0.0));
        }
        default: {
            return albedo * irradiance(normal);
        }
    }
}

// outline::line_weight
fn line_weight(step: f32, jump: f32) -> f32 {
    if jump <= 0.0 {
        return select(0.0, 1.0, step > 0.0);
    }
    return clamp(2.0 * step / jump - 1.0, 0.0, 1.0);
}

// Outline::row_maxima: the deepest depth along the row within the line's width, in the image
// (the background: OUTLINE_BACKGROUND_DEPTH).
@compute @workgroup_size(8, 8)
fn outline_rows_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.width || id.y >= u.height {
        return;
    }
    let reach = i32(u.outline_width);
    let y = i32(id.y);
    var deepest = 0.0;
    for (var x = max(i32(id.x) - reach, 0); x <= min(i32(id.x) + reach, i32(u.width) - 1); x++) {
        let d = textureLoad(depth_tex, vec2<i32>(x, y), 0).x;
        deepest = max(deepest, select(OUTLINE_BACKGROUND_DEPTH, min(d, OUTLINE_BACKGROUND_DEPTH), is_covered(d)));
    }
    textureStore(rows_out, vec2<i32>(id.xy), vec4<f32>(deepest, 0.0, 0.0, 0.0));
}

// Outline::weights: the column maximum of the rows' maxima, the step to it weighted.
fn outline_weight(p: vec2<i32>, here: f32) -> f32 {
    if u.outline_width == 0u {
        return 0.0;
    }
    let reach = i32(u.outline_width);
    var deepest = 0.0;
    for (var y = max(p.y - reach, 0); y <= min(p.y + reach, i32(u.height) - 1); y++) {
        deepest = max(deepest, textureLoad(rows_tex, vec2<i32>(p.x, y), 0).x);
    }
    return line_weight(deepest - here, u.outline_jump);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.width || id.y >= u.height {
        return;
    }
    let p = vec2<i32>(id.xy);
    let depth = textureLoad(depth_tex, p, 0).x;
    var color = u.background.xyz;
    if is_covered(depth) {
        var albedo = vec3<f32>(1.0);
        if u.albedo_on == 1u {
            albedo = textureLoad(albedo_tex, p, 0).xyz;
        }
        let normal = textureLoad(normal_tex, p, 0).xyz;
        let ink = 1.0 - outline_weight(p, depth);
        color = shade(albedo, position_at(p, depth), normal) * textureLoad(ao_tex, p, 0).x * ink;
    }
    textureStore(color_out, p, vec4<f32>(color, 1.0));
}
