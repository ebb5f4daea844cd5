//! File loaders: the format is chosen by extension (a trailing `.gz` is decompressed
//! transparently) and, where the extension says nothing, by the first bytes of the content.

mod common;
mod dicom;
mod mesh;
mod metaimage;
mod molecule;
mod nrrd;
mod points;
mod small_molecule;
mod textures;
mod tiff;
mod volume;
mod vtk;

pub use mesh::{smooth_normals, MeshOptions};
pub use molecule::{
    b_factor_color, cpk_color, residue_color, vdw_radius, MoleculeColoring, MoleculeOptions, MoleculeStyle,
};
pub use volume::{
    address_space_limit, automatic_isovalue, default_memory_budget, otsu_threshold, raw_sidecar_path, VolumeOptions,
    BYTES_PER_VOXEL,
};

use crate::Scene;
use glam::{DVec3, Vec3};
use std::io::Read;
use std::path::{Path, PathBuf};

/// A file that could not be loaded. The message names the file and, where known, the line.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct LoadError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line of the problem, for text formats, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl LoadError {
    pub(crate) fn new(path: &Path, message: impl Into<String>) -> LoadError {
        LoadError {
            path: path.to_path_buf(),
            line: None,
            message: message.into(),
        }
    }

    pub(crate) fn at_line(path: &Path, line: usize, message: impl Into<String>) -> LoadError {
        LoadError {
            path: path.to_path_buf(),
            line: Some(line),
            message: message.into(),
        }
    }
}

thread_local! {
    static IN_FOREIGN_PARSER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// True while a third-party parser runs under `guarded` on this thread. A program's panic hook
/// can stay silent then: the panic is turned into a [`LoadError`].
pub fn in_foreign_parser() -> bool {
    IN_FOREIGN_PARSER.with(|flag| flag.get())
}

/// Runs a third-party parser, turning a panic inside it (which some crates raise on malformed
/// input) into an error that names the file.
pub(crate) fn guarded<T>(
    path: &Path,
    parser: &str,
    run: impl FnOnce() -> Result<T, LoadError>,
) -> Result<T, LoadError> {
    without_panics(parser, run).unwrap_or_else(|message| Err(LoadError::new(path, message)))
}

/// Runs a third-party parser outside the loaders (the readers of `ssrao ao`), giving its own
/// result, or the panic inside it as the message "malformed input: the PARSER parser failed
/// (...)". A program's panic hook stays silent meanwhile ([`in_foreign_parser`]).
pub fn without_panics<T>(parser: &str, run: impl FnOnce() -> T) -> Result<T, String> {
    let previous = IN_FOREIGN_PARSER.with(|flag| flag.replace(true));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(run));
    IN_FOREIGN_PARSER.with(|flag| flag.set(previous));
    outcome.map_err(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        format!("malformed input: the {parser} parser failed ({message})")
    })
}

/// Options of every loader.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// Molecule options.
    pub molecule: MoleculeOptions,
    /// Mesh options.
    pub mesh: MeshOptions,
    /// Volume options.
    pub volume: VolumeOptions,
    /// Where the files a file names may be read from.
    pub references: References,
}

/// Where the files a file names (an NRRD or MetaImage data file, a glTF buffer or image, an OBJ
/// material library or texture, a PLY texture, a VTK piece) may be read from. A file from
/// elsewhere is a file like any other, and a hostile one would otherwise read (and render) what
/// its reader may read: `data file: ../../../etc/shadow`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum References {
    /// The referring file's folder and the folders below it, links resolved (default).
    #[default]
    WithinFolder,
    /// Anywhere the user may read (`--references-anywhere`).
    Anywhere,
}

/// The file that `name`, written in the file `referrer`, names: relative names are resolved
/// against `referrer`'s folder, and with [`References::WithinFolder`] the file (links followed)
/// must lie in that folder or below it. A file that does not exist is returned as it is named,
/// for its reader to report.
pub(crate) fn referenced_file(referrer: &Path, name: &Path, references: References) -> Result<PathBuf, String> {
    let file = folder_of(referrer).join(name);
    check_reference(referrer, &file, references).map_err(|()| outside(referrer, name.display()))?;
    Ok(file)
}

