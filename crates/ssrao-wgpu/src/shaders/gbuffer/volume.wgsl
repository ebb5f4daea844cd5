// Pass 1 for volumes: ray marching to the isosurface in a 3D texture, on the back faces of the
// volume's box. Twin of `ssrao_trace::intersect::isosurface` (march at half the smallest voxel
// spacing, 12 bisection steps, normal = -gradient by Sobel-weighted central differences, or the
// box face's where the volume is cut open there), with trilinear interpolation done by hand
// (`Volume::sample`) so both sides read the same values.

// `VolumeUniforms` (generated from `ssrao_wgpu::uniforms::VolumeUniforms`).
@group(1) @binding(0) var<uniform> volume: VolumeUniforms;
@group(1) @binding(1) var voxels: texture_3d<f32>;

fn voxel(i: u32, j: u32, k: u32) -> f32 {
    return textureLoad(voxels, vec3<u32>(i, j, k), 0).x;
}

fn bounds_max() -> vec3<f32> {
    return volume.origin + vec3<f32>(volume.dims - vec3<u32>(1u)) * volume.spacing;
}

// Volume::sample
fn sample_volume(p: vec3<f32>) -> f32 {
    let top = vec3<f32>(volume.dims - vec3<u32>(1u));
    let g = min(max((p - volume.origin) / volume.spacing, vec3<f32>(0.0)), top);
    let base = min(floor(g), max(top - 1.0, vec3<f32>(0.0)));
    let f = g - base;
    let i = u32(base.x);
    let j = u32(base.y);
    let k = u32(base.z);
    let last = volume.dims - vec3<u32>(1u);
    let i1 = min(i + 1u, last.x);
    let j1 = min(j + 1u, last.y);
    let k1 = min(k + 1u, last.z);
    let c00 = mix(voxel(i, j, k), voxel(i1, j, k), f.x);
    let c10 = mix(voxel(i, j1, k), voxel(i1, j1, k), f.x);
    let c01 = mix(voxel(i, j, k1), voxel(i1, j, k1), f.x);
    let c11 = mix(voxel(i, j1, k1), voxel(i1, j1, k1), f.x);
    return mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
}

// Volume::gradient: Sobel-weighted central differences from 27 trilinear samples.
fn gradient(p: vec3<f32>) -> vec3<f32> {
    let h = volume.spacing;
    var samples: array<f32, 27>; // [k][j][i] flattened: the field at p + (i - 1, j - 1, k - 1) voxels
    for (var k = 0; k < 3; k++) {
        for (var j = 0; j < 3; j++) {
            for (var i = 0; i < 3; i++) {
                let offset = vec3<f32>(f32(i) - 1.0, f32(j) - 1.0, f32(k) - 1.0);
                samples[(k * 3 + j) * 3 + i] = sample_volume(p + offset * h);
            }
        }
    }
    let weights = array<f32, 3>(0.25, 0.5, 0.25);
    var g = vec3<f32>(0.0);
    for (var a = 0; a < 3; a++) {
        for (var b = 0; b < 3; b++) {
            let w = weights[a] * weights[b];
            g.x += w * (samples[(a * 3 + b) * 3 + 2] - samples[(a * 3 + b) * 3]);
            g.y += w * (samples[(a * 3 + 2) * 3 + b] - samples[a * 9 + b]);
            g.z += w * (samples[(2 * 3 + a) * 3 + b] - samples[a * 3 + b]);
        }
    }
    return g / (2.0 * h);
}

struct BoxVarying {
    @builtin(position) clip: vec4<f32>,
}

const CUBE = array<u32, 36>(
    0u, 1u, 3u, 0u, 3u, 2u, 4u, 6u, 7u, 4u, 7u, 5u,
    0u, 4u, 5u, 0u, 5u, 1u, 2u, 3u, 7u, 2u, 7u, 6u,
    0u, 2u, 6u, 0u, 6u, 4u, 1u, 5u, 7u, 1u, 7u, 3u,
);

@vertex
fn vs_main(@builtin(vertex_index) corner: u32) -> BoxVarying {
    let bits = CUBE[corner];
    let hi = bounds_max();
    let p = vec3<f32>(
        select(volume.origin.x, hi.x, (bits & 1u) != 0u),
        select(volume.origin.y, hi.y, (bits & 2u) != 0u),
        select(volume.origin.z, hi.z, (bits & 4u) != 0u),
    );
    var out: BoxVarying;
    out.clip = frame.proj * frame.view * vec4<f32>(p, 1.0);
    return out;
}

fn inside(origin: vec3<f32>, dir: vec3<f32>, t: f32) -> bool {
    return sample_volume(origin + dir * t) >= volume.iso;
}

@fragment
fn fs_main(in: BoxVarying) -> GBufferOut {
    let eye_ray = view_ray(in.clip.xy);
    // The CPU G-buffer traces in world space; so does this.
    let origin = (frame.view_inverse * vec4<f32>(eye_ray.origin, 1.0)).xyz;
    let dir = normalize((frame.view_inverse * vec4<f32>(eye_ray.dir, 0.0)).xyz);
    let inv = 1.0 / dir;
    let t0 = (volume.origin - origin) * inv;
    let t1 = (bounds_max() - origin) * inv;
    let t_small = min(t0, t1);
    let t_big = max(t0, t1);
    let box_enter = max(max(t_small.x, t_small.y), t_small.z);
    let enter = max(box_enter, 0.0);
    let exit = min(min(t_big.x, t_big.y), t_big.z);
    if enter > exit {
        discard;
    }
    let step = 0.5 * min(min(volume.spacing.x, volume.spacing.y), volume.spacing.z);
    var hit_t = -1.0;
    var previous_t = enter;
    var previous_inside = inside(origin, dir, enter);
    var cut = false;
    if previous_inside && box_enter > 0.0 {
        hit_t = enter;
        cut = true;
    } else {
        var t = enter;
        loop {
            if t >= exit {
                break;
            }
            t = min(t + step, exit);
            let now_inside = inside(origin, dir, t);
            if now_inside && !previous_inside {
                var a = previous_t;
                var b = t;
                for (var i = 0; i < 12; i++) {
                    let m = 0.5 * (a + b);
                    if inside(origin, dir, m) {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                hit_t = b;
                break;
            }
            previous_inside = now_inside;
            previous_t = t;
        }
    }
    if hit_t <= 0.0 {
        discard;
    }
    let p = origin + dir * hit_t;
    // ssrao_trace::intersect::unit_gradient: scaled by its largest component before its length
    // is taken, which would overflow for values above about 1e19.
    let g = -gradient(p);
    let largest = max(max(abs(g.x), abs(g.y)), abs(g.z));
    var world_normal = -dir;
    if cut {
        // Cut open at the box's face: that face's normal (ssrao_trace::intersect::isosurface).
        world_normal = vec3<f32>(0.0);
        if t_small.x >= t_small.y && t_small.x >= t_small.z {
            world_normal.x = -sign(dir.x);
        } else if t_small.y >= t_small.z {
            world_normal.y = -sign(dir.y);
        } else {
            world_normal.z = -sign(dir.z);
        }
    } else if largest > 0.0 {
        let scaled = g / largest;
        world_normal = bend_to_eye(scaled / length(scaled), dir);
    }
    let view_position = eye_ray.origin + eye_ray.dir * hit_t;
    let view_normal = normalize((frame.view * vec4<f32>(world_normal, 0.0)).xyz);
    var out: GBufferOut;
    if !surface_out(view_position, view_normal, volume.color, &out) {
        discard;
    }
    return out;
}
