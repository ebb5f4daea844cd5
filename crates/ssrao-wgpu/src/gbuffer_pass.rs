//! Pass 1: the G-buffer by rasterisation (meshes, boxes), impostors (spheres, cylinders) and
//! ray marching (volumes), into multiple render targets.

use crate::ao_pass::{shader, uniform_entry};
use crate::readback::read_texture;
use crate::uniforms::{FrameUniforms, VolumeUniforms};
use crate::GpuError;
use glam::Vec3;
use half::f16;
use ssrao_core::{Camera, GBuffer};
use ssrao_scene::Scene;
use wgpu::util::DeviceExt;

/// Linear view depth (distance along -Z), 0 = background.
pub const LINEAR_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// View-space position (xyz).
pub const POSITION_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// View-space unit normal (xyz). Half floats keep the four targets at 36 bytes per pixel; their
/// 2^-11 relative precision moves AO by less than 1e-3.
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Albedo (linear RGB, 8 bits).
pub const ALBEDO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The hardware depth buffer (standard Z: near 0, far 1).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

fn target(device: &wgpu::Device, label: &str, width: u32, height: u32, format: wgpu::TextureFormat) -> wgpu::Texture {
    crate::ao_pass::texture_2d(
        device,
        label,
        (width, height),
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
    )
}

/// The render targets of pass 1, with a view of each.
pub struct GBufferTargets {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear view depth (`R32Float`, 0 = background).
    pub linear_depth: wgpu::Texture,
    /// View-space positions (`Rgba32Float`).
    pub position: wgpu::Texture,
    /// [`NORMAL_FORMAT`].
    pub normal: wgpu::Texture,
    /// [`ALBEDO_FORMAT`].
    pub albedo: wgpu::Texture,
    /// The hardware depth buffer of the raster.
    pub depth: wgpu::Texture,
    /// Views of the five textures, in the same order.
    pub views: [wgpu::TextureView; 5],
}

impl GBufferTargets {
    /// Allocates the targets.
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> GBufferTargets {
        let linear_depth = target(device, "ssrao linear depth", width, height, LINEAR_DEPTH_FORMAT);
        let position = target(device, "ssrao position", width, height, POSITION_FORMAT);
        let normal = target(device, "ssrao normal", width, height, NORMAL_FORMAT);
        let albedo = target(device, "ssrao albedo", width, height, ALBEDO_FORMAT);
        let depth = target(device, "ssrao depth", width, height, DEPTH_FORMAT);
        let views = [&linear_depth, &position, &normal, &albedo, &depth].map(|t| t.create_view(&Default::default()));
        GBufferTargets {
            width,
            height,
            linear_depth,
            position,
            normal,
            albedo,
            depth,
            views,
        }
    }