/// The folder `path` is in (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() => folder,
        _ => Path::new("."),
    }
}

/// Whether `references` allows `referrer` to read `file` (a path as it will be opened): a file
/// that does not exist is allowed, for its reader to report.
pub(crate) fn check_reference(referrer: &Path, file: &Path, references: References) -> Result<(), ()> {
    if references == References::Anywhere {
        return Ok(());
    }
    let Ok(canonical_file) = file.canonicalize() else {
        return Ok(());
    };
    match folder_of(referrer).canonicalize() {
        Ok(canonical_folder) if canonical_file.starts_with(&canonical_folder) => Ok(()),
        _ => Err(()),
    }
}

/// The refusal of a reference `name` outside `referrer`'s folder.
pub(crate) fn outside(referrer: &Path, name: impl std::fmt::Display) -> String {
    format!(
        "'{name}' is outside the folder of {} (files are read from a file's folder and below; \
            --references-anywhere allows others)",
        referrer.display()
    )
}

/// Formats ssrao reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Protein Data Bank.
    Pdb,
    /// mmCIF / PDBx.
    Mmcif,
    /// PQR (PDB-like with charge and radius columns).
    Pqr,
    /// XYZ (an atom count, a comment, then `element x y z` per atom).
    Xyz,
    /// GROMACS coordinates.
    Gro,
    /// MDL molfile or SD file (V2000 or V3000).
    Sdf,
    /// Tripos MOL2.
    Mol2,
    /// LAMMPS dump (text): particles as spheres.
    LammpsDump,
    /// A text list of points (`.pts`, `.csv`): spheres.
    PointList,
    /// Wavefront OBJ (+ MTL).
    Obj,
    /// Stanford PLY, ASCII or binary.
    Ply,
    /// STL, ASCII or binary.
    Stl,
    /// Object File Format.
    Off,
    /// glTF 2.0, JSON or binary (GLB).
    Gltf,
    /// NIfTI-1 volume.
    Nifti,
    /// INRIMAGE-4 volume.
    Inr,
    /// Raw voxels with a sidecar header (`FILE.raw.txt`).
    Raw,
    /// NRRD volume (`.nrrd`, or a `.nhdr` header naming its data file).
    Nrrd,
    /// MetaImage volume (`.mha`, or a `.mhd` header naming its data file).
    MetaImage,
    /// Legacy VTK file (`.vtk`): image data, poly data or an unstructured grid.
    VtkLegacy,
    /// TIFF stack (ImageJ hyperstack, OME-TIFF, plain multi-page).
    Tiff,
    /// DICOM: a series of slices (a directory, or one file of it) or a multi-frame file.
    Dicom,
    /// VTK XML file: `.vti` image data, `.vtp` poly data, `.vtu` unstructured grid, and their
    /// parallel forms (`.pvti`, `.pvtp`, `.pvtu`).
    VtkXml,
}

/// What stands at `path` when it exists and is not a regular file (following links): "a FIFO",
/// "a device", "a directory", "a socket". Data is read from regular files only: a FIFO would
/// block, and a device such as `/dev/zero` would never end.
pub fn not_a_regular_file(path: &Path) -> Option<&'static str> {
    let file_type = std::fs::metadata(path).ok()?.file_type();
    if file_type.is_file() {
        return None;
    }
    if file_type.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return Some("a FIFO");
        }
        if file_type.is_socket() {
            return Some("a socket");
        }
        if file_type.is_block_device() || file_type.is_char_device() {
            return Some("a device");
        }
    }
    Some("not a regular file")
}

