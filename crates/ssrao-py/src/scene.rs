//! `ssrao.load` and `ssrao.Scene`: a file (or a built-in scene) loaded as `ssrao render` loads
//! it, rendered as `ssrao render` renders it (the G-buffer with the default guard band, the
//! kernel, the blur, the composite; on the CPU by ray casting, or on the GPU through
//! `ssrao_wgpu::Renderer`), and its ray-traced reference.

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use ssrao_core::depth_input::Spelling;
use ssrao_core::{blur_ao, compute_ao, AoImage, BlurParams, Camera, GBuffer, ShadingMode};
use ssrao_scene::{LoadOptions, ViewRequest};
use ssrao_trace::{reference_ao, render_gbuffer_with, ReferenceParams, Tracer};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use crate::params::AoParams as PyParams;
use crate::LoadError;

/// A loaded scene: spheres, cylinders, meshes and volumes, in the file's units (recentred where
/// the file's coordinates are far from the origin; eyes and targets are given in the file's).
#[pyclass(module = "ssrao", frozen)]
pub struct Scene {
    inner: ssrao_scene::Scene,
}

/// `ssrao.load(path, *, water=False, hydrogens=True, color_by="element",
/// references_anywhere=False)`: a file in any of the formats `ssrao render` reads, or a built-in
/// scene by name (`"room"`, ...). Molecules' waters are left out unless `water=True`, and their
/// atoms coloured by `"element"`, `"chain"`, `"residue"` or `"b-factor"`, as on the command line.
/// Raises `ssrao.LoadError` (an `OSError`) naming the file.
#[pyfunction]
#[pyo3(signature = (path, *, water = false, hydrogens = true, color_by = "element", references_anywhere = false))]
pub(crate) fn load(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    water: bool,
    hydrogens: bool,
    color_by: &str,
    references_anywhere: bool,
) -> PyResult<Scene> {
    use ssrao_scene::load::MoleculeColoring;
    let coloring = match color_by {
        "element" => MoleculeColoring::Element,
        "chain" => MoleculeColoring::Chain,
        "residue" => MoleculeColoring::Residue,
        "b-factor" | "b_factor" => MoleculeColoring::BFactor,
        other => {
            return Err(PyValueError::new_err(format!(
                "color_by: expected \"element\", \"chain\", \"residue\" or \"b-factor\", got {other:?}"
            )))
        }
    };
    let path: PathBuf = path.extract()?;
    if !path.exists() {
        if let Some(scene) = path.to_str().and_then(ssrao_scene::builtin::builtin) {
            return Ok(Scene { inner: scene });
        }
    }
    let mut options = LoadOptions::default();
    options.molecule.drop_water = !water;
    options.molecule.drop_hydrogens = !hydrogens;
    options.molecule.coloring = coloring;
    if references_anywhere {
        options.references = ssrao_scene::load::References::Anywhere;
    }
    let scene = py
        .detach(|| ssrao_scene::load(&path, &options))
        .map_err(|e| LoadError::new_err(e.to_string()))?;
    Ok(Scene { inner: scene })
}

/// A point or direction of three numbers.
fn triple(value: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<[f64; 3]>> {
    value
        .map(|v| {
            v.extract::<[f64; 3]>()
                .map_err(|_| PyValueError::new_err(format!("{name}: expected three numbers")))
        })
        .transpose()
}

/// What a render needs besides the scene: the camera and the AO.
struct Frame {
    camera: Camera,
    params: ssrao_core::AoParams,
    bounding_radius: f32,
}

impl Scene {
    #[allow(clippy::too_many_arguments)]
    fn frame(
        &self,
        eye: Option<&Bound<'_, PyAny>>,
        target: Option<&Bound<'_, PyAny>>,
        up: Option<&Bound<'_, PyAny>>,
        fov: f32,
        ortho: bool,
        (width, height): (u32, u32),
        params: Option<PyParams>,
    ) -> PyResult<Frame> {
        let side = ssrao_scene::buffers::MAX_BUFFER_SIDE as u32;
        if !(1..=side).contains(&width) || !(1..=side).contains(&height) {
            return Err(PyValueError::new_err(format!(
                "width and height must be 1 to {side} pixels, got {width}x{height}"
            )));
        }
        let view = ViewRequest {
            width,
            height,
            eye: triple(eye, "eye")?.map(glam::DVec3::from),
            target: triple(target, "target")?.map(glam::DVec3::from),
            up: triple(up, "up")?.map(|u| glam::DVec3::from(u).as_vec3()),
            fov_deg: fov,
            ortho,
        };
        let camera = self
            .inner
            .camera_for(&view, Spelling::Keywords)
            .map_err(PyValueError::new_err)?;
        let params = params.map_or_else(|| ssrao_core::Preset::Default.params(), |p| p.inner);
        params.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let (_, bounding_radius) = self.inner.framing_sphere().unwrap_or_default();
        Ok(Frame {
            camera,
            params,
            bounding_radius,
        })
    }
}

/// Where a frame is rendered.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Backend {
    /// A hardware GPU where there is one, else the CPU (a software adapter runs ssrao's shaders
    /// several times slower than its CPU kernel).
    Auto,
    /// Any adapter, software ones included; an error without one.
    Gpu,
    /// The CPU.
    Cpu,
}