    /// Fills the targets from a CPU G-buffer (ray-cast or another renderer's output), so the
    /// GPU passes can run on exactly the data the CPU kernel sees. Normals are rounded to half
    /// floats and albedo to 8 bits, as pass 1 would store them.
    pub fn upload(&self, queue: &wgpu::Queue, gbuffer: &GBuffer, camera: &Camera) {
        let n = gbuffer.len();
        let depth: Vec<f32> = gbuffer
            .depth
            .iter()
            .map(|&d| if d.is_finite() { d } else { 0.0 })
            .collect();
        let mut position = vec![0.0f32; n * 4];
        let mut normal = vec![f16::ZERO; n * 4];
        let mut albedo = vec![0u8; n * 4];
        for i in 0..n {
            if !gbuffer.is_covered(i) {
                continue;
            }
            let (x, y) = ((i % gbuffer.width as usize) as u32, (i / gbuffer.width as usize) as u32);
            let p = gbuffer.position_at(camera, x, y);
            position[i * 4..i * 4 + 4].copy_from_slice(&[p.x, p.y, p.z, 1.0]);
            let nv = gbuffer.normal[i];
            for (c, v) in [nv.x, nv.y, nv.z, 0.0].into_iter().enumerate() {
                normal[i * 4 + c] = f16::from_f32(v);
            }
            let a = gbuffer.albedo[i];
            for c in 0..3 {
                albedo[i * 4 + c] = (a[c].clamp(0.0, 1.0) * 255.0).round() as u8;
            }
            albedo[i * 4 + 3] = 255;
        }
        let write = |texture: &wgpu::Texture, bytes: &[u8], bytes_per_pixel: u32| {
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.width * bytes_per_pixel),
                    rows_per_image: Some(self.height),
                },
                wgpu::Extent3d {
                    width: self.width,
                    height: self.height,
                    depth_or_array_layers: 1,
                },
            );
        };
        write(&self.linear_depth, bytemuck::cast_slice(&depth), 4);
        write(&self.position, bytemuck::cast_slice(&position), 16);
        write(&self.normal, bytemuck::cast_slice(&normal), 8);
        write(&self.albedo, &albedo, 4);
    }

    /// Reads the targets back into a CPU G-buffer (background: infinite depth, zero normal,
    /// white albedo, as [`GBuffer::new`]).
    pub fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<GBuffer, GpuError> {
        let depth: Vec<f32> = bytemuck::pod_collect_to_vec(&read_texture(device, queue, &self.linear_depth, 4)?);
        let position: Vec<f32> = bytemuck::pod_collect_to_vec(&read_texture(device, queue, &self.position, 16)?);
        let normal: Vec<f16> = bytemuck::pod_collect_to_vec(&read_texture(device, queue, &self.normal, 8)?);
        let albedo = read_texture(device, queue, &self.albedo, 4)?;
        let mut gb = GBuffer::new(self.width, self.height);
        let positions = gb.position.as_mut().expect("new G-buffers store positions");
        for i in 0..depth.len() {
            if depth[i] <= 0.0 {
                continue;
            }
            gb.depth[i] = depth[i];
            positions[i] = Vec3::new(position[i * 4], position[i * 4 + 1], position[i * 4 + 2]);
            gb.normal[i] = Vec3::new(
                normal[i * 4].to_f32(),
                normal[i * 4 + 1].to_f32(),
                normal[i * 4 + 2].to_f32(),
            );
            gb.albedo[i] = [0, 1, 2].map(|c| albedo[i * 4 + c] as f32 / 255.0);
        }
        Ok(gb)
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshVertex {
    position: [f32; 3],
    normal: [f32; 3],
    color: [f32; 3],
}

/// Where a vertex lies on its mesh's cut-out mask and colour texture (`gbuffer_mesh.wgsl`'s
/// second vertex buffer; the first stays as the per-vertex variant reads it).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SurfaceVertex {
    uv: [f32; 2],
    /// Layer of the mask texture array, or [`NO_LAYER`].
    mask: u32,
    /// Layer of the colour texture array, or [`NO_LAYER`].
    texture: u32,
}

/// No mask (opaque), no texture (the mesh colour alone).
const NO_LAYER: u32 = u32::MAX;

const PLAIN: SurfaceVertex = SurfaceVertex {
    uv: [0.0; 2],
    mask: NO_LAYER,
    texture: NO_LAYER,
};

/// The layer of `item` in `layers` (compared by address: meshes of one material share it),
/// added if new.
fn layer_of<'a, T>(layers: &mut Vec<&'a T>, item: &'a T) -> u32 {
    match layers.iter().position(|&known| std::ptr::eq(known, item)) {
        Some(layer) => layer as u32,
        None => {
            layers.push(item);
            (layers.len() - 1) as u32
        }
    }
}

struct VolumeGpu {
    bind_group: wgpu::BindGroup,
    _texture: wgpu::Texture,
}

/// A scene uploaded for pass 1: one vertex/index buffer for every triangle (meshes and boxes),
/// instance buffers for spheres and cylinders, a 3D texture per volume.
pub struct SceneGpu {
    mesh: Option<(wgpu::Buffer, wgpu::Buffer, u32)>,
    surface_vertices: Option<wgpu::Buffer>,
    surface_group: wgpu::BindGroup,
    _surface_textures: (wgpu::Texture, wgpu::Texture),
    spheres: Option<(wgpu::Buffer, u32)>,
    cylinders: Option<(wgpu::Buffer, u32)>,
    volumes: Vec<VolumeGpu>,
    /// Triangles drawn (meshes and tessellated boxes).
    pub triangles: usize,
    /// Spheres drawn.
    pub sphere_count: usize,
    /// Voxels uploaded.
    pub voxels: usize,
}