/// Reads a whole regular file (see [`not_a_regular_file`]).
pub(crate) fn read_regular(path: &Path) -> Result<Vec<u8>, LoadError> {
    if let Some(kind) = not_a_regular_file(path) {
        return Err(LoadError::new(
            path,
            format!("is {kind}: data is read from regular files only"),
        ));
    }
    std::fs::read(path).map_err(|e| LoadError::new(path, format!("cannot read: {e}")))
}

/// Reads a whole regular file, decompressing gzip (by magic number, whatever the name), as the
/// loaders do.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, LoadError> {
    let raw = read_regular(path)?;
    if raw.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&raw[..])
            .read_to_end(&mut out)
            .map_err(|e| LoadError::new(path, format!("corrupt gzip data: {e}")))?;
        Ok(out)
    } else {
        Ok(raw)
    }
}

/// Every extension ssrao reads, with its format (a trailing `.gz` aside): [`detect_format`]
/// and the refusal of an unknown one both read this table, so the message lists them all.
const EXTENSIONS: &[(&str, Format)] = &[
    ("pdb", Format::Pdb),
    ("ent", Format::Pdb),
    ("pdb1", Format::Pdb),
    ("cif", Format::Mmcif),
    ("mmcif", Format::Mmcif),
    ("pqr", Format::Pqr),
    ("xyz", Format::Xyz),
    ("gro", Format::Gro),
    ("sdf", Format::Sdf),
    ("sd", Format::Sdf),
    ("mol", Format::Sdf),
    ("mol2", Format::Mol2),
    ("lammpstrj", Format::LammpsDump),
    ("dump", Format::LammpsDump),
    ("pts", Format::PointList),
    ("csv", Format::PointList),
    ("obj", Format::Obj),
    ("ply", Format::Ply),
    ("stl", Format::Stl),
    ("off", Format::Off),
    ("gltf", Format::Gltf),
    ("glb", Format::Gltf),
    ("nii", Format::Nifti),
    ("hdr", Format::Nifti),
    ("inr", Format::Inr),
    ("raw", Format::Raw),
    ("nrrd", Format::Nrrd),
    ("nhdr", Format::Nrrd),
    ("mha", Format::MetaImage),
    ("mhd", Format::MetaImage),
    ("vtk", Format::VtkLegacy),
    ("dcm", Format::Dicom),
    ("dicom", Format::Dicom),
    ("tif", Format::Tiff),
    ("tiff", Format::Tiff),
    ("vti", Format::VtkXml),
    ("vtp", Format::VtkXml),
    ("vtu", Format::VtkXml),
    ("pvti", Format::VtkXml),
    ("pvtp", Format::VtkXml),
    ("pvtu", Format::VtkXml),
];

/// The format of `path` from its extension (ignoring `.gz`), else from `content`.
pub fn detect_format(path: &Path, content: &[u8]) -> Option<Format> {
    let name = path.file_name()?.to_string_lossy().to_lowercase();
    let name = name.strip_suffix(".gz").unwrap_or(&name);
    let ext = name.rsplit_once('.').map(|(_, e)| e).unwrap_or("");
    let by_ext = EXTENSIONS
        .iter()
        .find(|(extension, _)| *extension == ext)
        .map(|&(_, format)| format);
    by_ext.or_else(|| {
        let head = String::from_utf8_lossy(&content[..content.len().min(512)]);
        let first = head.trim_start();
        if dicom::is_dicom(content) {
            Some(Format::Dicom)
        } else if tiff::is_tiff(content) {
            Some(Format::Tiff)
        } else if content.starts_with(b"#INRIMAGE-4#") {
            Some(Format::Inr)
        } else if content.starts_with(b"# vtk DataFile") {
            Some(Format::VtkLegacy)
        } else if first.starts_with("<?xml") && head.contains("<VTKFile") {
            Some(Format::VtkXml)
        } else if content.starts_with(b"NRRD000") {
            Some(Format::Nrrd)
        } else if first.starts_with("ObjectType = Image") || first.starts_with("NDims = ") {
            Some(Format::MetaImage)
        } else if (content.len() >= 348 && &content[344..347] == b"n+1") || volume::is_nifti2(content) {
            Some(Format::Nifti)
        } else if content.starts_with(b"glTF") {
            Some(Format::Gltf)
        } else if first.starts_with("ply") {
            Some(Format::Ply)
        } else if first.starts_with("solid") {
            Some(Format::Stl)
        } else if first.starts_with("OFF") || first.starts_with("COFF") || first.starts_with("NOFF") {
            Some(Format::Off)
        } else if first.starts_with("ITEM: TIMESTEP") {
            Some(Format::LammpsDump)
        } else if first.starts_with("@<TRIPOS>") {
            Some(Format::Mol2)
        } else if head
            .lines()
            .nth(3)
            .is_some_and(|l| l.contains("V2000") || l.contains("V3000"))
        {
            Some(Format::Sdf)
        } else if first.starts_with("data_") {
            Some(Format::Mmcif)
        } else if ["HEADER", "ATOM  ", "HETATM", "REMARK", "CRYST1", "MODEL "]
            .iter()
            .any(|k| first.starts_with(k))
        {
            Some(Format::Pdb)
        } else {
            None
        }
    })
}