/// The process's GPU renderer, made on first use: `Err` says why there is none.
fn renderer() -> &'static Result<Mutex<ssrao_wgpu::Renderer>, String> {
    static RENDERER: OnceLock<Result<Mutex<ssrao_wgpu::Renderer>, String>> = OnceLock::new();
    RENDERER.get_or_init(|| {
        ssrao_wgpu::GpuContext::new()
            .map(|ctx| Mutex::new(ssrao_wgpu::Renderer::new(ctx)))
            .map_err(|e| e.to_string())
    })
}

/// The frame's G-buffer, blurred AO and composite (`shading` on `background`, with `outline`'s
/// silhouettes where it draws them), rendered with the default guard band and cut back to the
/// frame, as `ssrao render` renders them.
fn render_frame(
    scene: &ssrao_scene::Scene,
    frame: &Frame,
    backend: Backend,
    shading: ShadingMode,
    background: [f32; 3],
    outline: bool,
) -> Result<(GBuffer, AoImage, Vec<[f32; 3]>), String> {
    let camera = &frame.camera;
    let params = &frame.params;
    let guard =
        ssrao_core::camera::default_guard_band(params.max_radius_px_for(camera.height), camera.width, camera.height);
    let guarded = camera.with_guard_band(guard);
    let guarded_params = params.for_guard_band(camera, &guarded);
    let blur = BlurParams::for_estimator(params.estimator).scaled(params.clamp_scale_for(camera.height));
    let outline = if outline {
        ssrao_core::Outline::default_for(camera.height, frame.bounding_radius)
    } else {
        ssrao_core::Outline::NONE
    };
    let gpu = match backend {
        Backend::Cpu => None,
        Backend::Auto | Backend::Gpu => match renderer() {
            Ok(renderer) => {
                let renderer = renderer
                    .lock()
                    .map_err(|_| "the GPU renderer failed in another call".to_string())?;
                let side = guarded.width.max(guarded.height);
                let fits = side <= renderer.ctx.device.limits().max_texture_dimension_2d;
                let wanted = backend == Backend::Gpu || !renderer.ctx.is_software();
                (wanted && (fits || backend == Backend::Gpu)).then_some(renderer)
            }
            Err(reason) if backend == Backend::Gpu => {
                return Err(format!(
                    "backend='gpu': {reason}; install a Vulkan, Metal or DX12 driver \
                     (on Debian, mesa-vulkan-drivers gives the software lavapipe) or use backend='cpu'"
                ))
            }
            Err(_) => None,
        },
    };
    let (gbuffer, ao, colors) = match gpu {
        Some(mut renderer) => {
            let error = |e: ssrao_wgpu::GpuError| format!("GPU backend: {e}");
            let scene_gpu = renderer.upload(scene).map_err(error)?;
            let options = ssrao_wgpu::RenderOptions {
                params: guarded_params,
                blur,
                shading,
                background,
                stored_positions: true,
                per_vertex: false,
                colors: true,
                outline,
            };
            renderer
                .render(
                    ssrao_wgpu::FrameSource::Scene(&scene_gpu),
                    &guarded,
                    frame.bounding_radius,
                    &options,
                )
                .map_err(error)?;
            let output = renderer.read_frame().map_err(error)?;
            (output.gbuffer, output.ao, output.color)
        }
        None => {
            let tracer = Tracer::new(scene);
            let gbuffer = render_gbuffer_with(&tracer, &guarded);
            let ao =
                compute_ao(&gbuffer, &guarded, frame.bounding_radius, &guarded_params).map_err(|e| e.to_string())?;
            let ao = blur_ao(&ao, &gbuffer, &blur);
            // Composited with the guard band, as on the GPU: outlines see past the frame's edge.
            let colors = ssrao_core::composite(&gbuffer, &ao, &guarded, shading, background, &outline);
            (gbuffer, ao, colors)
        }
    };
    let (w, h) = (camera.width, camera.height);
    let (gbuffer, ao) = (gbuffer.crop(guard, guard, w, h), ao.crop(guard, guard, w, h));
    let colors = ssrao_core::crop_window(&colors, guarded.width, guard, guard, w, h);
    Ok((gbuffer, ao, colors))
}

/// `values` as an array of `shape`.
fn array<'py>(py: Python<'py>, values: Vec<f32>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    PyArray1::from_vec(py, values).reshape(shape)
}

#[pymethods]
impl Scene {
    /// The scene's name (the file's stem, or the built-in scene's).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The centre and radius of the sphere the default view frames, in the file's coordinates.
    #[getter]
    fn bounding_sphere(&self) -> Option<([f64; 3], f32)> {
        let (center, radius) = self.inner.framing_sphere()?;
        Some(((center.as_dvec3() + self.inner.offset).to_array(), radius))
    }