/// The 6 faces of a box as (normal axis, sign), with their corners' bit patterns (x = bit 0,
/// y = bit 1, z = bit 2) in counter-clockwise order seen from outside.
const BOX_FACES: [(usize, f32, [u32; 4]); 6] = [
    (0, -1.0, [0, 4, 6, 2]),
    (0, 1.0, [1, 3, 7, 5]),
    (1, -1.0, [0, 1, 5, 4]),
    (1, 1.0, [2, 6, 7, 3]),
    (2, -1.0, [0, 2, 3, 1]),
    (2, 1.0, [4, 5, 7, 6]),
];

impl SceneGpu {
    /// Uploads a scene. Fails if a volume is larger than the device's 3D textures.
    pub fn upload(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pass: &GBufferPass,
        scene: &Scene,
    ) -> Result<SceneGpu, GpuError> {
        let mut vertices: Vec<MeshVertex> = Vec::new();
        let mut surface_vertices: Vec<SurfaceVertex> = Vec::new();
        let mut masks: Vec<&ssrao_scene::AlphaMask> = Vec::new();
        let mut textures: Vec<&ssrao_scene::ColorTexture> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        for mesh in &scene.meshes {
            let base = vertices.len() as u32;
            if mesh.uvs.len() == mesh.positions.len() && (mesh.mask.is_some() || mesh.texture.is_some()) {
                let mask = mesh.mask.as_deref().map_or(NO_LAYER, |m| layer_of(&mut masks, m));
                let texture = mesh.texture.as_deref().map_or(NO_LAYER, |t| layer_of(&mut textures, t));
                surface_vertices.extend(mesh.uvs.iter().map(|uv| SurfaceVertex {
                    uv: uv.to_array(),
                    mask,
                    texture,
                }));
            } else {
                surface_vertices.extend(std::iter::repeat_n(PLAIN, mesh.positions.len()));
            }
            let normals = if mesh.normals.len() == mesh.positions.len() {
                mesh.normals.clone()
            } else {
                area_weighted_normals(&mesh.positions, &mesh.triangles)
            };
            vertices.extend(
                mesh.positions
                    .iter()
                    .zip(&normals)
                    .enumerate()
                    .map(|(i, (p, n))| MeshVertex {
                        position: p.to_array(),
                        normal: n.to_array(),
                        color: mesh.colors.get(i).copied().unwrap_or(mesh.color),
                    }),
            );
            indices.extend(mesh.triangles.iter().flat_map(|t| t.map(|i| i + base)));
        }
        for b in &scene.boxes {
            for (axis, sign, corners) in BOX_FACES {
                let base = vertices.len() as u32;
                let mut normal = [0.0f32; 3];
                normal[axis] = if b.inward { -sign } else { sign };
                for bits in corners {
                    let pick = |bit: u32, lo: f32, hi: f32| if bits & bit != 0 { hi } else { lo };
                    vertices.push(MeshVertex {
                        position: [
                            pick(1, b.min.x, b.max.x),
                            pick(2, b.min.y, b.max.y),
                            pick(4, b.min.z, b.max.z),
                        ],
                        normal,
                        color: b.color,
                    });
                }
                indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        surface_vertices.resize(vertices.len(), PLAIN);
        let (surface_textures, surface_group) = upload_surfaces(device, queue, pass, &masks, &textures)?;
        let max_buffer = device.limits().max_buffer_size;
        let check = |bytes: usize, what: &str| {
            if bytes as u64 > max_buffer {
                Err(GpuError::Limits(format!(
                    "the scene's {what} need {bytes} bytes, more than this device's largest buffer ({max_buffer})"
                )))
            } else {
                Ok(())
            }
        };
        check(vertices.len() * std::mem::size_of::<MeshVertex>(), "triangles")?;
        let triangles = indices.len() / 3;
        let mesh = (!indices.is_empty()).then(|| {
            let vb = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao mesh vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE,
            });
            let ib = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao mesh indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            });
            (vb, ib, indices.len() as u32)
        });
        let surface_vertices = (!indices.is_empty()).then(|| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao mesh texture coordinates"),
                contents: bytemuck::cast_slice(&surface_vertices),
                usage: wgpu::BufferUsages::VERTEX,
            })
        });
        let sphere_data: Vec<f32> = scene
            .spheres
            .iter()
            .flat_map(|s| {
                [
                    s.center.x, s.center.y, s.center.z, s.radius, s.color[0], s.color[1], s.color[2],
                ]
            })
            .collect();
        check(sphere_data.len() * 4, "spheres")?;
        let spheres = (!scene.spheres.is_empty()).then(|| {
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao spheres"),
                contents: bytemuck::cast_slice(&sphere_data),
                usage: wgpu::BufferUsages::VERTEX,
            });
            (buffer, scene.spheres.len() as u32)
        });
        let cylinder_data: Vec<f32> = scene
            .cylinders
            .iter()
            .flat_map(|c| {
                [
                    c.a.x, c.a.y, c.a.z, c.radius, c.b.x, c.b.y, c.b.z, c.color[0], c.color[1], c.color[2],
                ]
            })
            .collect();
        check(cylinder_data.len() * 4, "cylinders")?;
        let cylinders = (!scene.cylinders.is_empty()).then(|| {
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao cylinders"),
                contents: bytemuck::cast_slice(&cylinder_data),
                usage: wgpu::BufferUsages::VERTEX,
            });
            (buffer, scene.cylinders.len() as u32)
        });
        let max_3d = device.limits().max_texture_dimension_3d as usize;
        let mut volumes = Vec::new();
        for v in &scene.volumes {
            if v.dims.iter().any(|&d| d > max_3d || d < 2) {
                return Err(GpuError::Limits(format!(
                    "a {}x{}x{} volume does not fit this device's 3D textures (2..={max_3d} per axis)",
                    v.dims[0], v.dims[1], v.dims[2]
                )));
            }
            let size = wgpu::Extent3d {
                width: v.dims[0] as u32,
                height: v.dims[1] as u32,
                depth_or_array_layers: v.dims[2] as u32,
            };
            let texture = device.create_texture_with_data(
                queue,
                &wgpu::TextureDescriptor {
                    label: Some("ssrao volume"),
                    size,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D3,
                    format: wgpu::TextureFormat::R32Float,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                bytemuck::cast_slice(&v.data),
            );
            let uniforms = VolumeUniforms {
                origin: v.origin.to_array(),
                iso: v.iso,
                spacing: v.spacing.to_array(),
                _pad0: 0.0,
                dims: v.dims.map(|d| d as u32),
                _pad1: 0,
                color: v.color,
                _pad2: 0.0,
            };
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ssrao volume uniforms"),
                contents: bytemuck::bytes_of(&uniforms),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let view = texture.create_view(&Default::default());
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("ssrao volume"),
                layout: &pass.volume_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buffer.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&view),
                    },
                ],
            });
            volumes.push(VolumeGpu {
                bind_group,
                _texture: texture,
            });
        }
        Ok(SceneGpu {
            mesh,
            surface_vertices,
            surface_group,
            _surface_textures: surface_textures,
            spheres,
            cylinders,
            volumes,
            triangles,
            sphere_count: scene.spheres.len(),
            voxels: scene.volumes.iter().map(|v| v.voxel_count()).sum(),
        })
    }

    /// The vertex buffer of all triangles (position, normal, colour: 9 floats per vertex) and
    /// its vertex count, for the per-vertex AO variant.
    pub fn mesh_vertices(&self) -> Option<(&wgpu::Buffer, u32)> {
        self.mesh
            .as_ref()
            .map(|(vb, _, _)| (vb, (vb.size() / std::mem::size_of::<MeshVertex>() as u64) as u32))
    }

    /// The index buffer of all triangles and its index count.
    pub fn mesh_indices(&self) -> Option<(&wgpu::Buffer, u32)> {
        self.mesh.as_ref().map(|(_, ib, count)| (ib, *count))
    }
}