/// `scene` named to say it shows the first of the file's `count` items (`what`: "volume" of a
/// series, "molecule" of an SD file), where there are several.
pub(crate) fn first_of(mut scene: Scene, count: u64, what: &str) -> Scene {
    if count > 1 {
        scene.name = format!("{} ({what} 1 of {count})", scene.name);
    }
    scene
}

/// The bounding radii ssrao renders, in the file's units. The pipeline is in 32-bit floats,
/// where products of three lengths (the ray caster's triangle test) leave the normal range
/// outside these; within them a scene gives the same AO in any units (tested from 1e-11 to
/// 1e13 times a mesh's own).
pub const EXTENT_RANGE: std::ops::RangeInclusive<f64> = 1e-12..=1e13;

/// Refuses a scene too small or too large for 32-bit floats, which would render wrong rather
/// than fail.
fn check_extent(path: &Path, scene: &Scene) -> Result<(), LoadError> {
    let Some((min, max)) = scene.bounds() else {
        return Ok(());
    };
    // Half the box's diagonal, in f64 (in f32 it underflows where the check matters).
    let radius = ((max.as_dvec3() - min.as_dvec3()) * 0.5).length();
    if EXTENT_RANGE.contains(&radius) {
        return Ok(());
    }
    Err(LoadError::new(
        path,
        format!(
            "the scene is {radius:.2e} of the file's units in radius; ssrao renders radii from {:e} to {:e} \
             (32-bit floats): scale the coordinates into that range",
            EXTENT_RANGE.start(),
            EXTENT_RANGE.end()
        ),
    ))
}

/// Loads a file into a scene.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, LoadError> {
    // A directory is a DICOM series.
    if path.is_dir() {
        return load_as(path, &[], Some(Format::Dicom), options);
    }
    let bytes = read_bytes(path)?;
    load_bytes(path, &bytes, options)
}

/// Loads a scene from `bytes`, the contents of the file `path` as read (gunzipped): the format
/// from the name and the contents, and the files it names (data files, materials, textures,
/// pieces) beside `path`. What [`load`] does after reading; the fuzz targets call it. A DICOM
/// file is read from `path` itself.
pub fn load_bytes(path: &Path, bytes: &[u8], options: &LoadOptions) -> Result<Scene, LoadError> {
    load_as(path, bytes, detect_format(path, bytes), options)
}