    /// Warnings the loader gave (voxels that were not numbers, far-away points framed apart).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// Renders the scene (`Scene.render` in Python takes a preset and knobs and calls this).
    /// Returns a dict of float32 arrays, one per pass asked for:
    /// `ao` (H, W) ambient accessibility, 1 = open; `shaded` (H, W, 3) linear RGB in `shading`
    /// (`ssrao render --shading`'s modes) on white, outlined with `outline` (`render --outline`);
    /// `depth` (H, W) linear view depth, inf for background; `normal` (H, W, 3) view-space unit
    /// normals facing the eye (0 for background). `eye`, `target` and `up` are in the file's
    /// coordinates (the scene's own view without them).
    #[pyo3(name = "_render", signature = (
        *, eye = None, target = None, up = None, fov = 45.0, ortho = false, width = 1280,
        height = 720, passes = vec!["ao".to_string(), "shaded".to_string()], params = None,
        shading = "lambert", backend = "auto", outline = false
    ))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        eye: Option<&Bound<'py, PyAny>>,
        target: Option<&Bound<'py, PyAny>>,
        up: Option<&Bound<'py, PyAny>>,
        fov: f32,
        ortho: bool,
        width: u32,
        height: u32,
        passes: Vec<String>,
        params: Option<PyParams>,
        shading: &str,
        backend: &str,
        outline: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let shading: ShadingMode = shading
            .parse()
            .map_err(|e: String| PyValueError::new_err(format!("shading: {e}")))?;
        let backend = match backend {
            "auto" => Backend::Auto,
            "gpu" => Backend::Gpu,
            "cpu" => Backend::Cpu,
            other => {
                return Err(PyValueError::new_err(format!(
                    "backend must be 'auto', 'gpu' or 'cpu', got '{other}'"
                )))
            }
        };
        for pass in &passes {
            if !["ao", "shaded", "depth", "normal"].contains(&pass.as_str()) {
                return Err(PyValueError::new_err(format!(
                    "passes: '{pass}' is not one of 'ao', 'shaded', 'depth', 'normal'"
                )));
            }
        }
        let frame = self.frame(eye, target, up, fov, ortho, (width, height), params)?;
        let wants = |name: &str| passes.iter().any(|p| p == name);
        let (depth, normal) = (wants("depth"), wants("normal"));
        // On white, as `ssrao render`'s default background.
        let (gbuffer, ao, colors) = py
            .detach(|| render_frame(&self.inner, &frame, backend, shading, [1.0; 3], outline))
            .map_err(PyValueError::new_err)?;
        let (h, w) = (height as usize, width as usize);
        let result = PyDict::new(py);
        if wants("ao") {
            result.set_item("ao", array(py, ao.data, &[h, w])?)?;
        }
        if wants("shaded") {
            result.set_item("shaded", array(py, colors.into_flattened(), &[h, w, 3])?)?;
        }
        if depth {
            result.set_item("depth", array(py, gbuffer.depth.clone(), &[h, w])?)?;
        }
        if normal {
            let normals = (0..gbuffer.len())
                .flat_map(|i| {
                    if gbuffer.is_covered(i) {
                        gbuffer.normal[i].to_array()
                    } else {
                        [0.0; 3]
                    }
                })
                .collect();
            result.set_item("normal", array(py, normals, &[h, w, 3])?)?;
        }
        Ok(result)
    }

    /// Ray-traced AO of the same view, as `ssrao reference` computes it: cosine-weighted
    /// visibility within the world radius `radius` (default: a tenth of the scene's bounding
    /// radius, the default preset's), `samples` rays per pixel. Returns (H, W) float32, 1 =
    /// open, background 1.
    #[pyo3(signature = (
        *, eye = None, target = None, up = None, fov = 45.0, ortho = false, width = 320,
        height = 180, radius = None, samples = 256, seed = 1
    ))]
    #[allow(clippy::too_many_arguments)]
    fn reference<'py>(
        &self,
        py: Python<'py>,
        eye: Option<&Bound<'py, PyAny>>,
        target: Option<&Bound<'py, PyAny>>,
        up: Option<&Bound<'py, PyAny>>,
        fov: f32,
        ortho: bool,
        width: u32,
        height: u32,
        radius: Option<f32>,
        samples: u32,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let frame = self.frame(eye, target, up, fov, ortho, (width, height), None)?;
        let radius = radius.unwrap_or(0.1 * frame.bounding_radius);
        let reference_params = ReferenceParams { radius, samples, seed };
        let ao = py
            .detach(|| {
                let tracer = Tracer::new(&self.inner);
                let gbuffer = render_gbuffer_with(&tracer, &frame.camera);
                reference_ao(&tracer, &frame.camera, &gbuffer, &reference_params, None)
            })
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        array(py, ao.data, &[height as usize, width as usize])
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene('{}', {} primitives)",
            self.inner.name,
            self.inner.primitive_count()
        )
    }
}