/// Square layers of `size` texels a side, `bytes_per_texel` each, as one texture array of
/// `format` (one layer of `empty` when there are none: the binding is always there), and a
/// view of it.
fn texture_array(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    format: wgpu::TextureFormat,
    (size, bytes_per_texel): (u32, u32),
    layers: &[&[u8]],
    empty: &[u8],
) -> Result<(wgpu::Texture, wgpu::TextureView), GpuError> {
    let max_layers = device.limits().max_texture_array_layers as usize;
    if layers.len() > max_layers {
        return Err(GpuError::Limits(format!(
            "the scene has {} {label}, more than this device's {max_layers} texture array layers",
            layers.len()
        )));
    }
    let (size, texels): (u32, Vec<u8>) = if layers.is_empty() {
        (1, empty.to_vec())
    } else {
        if layers
            .iter()
            .any(|layer| layer.len() != (size * size * bytes_per_texel) as usize)
        {
            return Err(GpuError::Limits(format!("the scene's {label} differ in size")));
        }
        (size, layers.concat())
    };
    let extent = wgpu::Extent3d {
        width: size,
        height: size,
        depth_or_array_layers: layers.len().max(1) as u32,
    };
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &texels,
    );
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    Ok((texture, view))
}

/// The scene's cut-out masks (an `R8Uint` texture array) and colour textures (`Rgba8Unorm`,
/// the sRGB bytes as stored: the shader decodes them as the CPU does), and their bind group.
fn upload_surfaces(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    pass: &GBufferPass,
    masks: &[&ssrao_scene::AlphaMask],
    textures: &[&ssrao_scene::ColorTexture],
) -> Result<((wgpu::Texture, wgpu::Texture), wgpu::BindGroup), GpuError> {
    let mask_layers: Vec<&[u8]> = masks.iter().map(|m| &m.texels[..]).collect();
    let (mask_texture, mask_view) = texture_array(
        device,
        queue,
        "cut-out masks",
        wgpu::TextureFormat::R8Uint,
        (masks.first().map_or(1, |m| m.size), 1),
        &mask_layers,
        &[1],
    )?;
    let color_layers: Vec<&[u8]> = textures.iter().map(|t| t.texels.as_flattened()).collect();
    let (color_texture, color_view) = texture_array(
        device,
        queue,
        "colour textures",
        wgpu::TextureFormat::Rgba8Unorm,
        (textures.first().map_or(1, |t| t.size), 4),
        &color_layers,
        &[255; 4],
    )?;
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ssrao surfaces"),
        layout: &pass.surface_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&mask_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&color_view),
            },
        ],
    });
    Ok(((mask_texture, color_texture), group))
}