fn load_as(path: &Path, bytes: &[u8], format: Option<Format>, options: &LoadOptions) -> Result<Scene, LoadError> {
    let format = format.ok_or_else(|| {
        let extensions: Vec<String> = EXTENSIONS
            .iter()
            .map(|(extension, _)| format!(".{extension}"))
            .collect();
        LoadError::new(
            path,
            format!(
                "unknown file format: ssrao reads {} (a .raw with a .raw.txt header beside it), a \
                 DICOM directory, and any of them gzipped (.gz)",
                extensions.join(" ")
            ),
        )
    })?;
    let mut scene = match format {
        Format::Pdb | Format::Mmcif => guarded(path, "pdbtbx", || {
            molecule::load_pdbtbx(path, bytes, format == Format::Mmcif, &options.molecule)
        })?,
        Format::Pqr => molecule::load_pqr(path, bytes, &options.molecule)?,
        Format::PointList => {
            let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "the point list is not text"))?;
            points::load_point_list(path, text, options.mesh.point_radius, options.mesh.color)?
        }
        Format::LammpsDump => {
            let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "LAMMPS dump is not text"))?;
            points::load_lammps_dump(path, text, options.mesh.point_radius)?
        }
        Format::Xyz => match std::str::from_utf8(bytes) {
            Ok(text) if points::is_point_list(text) => {
                points::load_point_list(path, text, options.mesh.point_radius, options.mesh.color)?
            }
            _ => molecule::load_xyz(path, bytes, &options.molecule)?,
        },
        Format::Gro => molecule::load_gro(path, bytes, &options.molecule)?,
        Format::Sdf => small_molecule::load_sdf(path, bytes, &options.molecule)?,
        Format::Mol2 => small_molecule::load_mol2(path, bytes, &options.molecule)?,
        Format::Obj => guarded(path, "tobj", || {
            mesh::load_obj(path, bytes, &options.mesh, options.references)
        })?,
        Format::Ply => guarded(path, "ply-rs-bw", || {
            mesh::load_ply(path, bytes, &options.mesh, options.references)
        })?,
        Format::Stl => guarded(path, "stl_io", || mesh::load_stl(path, bytes, &options.mesh))?,
        Format::Off => mesh::load_off(path, bytes, &options.mesh)?,
        Format::Gltf => guarded(path, "gltf", || {
            mesh::load_gltf(path, bytes, &options.mesh, options.references)
        })?,
        Format::Nifti if volume::is_nifti2(bytes) => volume::load_nifti2(path, bytes, &options.volume)?,
        Format::Nifti => guarded(path, "nifti", || volume::load_nifti(path, bytes, &options.volume))?,
        Format::Inr => volume::load_inr(path, bytes, &options.volume)?,
        Format::Raw => volume::load_raw(path, bytes, &options.volume)?,
        Format::Nrrd => nrrd::load_nrrd(path, bytes, &options.volume, options.references)?,
        Format::MetaImage => metaimage::load_metaimage(path, bytes, &options.volume, options.references)?,
        Format::Dicom => guarded(path, "dicom-rs", || dicom::load_dicom(path, &options.volume))?,
        Format::Tiff => guarded(path, "tiff", || tiff::load_tiff(path, bytes, &options.volume))?,
        Format::VtkLegacy | Format::VtkXml => guarded(path, "vtkio", || {
            vtk::load_vtk(
                path,
                bytes,
                format == Format::VtkLegacy,
                &options.mesh,
                &options.volume,
                options.references,
            )
        })?,
    };
    let Some((min, max)) = scene.bounds() else {
        return Err(LoadError::new(
            path,
            "the file holds no geometry (no atom, point or voxel, and no face of non-zero area)",
        ));
    };
    // Loaders that read f64 have recentred already; for the others (f32 formats: STL, glTF)
    // this keeps the precision the file has through the camera and G-buffer arithmetic.
    let shift = common::far_offset([min.as_dvec3(), max.as_dvec3()]);
    if shift != DVec3::ZERO {
        scene.recentre(shift);
    }
    let values_finite = scene
        .spheres
        .iter()
        .all(|s| s.center.is_finite() && s.radius.is_finite())
        && scene.meshes.iter().all(|m| m.positions.iter().all(|p| p.is_finite()));
    if !values_finite {
        return Err(LoadError::new(path, "the file holds non-finite coordinates"));
    }
    check_extent(path, &scene)?;
    if let Some(far) = far_points(&scene) {
        scene.warnings.push(format!(
            "{} of {} points lie far from the rest (up to {:.3e} from their centre, {:.0} times \
             their radius); the view frames the rest",
            far.count,
            far.of,
            far.distance,
            far.distance / far.bulk.1
        ));
        scene.bulk = Some(far.bulk);
    }
    Ok(scene)
}

