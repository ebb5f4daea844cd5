//! Counts and sizes a file's header claims are checked before anything is allocated: against the
//! bytes the file holds, where each record needs some, and against the memory budget for volumes.
//! Each case once allocated what it claimed (up to petabytes: an abort) or wrapped to a wrong
//! size (an index out of bounds).

mod common;

use common::expect_error;
use ssrao_scene::load::VolumeOptions;
use ssrao_scene::{load, LoadOptions};
use std::io::Write;

#[test]
fn record_counts_beyond_what_the_file_holds_end_in_a_clean_error() {
    // 1e9 vertices (24 GB reserved) in a file of one.
    expect_error("many.off", b"OFF\n1000000000 1 0\n0 0 0\n", "file ends");
    // 1e15 bonds after one atom: a capacity overflow.
    let sdf = "water\n  ssrao\n\n  1 1000000000000000  0  0  0  0            999 V2000\n    \
               0.0000    0.0000    0.0000 O   0  0  0  0  0  0  0  0  0  0  0  0\nM  END\n$$$$\n";
    expect_error("bonds.sdf", sdf.as_bytes(), "bonds");
    // A LAMMPS dump of 1e15 atoms that holds one.
    let dump = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1000000000000000\nITEM: BOX BOUNDS pp pp pp\n\
                0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n1 1 0.5 0.5 0.5\n";
    expect_error("atoms.lammpstrj", dump.as_bytes(), "ends after 1 of its");
}

#[test]
fn volumes_larger_than_the_memory_budget_are_refused_with_their_size() {
    // VTK legacy structured points of 1e15 voxels.
    let vtk = "# vtk DataFile Version 3.0\nhuge\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 100000 100000 \
               100000\nSPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 2\nSCALARS v float 1\n\
               LOOKUP_TABLE default\n0 1\n";
    expect_error("huge.vtk", vtk.as_bytes(), "would need");
    // NRRD sizes whose product wraps to 0 in 64 bits (once an index out of bounds).
    let nrrd = "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 65536 65536 65536 65536\nencoding: raw\n\n\0\0\0\0";
    expect_error("wraps.nrrd", nrrd.as_bytes(), "would need more than 16 EiB");
    // A MetaImage of 1e12 voxels.
    let mha = "ObjectType = Image\nNDims = 3\nDimSize = 10000 10000 10000\nElementType = MET_UCHAR\n\
               ElementDataFile = LOCAL\n\0\0\0\0";
    expect_error("huge.mha", mha.as_bytes(), "would need");
    // A NIfTI-1 header that claims 32767^3 voxels.
    let nifti = common::nifti1_uint8([32767; 3], 0.0, &[]);
    expect_error("huge.nii", &nifti, "would need");
}

#[test]
fn the_budget_is_the_callers_to_set() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ball.nrrd");
    let mut bytes = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\nencoding: raw\n\n".to_vec();
    bytes.extend((0..16 * 16 * 16).map(|i: usize| {
        let (x, y, z) = (i % 16, i / 16 % 16, i / 256);
        let r2 = [x, y, z].iter().map(|&c| (c as f32 - 7.5).powi(2)).sum::<f32>();
        if r2 < 36.0 {
            200u8
        } else {
            0
        }
    }));
    std::fs::write(&path, &bytes).unwrap();
    let with = |max_memory: u64| LoadOptions {
        volume: VolumeOptions {
            max_memory: Some(max_memory),
            ..Default::default()
        },
        ..Default::default()
    };
    // 4096 voxels need 48 KiB.
    assert!(load(&path, &with(48 << 10)).is_ok());
    let error = load(&path, &with(40 << 10)).unwrap_err().to_string();
    assert!(error.contains("16 x 16 x 16 voxels"), "{error}");
}

#[test]
fn compressed_voxels_inflate_no_further_than_the_header_declares() {
    // 256 MB of zeros behind a header of 4 x 4 x 4 voxels: once inflated whole (a gzip bomb).
    let mut gzip = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..256 {
        gzip.write_all(&zeros).unwrap();
    }
    let mut bytes = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n\n".to_vec();
    bytes.extend(gzip.finish().unwrap());
    let start = std::time::Instant::now();
    // All zeros: no isosurface, but the refusal comes after 64 bytes, not 256 MB.
    expect_error("bomb.nrrd", &bytes, "constant");
    assert!(start.elapsed().as_secs_f32() < 5.0, "inflated the whole body");
}
