//! Triangle meshes, one file per format over a shared builder ([`build`]): OBJ with MTL (tobj),
//! PLY (ply-rs-bw), STL (stl_io), OFF, glTF/GLB (gltf, node transforms applied). Polygons are
//! triangulated as fans; files without normals get angle-weighted smooth normals that respect a
//! crease angle.

pub(crate) mod build;
mod gltf;
mod obj;
mod off;
mod ply;
mod stl;

pub use build::{smooth_normals, MeshOptions};
pub(super) use gltf::load_gltf;
pub(super) use obj::load_obj;
pub(super) use off::load_off;
pub(super) use ply::load_ply;
pub(super) use stl::load_stl;