/// A few points far from the rest of a scene's, and the bounding sphere of the rest.
struct FarPoints {
    count: usize,
    of: usize,
    /// The farthest point's distance from the rest's centre.
    distance: f32,
    bulk: (Vec3, f32),
}

/// The points (atoms, bond ends, vertices) that lie more than [`FAR_SPANS`] interquartile spans
/// (the largest axis's) outside the quartiles, where they are one, or at most one in a thousand, and the
/// rest's bounding sphere is under a quarter of the whole one; `None` otherwise. Quartiles
/// because they ignore the outliers they are to find; a wide margin because real distributions
/// end within about 2.5 spans (a Gaussian at 4 sigma) and only a stray point lies dozens away.
fn far_points(scene: &Scene) -> Option<FarPoints> {
    let points: Vec<(Vec3, f32)> = scene
        .spheres
        .iter()
        .map(|s| (s.center, s.radius))
        .chain(scene.cylinders.iter().flat_map(|c| [(c.a, c.radius), (c.b, c.radius)]))
        .chain(scene.meshes.iter().flat_map(|m| m.positions.iter().map(|&p| (p, 0.0))))
        .collect();
    if points.len() < 8 || !scene.volumes.is_empty() || !scene.boxes.is_empty() {
        return None;
    }
    // Quartiles of a strided sample of at most 2^20 points: exact enough, and bounded in time.
    let stride = points.len().div_ceil(1 << 20);
    let quartiles = |axis: usize| {
        let mut values: Vec<f32> = points.iter().step_by(stride).map(|(p, _)| p[axis]).collect();
        let n = values.len();
        let (_, &mut q1, _) = values.select_nth_unstable_by(n / 4, f32::total_cmp);
        let (_, &mut q3, _) = values.select_nth_unstable_by(3 * n / 4, f32::total_cmp);
        (q1, q3)
    };
    let [(x1, x3), (y1, y3), (z1, z3)] = [0, 1, 2].map(quartiles);
    let (q1, q3) = (Vec3::new(x1, y1, z1), Vec3::new(x3, y3, z3));
    let span = (q3 - q1).max_element();
    if span <= 0.0 {
        return None;
    }
    let (low, high) = (q1 - FAR_SPANS * span, q3 + FAR_SPANS * span);
    let near = |p: Vec3| p.cmpge(low).all() && p.cmple(high).all();
    let count = points.iter().filter(|(p, _)| !near(*p)).count();
    if count == 0 || count > (points.len() / 1000).max(1) {
        return None;
    }
    let (min, max) = points
        .iter()
        .filter(|(p, _)| near(*p))
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(min, max), &(p, r)| {
            (min.min(p - r), max.max(p + r))
        });
    let center = (min + max) * 0.5;
    let radius = points
        .iter()
        .filter(|(p, _)| near(*p))
        .fold(0f32, |r, &(p, radius)| r.max(center.distance(p) + radius))
        .max(f32::MIN_POSITIVE);
    let (_, whole) = scene.bounding_sphere()?;
    if whole < 4.0 * radius {
        return None;
    }
    let distance = points
        .iter()
        .filter(|(p, _)| !near(*p))
        .fold(0f32, |d, &(p, _)| d.max(center.distance(p)));
    Some(FarPoints {
        count,
        of: points.len(),
        distance,
        bulk: (center, radius),
    })
}

/// How many interquartile spans outside the quartiles a point is far from the rest.
const FAR_SPANS: f32 = 20.0;
