// The viewer's display pass: the buffer chosen in the panel, drawn into the 3D view (the window
// right of the panel). Encodes exactly as the PNG writer does (shaded colour sRGB-encoded; AO,
// depth and normals as stored values), so a window screenshot and `ssrao render` agree (on the
// covered pixels; the AO view's background is grey).

// `BlitUniforms` and the SHOWN_* codes are generated from `view::blit` (ssrao_wgpu's layout).
@group(0) @binding(0) var<uniform> u: BlitUniforms;
@group(0) @binding(1) var color_tex: texture_2d<f32>;
@group(0) @binding(2) var ao_tex: texture_2d<f32>;
@group(0) @binding(3) var depth_tex: texture_2d<f32>;
@group(0) @binding(4) var normal_tex: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

fn linear_to_srgb(c: f32) -> f32 {
    let x = clamp(c, 0.0, 1.0);
    if x <= 0.0031308 {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// The shown buffer at target texel `p`, display-encoded.
fn shown(p: vec2<i32>) -> vec4<f32> {
    let depth = textureLoad(depth_tex, p, 0).x;
    switch u.mode {
        case SHOWN_AO: {
            // The background mid-grey: AO is 1 (white) in the open, which a white background
            // would hide the object's silhouette in.
            if depth <= 0.0 {
                return vec4<f32>(AO_VIEW_BACKGROUND, AO_VIEW_BACKGROUND, AO_VIEW_BACKGROUND, 1.0);
            }
            let a = textureLoad(ao_tex, p, 0).x;
            return vec4<f32>(a, a, a, 1.0);
        }
        case SHOWN_DEPTH: {
            if depth <= 0.0 {
                return vec4<f32>(0.0, 0.0, 0.0, 1.0);
            }
            let g = 1.0 - 0.9 * (depth - u.depth_min) / max(u.depth_max - u.depth_min, 1e-12);
            return vec4<f32>(g, g, g, 1.0);
        }
        case SHOWN_NORMAL: {
            if depth <= 0.0 {
                return vec4<f32>(0.0, 0.0, 0.0, 1.0);
            }
            let n = textureLoad(normal_tex, p, 0).xyz * 0.5 + 0.5;
            return vec4<f32>(n, 1.0);
        }
        default: {
            let c = textureLoad(color_tex, p, 0).xyz;
            return vec4<f32>(linear_to_srgb(c.x), linear_to_srgb(c.y), linear_to_srgb(c.z), 1.0);
        }
    }
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    // The window pixel's centre in frame pixels, texel centres at integers: at full size an
    // integer, so the frame's own pixel, exactly (weights 0); smaller frames are scaled up
    // bilinearly between the displayed values.
    let scale = vec2<f32>(u.frame_per_view_x, u.frame_per_view_y);
    let at = (frag.xy - vec2<f32>(f32(u.view_left), 0.0)) * scale - 0.5 + f32(u.guard);
    let base = floor(at);
    let w = at - base;
    let last = vec2<i32>(textureDimensions(depth_tex)) - 1;
    let p0 = clamp(vec2<i32>(base), vec2<i32>(0), last);
    let p1 = clamp(vec2<i32>(base) + 1, vec2<i32>(0), last);
    if w.x == 0.0 && w.y == 0.0 {
        return shown(p0);
    }
    let top = mix(shown(p0), shown(vec2<i32>(p1.x, p0.y)), w.x);
    let bottom = mix(shown(vec2<i32>(p0.x, p1.y)), shown(p1), w.x);
    return mix(top, bottom, w.y);
}