fn area_weighted_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals.into_iter().map(|n| n.normalize_or(Vec3::Z)).collect()
}

/// The pipelines of pass 1 and the camera uniform they share.
pub struct GBufferPass {
    mesh: wgpu::RenderPipeline,
    spheres: wgpu::RenderPipeline,
    cylinders: wgpu::RenderPipeline,
    volume: wgpu::RenderPipeline,
    pub(crate) frame_layout: wgpu::BindGroupLayout,
    volume_layout: wgpu::BindGroupLayout,
    surface_layout: wgpu::BindGroupLayout,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
}

fn color_targets() -> [Option<wgpu::ColorTargetState>; 4] {
    [LINEAR_DEPTH_FORMAT, POSITION_FORMAT, NORMAL_FORMAT, ALBEDO_FORMAT].map(|format| {
        Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })
    })
}

fn render_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layouts: &[Option<&wgpu::BindGroupLayout>],
    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    cull_mode: Option<wgpu::Face>,
) -> wgpu::RenderPipeline {
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: layouts,
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &color_targets(),
        }),
        multiview_mask: None,
        cache: None,
    })
}

impl GBufferPass {
    /// Compiles the four geometry pipelines.
    pub fn new(device: &wgpu::Device) -> GBufferPass {
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao frame"),
            entries: &[uniform_entry(0)],
        });
        let volume_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao volume"),
            entries: &[
                uniform_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D3,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let array_entry = |binding: u32, sample_type: wgpu::TextureSampleType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type,
                view_dimension: wgpu::TextureViewDimension::D2Array,
                multisampled: false,
            },
            count: None,
        };
        let surface_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssrao surfaces"),
            entries: &[
                array_entry(0, wgpu::TextureSampleType::Uint),
                array_entry(1, wgpu::TextureSampleType::Float { filterable: false }),
            ],
        });
        use crate::shaders::{gbuffer, Geometry};
        let mesh_module = shader(device, "ssrao gbuffer mesh", &gbuffer(Geometry::Mesh));
        let sphere_module = shader(device, "ssrao gbuffer spheres", &gbuffer(Geometry::Spheres));
        let cylinder_module = shader(device, "ssrao gbuffer cylinders", &gbuffer(Geometry::Cylinders));
        let volume_module = shader(device, "ssrao gbuffer volume", &gbuffer(Geometry::Volume));
        let frame_only = [Some(&frame_layout)];
        let mesh = render_pipeline(
            device,
            "ssrao gbuffer mesh",
            &mesh_module,
            &[Some(&frame_layout), Some(&surface_layout)],
            &[
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<MeshVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<SurfaceVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![3 => Float32x2, 4 => Uint32, 5 => Uint32],
                }),
            ],
            None,
        );
        let spheres = render_pipeline(
            device,
            "ssrao gbuffer spheres",
            &sphere_module,
            &frame_only,
            &[Some(wgpu::VertexBufferLayout {
                array_stride: 28,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x3],
            })],
            None,
        );
        let cylinders = render_pipeline(
            device,
            "ssrao gbuffer cylinders",
            &cylinder_module,
            &frame_only,
            &[Some(wgpu::VertexBufferLayout {
                array_stride: 40,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Float32x3],
            })],
            None,
        );
        // Back faces only: one fragment per pixel, and still drawn with the eye inside the box.
        let volume = render_pipeline(
            device,
            "ssrao gbuffer volume",
            &volume_module,
            &[Some(&frame_layout), Some(&volume_layout)],
            &[],
            Some(wgpu::Face::Front),
        );
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ssrao frame uniforms"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssrao frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        GBufferPass {
            mesh,
            spheres,
            cylinders,
            volume,
            frame_layout,
            volume_layout,
            surface_layout,
            frame_buffer,
            frame_group,
        }
    }

    /// The bind group holding the camera uniform of the last [`GBufferPass::encode`].
    pub(crate) fn frame_group(&self) -> &wgpu::BindGroup {
        &self.frame_group
    }

    /// Records pass 1 for `scene` seen by `camera` into `targets`.
    pub fn encode(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        targets: &GBufferTargets,
        scene: &SceneGpu,
        camera: &Camera,
        timestamps: Option<(&wgpu::QuerySet, u32)>,
    ) {
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&FrameUniforms::new(camera)));
        let clear = wgpu::Operations {
            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
            store: wgpu::StoreOp::Store,
        };
        let attachments: Vec<Option<wgpu::RenderPassColorAttachment<'_>>> = targets.views[..4]
            .iter()
            .map(|view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear,
                })
            })
            .collect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ssrao gbuffer"),
            color_attachments: &attachments,
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.views[4],
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps.map(|(query_set, index)| wgpu::RenderPassTimestampWrites {
                query_set,
                beginning_of_pass_write_index: Some(index),
                end_of_pass_write_index: Some(index + 1),
            }),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.frame_group, &[]);
        if let (Some((vb, ib, count)), Some(surface_vb)) = (&scene.mesh, &scene.surface_vertices) {
            pass.set_pipeline(&self.mesh);
            pass.set_bind_group(1, &scene.surface_group, &[]);
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_vertex_buffer(1, surface_vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..*count, 0, 0..1);
        }
        if let Some((buffer, count)) = &scene.spheres {
            pass.set_pipeline(&self.spheres);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..6, 0..*count);
        }
        if let Some((buffer, count)) = &scene.cylinders {
            pass.set_pipeline(&self.cylinders);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..36, 0..*count);
        }
        for volume in &scene.volumes {
            pass.set_pipeline(&self.volume);
            pass.set_bind_group(1, &volume.bind_group, &[]);
            pass.draw(0..36, 0..1);
        }
    }
}
