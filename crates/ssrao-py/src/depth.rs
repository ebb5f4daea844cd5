//! `ssrao.ao`: AO of depth (and normal) arrays, one frame `(H, W)` or a batch `(N, H, W)`, with
//! the conventions of `ssrao ao` ([`ssrao_core::depth_input`]). Arrays of any real dtype and
//! layout are read as float32 C-contiguous, which costs nothing for an array already so.

use numpy::{PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use ssrao_core::depth_input::{
    depth_frame, CameraConvention, DepthConventions, DepthEncoding, NormalEncoding, ProjectionInput, Spelling,
    StoredImage,
};
use ssrao_core::{blur_ao, compute_ao, AoParams, BlurParams};

use crate::params::AoParams as PyParams;

/// `array` as float32 C-contiguous (no copy where it already is), refused unless its dtype holds
/// real numbers (integers and floats, not booleans or complex numbers).
pub(crate) fn float32_array<'py>(
    py: Python<'py>,
    array: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f32>> {
    let numpy = py.import("numpy")?;
    let array = numpy.call_method1("asarray", (array,))?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        return Err(PyValueError::new_err(format!(
            "{what}: expected an array of real numbers, got dtype {}",
            dtype.str()?
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float32")?;
    let contiguous = numpy.call_method("ascontiguousarray", (array,), Some(&kwargs))?;
    contiguous.extract()
}

/// What a normal array's axes are, against the depth's `(height, width)`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum NormalLayout {
    /// `(..., height, width, 3)`.
    ChannelsLast,
    /// `(..., 3, height, width)` (PyTorch's order).
    ChannelsFirst,
}

/// The layout of normals of `shape` for depth frames of `height x width` (`frames` of them,
/// `None` for one frame).
fn normal_layout(shape: &[usize], frames: Option<usize>, height: usize, width: usize) -> PyResult<NormalLayout> {
    let lead: Vec<usize> = frames.into_iter().collect();
    let with = |rest: [usize; 3]| -> Vec<usize> { lead.iter().copied().chain(rest).collect() };
    if shape == with([height, width, 3]).as_slice() {
        Ok(NormalLayout::ChannelsLast)
    } else if shape == with([3, height, width]).as_slice() {
        Ok(NormalLayout::ChannelsFirst)
    } else {
        Err(PyValueError::new_err(format!(
            "normal: shape {shape:?} does not match the depth's: expected {:?} or {:?}",
            with([height, width, 3]),
            with([3, height, width])
        )))
    }
}

/// One frame's normals as three planes (a copy for channels-last data, the planes in place for
/// channels-first).
fn normal_planes(values: &[f32], layout: NormalLayout, pixels: usize) -> [std::borrow::Cow<'_, [f32]>; 3] {
    use std::borrow::Cow;
    match layout {
        NormalLayout::ChannelsFirst => [0, 1, 2].map(|c| Cow::Borrowed(&values[c * pixels..(c + 1) * pixels])),
        NormalLayout::ChannelsLast => [0, 1, 2].map(|c| Cow::Owned(values.chunks_exact(3).map(|n| n[c]).collect())),
    }
}

/// The AO of one frame: its G-buffer from the arrays, the kernel, the blur; and the warning
/// where most of the given normals face away from the camera.
fn frame_ao(
    depth: &[f32],
    normals: Option<(&[f32], NormalLayout)>,
    (width, height): (u32, u32),
    conventions: &DepthConventions,
    params: &AoParams,
    blur: (Option<u32>, Option<f32>),
) -> Result<(Vec<f32>, Option<String>), String> {
    let pixels = width as usize * height as usize;
    let planes = normals.map(|(values, layout)| normal_planes(values, layout, pixels));
    let stored_depth = StoredImage {
        width,
        height,
        planes: [depth],
        integer_max: None,
    };
    let stored_normals = planes.as_ref().map(|[x, y, z]| StoredImage {
        width,
        height,
        planes: [&x[..], &y[..], &z[..]],
        integer_max: None,
    });
    let frame = depth_frame(&stored_depth, stored_normals.as_ref(), conventions, Spelling::Keywords)?;
    let blur = BlurParams::with_overrides(params.estimator, blur.0, blur.1)
        .map_err(|e| e.replace("blur-depth-sigma", "blur_depth_sigma"))?
        .scaled(params.clamp_scale_for(height));
    let ao = compute_ao(&frame.gbuffer, &frame.camera, frame.bounding_radius, params).map_err(|e| e.to_string())?;
    let warning = frame.facing_warning(Spelling::Keywords);
    Ok((blur_ao(&ao, &frame.gbuffer, &blur).data, warning))
}

fn depth_encoding(kind: Option<&str>) -> PyResult<(Option<DepthEncoding>, bool)> {
    Ok(match kind {
        None => (None, false),
        Some("linear") => (Some(DepthEncoding::Linear), false),
        Some("ray-distance") => (Some(DepthEncoding::Linear), true),
        Some("normalized") => (Some(DepthEncoding::Normalized), false),
        Some("ndc") => (Some(DepthEncoding::Ndc), false),
        Some("reversed-ndc") => (Some(DepthEncoding::ReversedNdc), false),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "depth_kind must be one of 'linear', 'ray-distance', 'normalized', 'ndc', 'reversed-ndc', got '{other}'"
            )))
        }
    })
}

/// The 3x3 part of a camera-to-world matrix given as a 4x4, 3x4 or 3x3 array.
fn camera_rotation(py: Python<'_>, matrix: &Bound<'_, PyAny>) -> PyResult<glam::Mat3> {
    let array = float32_array(py, matrix, "camera_to_world")?;
    let shape = array.shape().to_vec();
    if !matches!(shape.as_slice(), [4, 4] | [3, 4] | [3, 3]) {
        return Err(PyValueError::new_err(format!(
            "camera_to_world: expected a 4x4, 3x4 or 3x3 matrix, got shape {shape:?}"
        )));
    }
    let values = array.as_slice()?;
    let at = |row: usize, column: usize| values[row * shape[1] + column];
    Ok(glam::Mat3::from_cols_array_2d(&[
        [at(0, 0), at(1, 0), at(2, 0)],
        [at(0, 1), at(1, 1), at(2, 1)],
        [at(0, 2), at(1, 2), at(2, 2)],
    ]))
}

/// Ambient accessibility (1 = open) of a depth image, with normals or without (reconstructed
/// from depth), as `ssrao ao` computes it. See `help(ssrao.ao)` in the Python package for the
/// parameters.
#[pyfunction]
#[pyo3(signature = (
    depth, normal = None, *, fov = None, focal_px = None, ortho_half_height = None,
    depth_kind = None, near = None, far = None, depth_scale = None, depth_denoise = 0,
    normal_encoding = None, normal_space = "view", camera_to_world = None,
    camera_convention = "opengl", flip_normal_y = false, flip_normal_z = false, params = None, blur_radius = None,
    blur_depth_sigma = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn ao<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    normal: Option<&Bound<'py, PyAny>>,
    fov: Option<f32>,
    focal_px: Option<f32>,
    ortho_half_height: Option<f32>,
    depth_kind: Option<&str>,
    near: Option<f32>,
    far: Option<f32>,
    depth_scale: Option<f32>,
    depth_denoise: u32,
    normal_encoding: Option<&str>,
    normal_space: &str,
    camera_to_world: Option<&Bound<'py, PyAny>>,
    camera_convention: &str,
    flip_normal_y: bool,
    flip_normal_z: bool,
    params: Option<PyParams>,
    blur_radius: Option<u32>,
    blur_depth_sigma: Option<f32>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    if fov.is_none() && focal_px.is_none() && ortho_half_height.is_none() {
        return Err(PyValueError::new_err(
            "give the projection of the camera that rendered the depth: fov (vertical, degrees), \
             focal_px (vertical focal length in pixels) or ortho_half_height",
        ));
    }
    let (encoding, ray_distance) = depth_encoding(depth_kind)?;
    let normal_encoding = match normal_encoding {
        None => None,
        Some("signed") => Some(NormalEncoding::Signed),
        Some("unsigned") => Some(NormalEncoding::Unsigned),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "normal_encoding must be 'signed' or 'unsigned', got '{other}'"
            )))
        }
    };
    let camera_to_world = match (normal_space, camera_to_world) {
        ("world", Some(matrix)) => Some(camera_rotation(py, matrix)?),
        ("world", None) => {
            return Err(PyValueError::new_err(
                "normal_space='world' needs camera_to_world (the camera that rendered the images)",
            ))
        }
        ("view", Some(_)) => {
            return Err(PyValueError::new_err(
                "camera_to_world is for world-space normals: add normal_space='world'",
            ))
        }
        ("view", None) => None,
        (other, _) => {
            return Err(PyValueError::new_err(format!(
                "normal_space must be 'view' or 'world', got '{other}'"
            )))
        }
    };
    if camera_to_world.is_some() && normal.is_none() {
        return Err(PyValueError::new_err(
            "normal_space='world' describes a normal array, and none is given",
        ));
    }
    let camera_convention = match camera_convention {
        "opengl" | "blender" => CameraConvention::OpenGl,
        "opencv" => CameraConvention::OpenCv,
        "mitsuba" => CameraConvention::Mitsuba,
        other => {
            return Err(PyValueError::new_err(format!(
                "camera_convention must be 'opengl', 'blender', 'opencv' or 'mitsuba', got '{other}'"
            )))
        }
    };
    let conventions = DepthConventions {
        projection: ProjectionInput {
            fov_deg: fov,
            focal_px,
            ortho_half_height,
        },
        encoding,
        depth_scale,
        ray_distance,
        near,
        far,
        denoise_radius_px: depth_denoise,
        normal_encoding,
        camera_to_world,
        camera_convention,
        flip_normal_y,
        flip_normal_z,
    };
    let params = params.map_or_else(|| ssrao_core::Preset::Default.params(), |p| p.inner);
    params.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;

    let depth = float32_array(py, depth, "depth")?;
    let shape = depth.shape().to_vec();
    let (frames, height, width) = match shape.as_slice() {
        [h, w] => (None, *h, *w),
        [n, h, w] => (Some(*n), *h, *w),
        _ => {
            return Err(PyValueError::new_err(format!(
                "depth: expected an array of shape (height, width) or (frames, height, width), got {shape:?}"
            )))
        }
    };
    if height == 0 || width == 0 || frames == Some(0) {
        return Err(PyValueError::new_err(format!(
            "depth: the array is empty (shape {shape:?})"
        )));
    }
    let side = ssrao_scene::buffers::MAX_BUFFER_SIDE;
    if height > side || width > side {
        return Err(PyValueError::new_err(format!(
            "depth: {width}x{height} pixels; a side may be at most {side}"
        )));
    }
    let normal = normal.map(|n| float32_array(py, n, "normal")).transpose()?;
    let layout = normal
        .as_ref()
        .map(|n| normal_layout(n.shape(), frames, height, width))
        .transpose()?;
    let depth_values = depth.as_slice()?;
    let normal_values = normal.as_ref().map(|n| n.as_slice()).transpose()?;
    let pixels = width * height;
    let size = (width as u32, height as u32);
    let blur = (blur_radius, blur_depth_sigma);
    // The arrays stay borrowed (read-only) while other Python threads run.
    let result = py.detach(|| {
        let frame = |i: usize| {
            let normals = normal_values
                .zip(layout)
                .map(|(values, layout)| (&values[i * 3 * pixels..(i + 1) * 3 * pixels], layout));
            frame_ao(
                &depth_values[i * pixels..(i + 1) * pixels],
                normals,
                size,
                &conventions,
                &params,
                blur,
            )
            .map_err(|e| match frames {
                Some(_) => format!("frame {i}: {e}"),
                None => e,
            })
        };
        match frames {
            None => frame(0).map(|(values, warning)| (values, warning.into_iter().collect())),
            // Frames in parallel; each frame's kernel is parallel over rows as well.
            Some(n) => (0..n)
                .into_par_iter()
                .map(|i| frame(i).map(|(values, warning)| (values, warning.map(|w| format!("frame {i}: {w}")))))
                .collect::<Result<Vec<_>, String>>()
                .map(|frames| {
                    let (values, warnings): (Vec<Vec<f32>>, Vec<Option<String>>) = frames.into_iter().unzip();
                    (values.concat(), warnings.into_iter().flatten().collect::<Vec<String>>())
                }),
        }
    });
    let (values, warnings) = result.map_err(PyValueError::new_err)?;
    // As `ssrao ao` prints it: normals mostly facing away are a convention mix-up, not an error.
    if let Some(first) = warnings.first() {
        let more = match warnings.len() {
            1 => String::new(),
            n => format!(" (and {} more frames)", n - 1),
        };
        let message = std::ffi::CString::new(format!("{first}{more}")).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &message, 1)?;
    }
    let array = numpy::PyArray1::from_vec(py, values);
    array.reshape(shape)
}
