//! Volume loaders (DICOM, NIfTI, NRRD, MetaImage, TIFF, VTK, INR, raw) on real files: voxels,
//! spacing, orientation, isovalues.

mod common;

use common::*;
use ssrao_scene::{load, LoadOptions, Scene};

#[test]
fn volumes_load_with_dimensions_spacing_and_a_histogram_isovalue() {
    if let Some(p) = shared_data("volumes/skull_2.9.inr") {
        let scene = load_default(&p);
        let v = &scene.volumes[0];
        assert_eq!(v.dims, [64, 64, 64]);
        assert!((v.spacing - glam::Vec3::new(3.94305, 3.94305, 3.65079)).length() < 1e-5);
        assert!(v.iso > v.data.iter().cloned().fold(f32::INFINITY, f32::min));
        let bytes = std::fs::read(&p).unwrap();
        expect_error("truncated.inr", &bytes[..bytes.len() / 2], "truncated");
        let options = LoadOptions {
            volume: ssrao_scene::load::VolumeOptions {
                iso: Some(2.9),
                ..Default::default()
            },
            ..Default::default()
        };
        assert_eq!(load(&p, &options).unwrap().volumes[0].iso, 2.9);
        // An isovalue no voxel reaches (or every voxel does) draws nothing: an error, not an
        // empty picture.
        for iso in [1e6f32, -1e6] {
            let options = LoadOptions {
                volume: ssrao_scene::load::VolumeOptions {
                    iso: Some(iso),
                    ..Default::default()
                },
                ..Default::default()
            };
            let Err(error) = load(&p, &options) else {
                panic!("isovalue {iso}: loaded a volume with no surface");
            };
            let error = error.to_string();
            assert!(
                error.contains("skull_2.9.inr") && error.contains("outside the volume's values"),
                "{error}"
            );
        }
    }
    if let Some(p) = shared_data("volumes/itk_T1UCharRaw.nii.gz") {
        let v = load_default(&p).volumes.remove(0);
        // Stored coronal (its sform: j superior, k anterior): turned onto RAS, 128 x 62 x 128.
        assert_eq!(v.dims, [128, 62, 128]);
        assert_eq!(v.spacing, glam::Vec3::new(2.0, 3.0, 2.0));
        let max = v.data.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        assert!(max <= 255.0 && v.iso > 0.0 && v.iso < max);
        // Its first coronal slice cuts through the face: the first view is not the front one,
        // which looked into that cut, but a side (it sees a third of the cut the front did).
        let scene = load_default(&p);
        match scene.view {
            ssrao_scene::ViewHint::Framing { direction, .. } => {
                assert!(direction.x.abs() > 0.9 && direction.y.abs() < 0.5, "{direction}")
            }
            other => panic!("{other:?}"),
        }
    }
    expect_error("header.inr", b"#INRIMAGE-4#{\nXDIM=4\nYDIM=four\nZDIM=4\n##}\n", "YDIM");
    expect_error("bad.nii", &[0u8; 400], "NIfTI");
}

#[test]
fn otsu_separates_two_populations() {
    let mut values: Vec<f32> = (0..1000).map(|i| (i % 10) as f32 * 0.1).collect();
    values.extend((0..1000).map(|i| 10.0 + (i % 10) as f32 * 0.1));
    let t = ssrao_scene::load::otsu_threshold(&values).unwrap();
    assert!(t > 0.9 && t < 10.0, "{t}");
    assert!(ssrao_scene::load::otsu_threshold(&[1.0; 10]).is_none());
    // Ranges too small or too large for an f32 scale (255 / 1e-38 is infinite; 3e38 - -3e38 is):
    // once an index past the histogram's end, or an infinite threshold.
    for (low, high) in [(0.0, 1e-38), (1e-45, 1e-44), (-3e38, 3e38), (0.0, f32::MAX)] {
        let mask: Vec<f32> = (0..1000).map(|i| if i % 7 == 0 { high } else { low }).collect();
        let t = ssrao_scene::load::otsu_threshold(&mask).unwrap();
        assert!(t > low && t < high, "{t} for {low}/{high}");
    }
    // A binary mask (and a 0/255 one): half-way between its two values, where the trilinear
    // surface of a one-voxel step lies half-way between the voxels, not on the outer ones.
    for (low, high) in [(0.0, 1.0), (0.0, 255.0), (-500.0, 500.0)] {
        let mask: Vec<f32> = (0..1000).map(|i| if i % 7 == 0 { high } else { low }).collect();
        let t = ssrao_scene::load::otsu_threshold(&mask).unwrap();
        let middle = (low + high) / 2.0;
        assert!((t - middle).abs() <= (high - low) / 255.0, "{t} for {low}/{high}");
    }
}

/// A 16^3 volume: background noise in 0..0.1 with a 4^3 block of 10 in one corner (64 voxels).
fn block_in_noise() -> Vec<f32> {
    (0..4096)
        .map(|i: usize| {
            let (x, y, z) = (i % 16, i / 16 % 16, i / 256);
            if x < 4 && y < 4 && z < 4 {
                10.0
            } else {
                (i * 7919 % 100) as f32 * 0.001
            }
        })
        .collect()
}

#[test]
fn the_automatic_isovalue_leaves_out_a_few_outlying_voxels() {
    use ssrao_scene::load::{automatic_isovalue, otsu_threshold};
    let clean = block_in_noise();
    let expected = automatic_isovalue(&clean).unwrap();
    assert!(expected > 0.1 && expected < 10.0, "{expected}");
    // One hot voxel, one cold one, and both: plain Otsu puts the surface round the outlier (or
    // round the whole box); the automatic isovalue still separates the block from the noise.
    for outliers in [
        vec![(100, 1e30)],
        vec![(200, -1e30)],
        vec![(100, 3e6), (300, -7e5), (500, 1e30)],
    ] {
        let mut values = clean.clone();
        for &(index, value) in &outliers {
            values[index] = value;
        }
        let plain = otsu_threshold(&values).unwrap();
        assert!(!(plain > 0.1 && plain < 10.0), "plain Otsu {plain} was not fooled");
        let iso = automatic_isovalue(&values).unwrap();
        assert!(iso > 0.1 && iso < 10.0, "{iso} with {outliers:?}");
    }
    // A block of 8 voxels is an object, not an outlier.
    let mut small = vec![0.0f32; 4096];
    for i in [0, 1, 16, 17, 256, 257, 272, 273] {
        small[i] = 1.0;
    }
    let iso = automatic_isovalue(&small).unwrap();
    assert!(iso > 0.0 && iso < 1.0, "{iso}");
}

#[test]
fn nan_and_infinite_voxels_take_their_neighbours_mean_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("holes.nrrd");
    let mut values = block_in_noise();
    for (k, v) in values.iter_mut().enumerate().filter(|(k, _)| k % 97 == 5) {
        *v = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][k % 3];
    }
    // One inside the block (all its neighbours 10), and a corner whose neighbours are NaN too.
    values[1 + 16 + 256] = f32::NAN;
    for corner in [4095, 4094, 4095 - 16, 4095 - 256] {
        values[corner] = f32::NAN;
    }
    let mut bytes = b"NRRD0004\ntype: float\ndimension: 3\nsizes: 16 16 16\nencoding: raw\nendian: little\n\n".to_vec();
    bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    std::fs::write(&path, bytes).unwrap();
    let scene = load_default(&path);
    let volume = &scene.volumes[0];
    assert!(volume.data.iter().all(|v| v.is_finite()));
    assert_eq!(volume.data[1 + 16 + 256], 10.0);
    let lowest = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f32::INFINITY, f32::min);
    assert_eq!(volume.data[4095], lowest);
    assert!(volume.iso > 0.1 && volume.iso < 10.0, "{}", volume.iso);
    let holes = values.iter().filter(|v| !v.is_finite()).count();
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    assert!(
        scene.warnings[0].starts_with(&format!("{holes} of 4096 voxels are NaN or infinite")),
        "{:?}",
        scene.warnings
    );
    // A volume of nothing but NaN has no surface: an error, not a blank image.
    let nothing = dir.path().join("nothing.nrrd");
    let mut bytes = b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nendian: little\n\n".to_vec();
    bytes.extend((0..8).flat_map(|_| f32::NAN.to_le_bytes()));
    std::fs::write(&nothing, bytes).unwrap();
    let error = ssrao_scene::load(&nothing, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(error.contains("every voxel is NaN or infinite"), "{error}");
}

#[test]
fn an_isovalue_outside_the_values_is_refused_with_readable_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiny.nrrd");
    let mut bytes = b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nendian: little\n\n".to_vec();
    bytes.extend((0..8).flat_map(|i| if i == 0 { 2.1714552e-13f32 } else { 0.0 }.to_le_bytes()));
    std::fs::write(&path, bytes).unwrap();
    let options = LoadOptions {
        volume: ssrao_scene::load::VolumeOptions {
            iso: Some(1000.0),
            ..Default::default()
        },
        ..Default::default()
    };
    let error = load(&path, &options).unwrap_err().to_string();
    assert!(
        error.contains("isovalue 1000 is outside the volume's values (0 to 2.1715e-13]"),
        "{error}"
    );
}

#[test]
fn a_nifti_slope_that_overflows_f32_leaves_the_finite_voxels() {
    let dir = tempfile::tempdir().unwrap();
    // A 16^3 uint8 NIfTI-1 of two values in the block-in-noise pattern, scaled by -1e38.
    let write = |voxels: &[u8]| {
        let nifti = nifti1_uint8([16; 3], -1e38, voxels);
        let path = dir.path().join("scaled.nii");
        std::fs::write(&path, nifti).unwrap();
        ssrao_scene::load(&path, &Default::default())
    };
    let block = block_in_noise();
    // Voxels 0 and 2 scale to 0 and -2e38, both finite: the surface lies between them.
    let two: Vec<u8> = block.iter().map(|&v| if v > 1.0 { 0 } else { 2 }).collect();
    let scene = write(&two).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let iso = scene.volumes[0].iso;
    assert!(iso < 0.0 && iso > -2e38, "{iso}");
    // Voxels 0 and 255: -2.55e40 overflows to infinity; what is left is one value, and the
    // refusal says so rather than calling the volume constant.
    let wide: Vec<u8> = block.iter().map(|&v| if v > 1.0 { 255 } else { 0 }).collect();
    let error = write(&wide).unwrap_err().to_string();
    assert!(error.contains("finite voxels all hold one value"), "{error}");
}

#[test]
fn raw_volume_with_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    // An 8^3 int16 big-endian ball behind a 16-byte header.
    let mut bytes = vec![0u8; 16];
    for k in 0..8 {
        for j in 0..8 {
            for i in 0..8 {
                let d = ((i as f32 - 3.5).powi(2) + (j as f32 - 3.5).powi(2) + (k as f32 - 3.5).powi(2)).sqrt();
                bytes.extend(((100.0 - 20.0 * d) as i16).to_be_bytes());
            }
        }
    }
    let raw = dir.path().join("ball.raw");
    std::fs::write(&raw, &bytes).unwrap();
    let sidecar = ssrao_scene::load::raw_sidecar_path(&raw);
    std::fs::write(
        &sidecar,
        "# test\ndims = 8 8 8\ntype = int16\nendian = big\noffset = 16\nspacing = 0.5 0.5 1\n",
    )
    .unwrap();
    let scene = load_default(&raw);
    let v = &scene.volumes[0];
    assert_eq!((v.dims, v.spacing), ([8, 8, 8], glam::Vec3::new(0.5, 0.5, 1.0)));
    assert_eq!(
        v.voxel(0, 0, 0),
        (100.0 - 20.0 * (3.0f32 * 3.5 * 3.5).sqrt()) as i16 as f32
    );
    std::fs::write(&sidecar, "dims = 8 8\ntype = int16\n").unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        error.contains("ball.raw.txt:1") && error.contains("expected 3 numbers"),
        "{error}"
    );
    std::fs::write(&sidecar, "dims = 8 8 9\ntype = int16\n").unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(error.contains("ball.raw") && error.contains("truncated"), "{error}");
    // An offset past any file (once an index out of bounds: it saturated, then wrapped), and a
    // spacing whose volume is too small for f32 arithmetic: refused for what they are.
    std::fs::write(&sidecar, "dims = 8 8 8\ntype = int16\noffset = 1e300\n").unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        error.contains("ball.raw.txt") && error.contains("offset = 1e300 is past the end"),
        "{error}"
    );
    std::fs::write(
        &sidecar,
        "dims = 8 8 8\ntype = int16\noffset = 16\nspacing = 1e-45 1e-45 1e-45\n",
    )
    .unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        error.contains("ball.raw") && error.contains("renders radii from"),
        "{error}"
    );
    std::fs::remove_file(&sidecar).unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(error.contains("sidecar"), "{error}");
}

/// NIfTI-2 (read by ssrao itself) and a NIfTI-1 time series: the first volume, scaled, with
/// the values NiBabel 5.5 reads from the same files (`get_fdata()[..., 0]`). Both files' first
/// axis runs to the patient's left (sform x -2; qform of the series), so NiBabel's voxel
/// `(i, j, k)` is at `(nx - 1 - i, j, k)` once the volume is turned onto RAS.
#[test]
fn four_dimensional_nifti_1_and_nifti_2_show_their_first_volume() {
    let scene = load_default(&repo_data("volumes/example_nifti2.nii.gz"));
    assert_eq!(scene.name, "example_nifti2.nii.gz (volume 1 of 2)");
    let v = &scene.volumes[0];
    assert_eq!(v.dims, [32, 20, 12]);
    assert!(
        (v.spacing - glam::Vec3::new(2.0, 2.0, 2.2)).length() < 1e-5,
        "{:?}",
        v.spacing
    );
    assert_eq!((v.voxel(31, 0, 0), v.voxel(31 - 5, 7, 2)), (424.0, 405.0));
    assert_eq!(v.data.iter().map(|&x| x as f64).sum::<f64>(), 3461748.0);

    let scene = load_default(&repo_data("volumes/functional.nii.gz"));
    assert_eq!(scene.name, "functional.nii.gz (volume 1 of 20)");
    let v = &scene.volumes[0];
    assert_eq!((v.dims, v.spacing), ([17, 21, 3], glam::Vec3::new(4.0, 4.0, 8.0)));
    // Slope 0.0754, intercept 3100.76 applied.
    assert!((v.voxel(16, 0, 0) - 4004.137).abs() < 1e-3, "{}", v.voxel(16, 0, 0));
    assert!(
        (v.voxel(16 - 5, 7, 2) - 3704.093).abs() < 1e-3,
        "{}",
        v.voxel(16 - 5, 7, 2)
    );
    let sum = v.data.iter().map(|&x| x as f64).sum::<f64>();
    assert!((sum - 3883746.55).abs() < 1.0, "{sum}");
}

/// A NIfTI-2 header of a 3x3x3 volume of `datatype`, `endian` byte order, `magic` (`n+2` with
/// the voxels after it, `ni2` for a detached header), slope 2 and intercept 1.
fn nifti2_header(datatype: i16, big_endian: bool, magic: &[u8; 4]) -> Vec<u8> {
    let mut header = vec![0u8; 544];
    let mut put = |offset: usize, bytes: &[u8]| {
        let mut b = bytes.to_vec();
        if big_endian {
            b.reverse();
        }
        header[offset..offset + b.len()].copy_from_slice(&b);
    };
    put(0, &540i32.to_le_bytes());
    put(12, &datatype.to_le_bytes());
    for (i, d) in [3i64, 3, 3, 3].iter().enumerate() {
        put(16 + 8 * i, &d.to_le_bytes());
    }
    for (i, s) in [1.0f64, 0.5, 0.5, 1.5].iter().enumerate() {
        put(104 + 8 * i, &s.to_le_bytes());
    }
    put(168, &544i64.to_le_bytes());
    put(176, &2.0f64.to_le_bytes());
    put(184, &1.0f64.to_le_bytes());
    header[4..8].copy_from_slice(magic);
    header[8..12].copy_from_slice(&[0x0d, 0x0a, 0x1a, 0x0a]);
    header
}

#[test]
fn nifti_2_in_both_byte_orders_attached_and_detached() {
    let dir = tempfile::tempdir().unwrap();
    // A bright centre voxel in a dark 3x3x3 block.
    let values: Vec<f32> = (0..27).map(|i| if i == 13 { 10.0 } else { i as f32 * 0.1 }).collect();
    for big_endian in [false, true] {
        let mut bytes = nifti2_header(16, big_endian, b"n+2\0");
        for v in &values {
            bytes.extend(if big_endian { v.to_be_bytes() } else { v.to_le_bytes() });
        }
        let path = dir.path().join(format!("block-{big_endian}.nii"));
        std::fs::write(&path, &bytes).unwrap();
        let scene = load_default(&path);
        let v = &scene.volumes[0];
        assert_eq!((v.dims, v.spacing), ([3, 3, 3], glam::Vec3::new(0.5, 0.5, 1.5)));
        assert_eq!((v.voxel(1, 1, 1), v.voxel(2, 0, 0)), (21.0, 1.4));
        // Cut short: an error naming the file, not a panic.
        expect_error("short.nii", &bytes[..bytes.len() - 3], "truncated");
    }
    // A detached header (`.hdr` + `.img`) of unsigned 16-bit voxels.
    let header = dir.path().join("pair.hdr");
    std::fs::write(&header, nifti2_header(512, false, b"ni2\0")).unwrap();
    let voxels: Vec<u8> = (0..27u16)
        .flat_map(|i| (if i == 13 { 500 } else { i }).to_le_bytes())
        .collect();
    std::fs::write(dir.path().join("pair.img"), voxels).unwrap();
    assert_eq!(load_default(&header).volumes[0].voxel(1, 1, 1), 1001.0);
    // An unknown datatype (complex64) names itself.
    expect_error("complex.nii", &nifti2_header(32, false, b"n+2\0"), "datatype 32");
}

/// The committed skull volume (INRIMAGE-4, gzipped in the repository), as the INR reader loads it.
fn committed_skull() -> ssrao_scene::Volume {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skull.inr");
    std::fs::write(&path, gunzip(&repo_data("volumes/skull_2.9.inr.gz"))).unwrap();
    load_default(&path).volumes.remove(0)
}

/// The committed skull (INRIMAGE-4) at every `step`-th voxel along each axis, and its spacing
/// times `step`: what the NRRD and MetaImage copies of it hold (written by pynrrd 1.1 and
/// SimpleITK 2.5 from the same voxels).
fn skull_every(step: usize) -> (Vec<f32>, glam::Vec3) {
    let v = committed_skull();
    let mut voxels = Vec::new();
    for k in (0..v.dims[2]).step_by(step) {
        for j in (0..v.dims[1]).step_by(step) {
            for i in (0..v.dims[0]).step_by(step) {
                voxels.push(v.data[i + v.dims[0] * (j + v.dims[1] * k)]);
            }
        }
    }
    (voxels, v.spacing * step as f32)
}

#[test]
fn nrrd_and_metaimage_volumes_hold_the_voxels_their_writers_wrote() {
    let (skull32, spacing32) = skull_every(2);
    let (skull16, spacing16) = skull_every(4);
    let hundredths = |values: &[f32]| values.iter().map(|v| (v * 100.0).round()).collect::<Vec<f32>>();
    // Files in the patient's LPS space with identity directions (the usual axial order) are
    // turned onto RAS: x and y reversed.
    let turned = |values: &[f32], side: usize| -> Vec<f32> {
        (0..values.len())
            .map(|index| {
                let (i, j, k) = (index % side, index / side % side, index / (side * side));
                values[(side - 1 - i) + side * ((side - 1 - j) + side * k)]
            })
            .collect()
    };
    let cases: [(&str, usize, Vec<f32>, glam::Vec3); 5] = [
        // Big-endian float, gzip, spacing from `space directions` in LPS.
        ("skull32.nrrd", 32, turned(&skull32, 32), spacing32),
        // Detached header, int16 raw in `skull32_i16.raw`, spacing from `spacings`, no space.
        ("skull32_i16.nhdr", 32, hundredths(&skull32), spacing32),
        // Two components per voxel (kinds `vector domain domain domain`): the first is shown.
        // Directions without an anatomical space: no turn.
        ("skull16_vec.nrrd", 16, skull16.clone(), spacing16),
        // zlib-compressed int16 in the file; `TransformMatrix` the identity, in ITK's LPS.
        ("skull32.mha", 32, turned(&hundredths(&skull32), 32), spacing32),
        // float32 in `skull16.raw`.
        ("skull16.mhd", 16, turned(&skull16, 16), spacing16),
    ];
    for (name, side, expected, spacing) in cases {
        let v = load_default(&repo_data(&format!("volumes/{name}"))).volumes.remove(0);
        assert_eq!(v.dims, [side; 3], "{name}");
        assert!(
            (v.spacing - spacing).abs().max_element() < 1e-4,
            "{name}: {:?}",
            v.spacing
        );
        assert!(v.data == expected, "{name}: voxels differ");
        assert!(v.iso > 0.0, "{name}: iso {}", v.iso);
    }
    // The raw voxels of a MetaImage pair point to their header.
    expect_error_at(&repo_data("volumes/skull16.raw"), "open that header");
}

#[test]
fn nrrd_text_encodings_skips_series_and_bad_headers() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let values: Vec<String> = (0..24).map(|i| (i % 5).to_string()).collect();
    // A 2x2x2 series of three volumes, ascii, two lines to skip: the first volume is shown, its
    // spacing from `spacings` (the time axis has none).
    let text = format!(
        "NRRD0004\n# comment\ntype: unsigned char\ndimension: 4\nsizes: 2 2 2 3\nspacings: 0.5 2 3 nan\n\
         encoding: ascii\nline skip: 2\nunit:=mm\n\nskipped line\nskipped too\n{}\n",
        values.join(" ")
    );
    let v = load_default(&write("series.nrrd", text.as_bytes())).volumes.remove(0);
    assert_eq!(v.dims, [2, 2, 2]);
    assert_eq!(v.spacing, glam::Vec3::new(0.5, 2.0, 3.0));
    assert_eq!(v.data, vec![0.0, 1.0, 2.0, 3.0, 4.0, 0.0, 1.0, 2.0]);
    // Byte skip -1: the voxels are the file's last bytes, whatever precedes them.
    let mut bytes =
        b"NRRD0004\ntype: int16\ndimension: 3\nsizes: 2 2 2\nendian: big\nencoding: raw\nbyte skip: -1\n\nJUNK"
            .to_vec();
    bytes.extend((0..8i16).flat_map(|i| (i * 100 - 300).to_be_bytes()));
    let v = load_default(&write("tail.nrrd", &bytes)).volumes.remove(0);
    assert_eq!(v.data, (0..8).map(|i| (i * 100 - 300) as f32).collect::<Vec<_>>());

    let header = "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
    expect_error(
        "nosizes.nrrd",
        b"NRRD0004\ntype: float\ndimension: 3\nencoding: raw\n\n",
        "'sizes:'",
    );
    expect_error(
        "block.nrrd",
        b"NRRD0004\ntype: block\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n",
        ":2: unsupported NRRD type",
    );
    expect_error(
        "flat.nrrd",
        b"NRRD0004\ntype: float\ndimension: 2\nsizes: 4 4\nencoding: raw\n\n",
        "three spatial axes",
    );
    expect_error(
        "bzip.nrrd",
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: bzip2\n\n",
        "encoding 'bzip2'",
    );
    expect_error("short.nrrd", format!("{header}\n0123").as_bytes(), "truncated");
    expect_error(
        "gz.nrrd",
        format!("{header}\n").replace("raw", "gzip").as_bytes(),
        "gzip",
    );
    expect_error(
        "sizes.nrrd",
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 0 2\nencoding: raw\n\n",
        ":4: sizes",
    );
    // A detached header whose data file is missing names that file.
    let error = load(
        &write("lost.nhdr", format!("{header}data file: lost.raw\n").as_bytes()),
        &LoadOptions::default(),
    )
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(error.contains("lost.raw") && error.contains("lost.nhdr"), "{error}");
}

#[test]
fn metaimage_series_channels_and_bad_headers() {
    let dir = tempfile::tempdir().unwrap();
    let header = |extra: &str| {
        format!(
            "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 1.5 2\n\
            {extra}ElementType = MET_UCHAR\nElementDataFile = LOCAL\n"
        )
    };
    // Two interleaved channels: the first is shown.
    let mut bytes = header("ElementNumberOfChannels = 2\n").into_bytes();
    bytes.extend((0..16u8).map(|i| if i % 2 == 0 { i / 2 } else { 200 }));
    let path = dir.path().join("channels.mha");
    std::fs::write(&path, &bytes).unwrap();
    let v = load_default(&path).volumes.remove(0);
    assert_eq!((v.dims, v.spacing), ([2, 2, 2], glam::Vec3::new(1.0, 1.5, 2.0)));
    assert_eq!(v.data, (0..8).map(|i| i as f32).collect::<Vec<_>>());
    // A series (NDims 4, big-endian uint16): the first volume.
    let mut bytes = b"NDims = 4\nDimSize = 2 2 2 2\nElementType = MET_USHORT\n\
        BinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n"
        .to_vec();
    bytes.extend((0..16u16).flat_map(|i| (i * 1000).to_be_bytes()));
    let path = dir.path().join("series.mha");
    std::fs::write(&path, &bytes).unwrap();
    let v = load_default(&path).volumes.remove(0);
    assert_eq!(v.data, (0..8).map(|i| (i * 1000) as f32).collect::<Vec<_>>());

    expect_error(
        "flat.mha",
        b"NDims = 2\nDimSize = 4 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n",
        ":1: NDims = 2",
    );
    expect_error(
        "type.mha",
        header("").replace("MET_UCHAR", "MET_FLOAT_MATRIX").as_bytes(),
        "ElementType MET_FLOAT_MATRIX",
    );
    expect_error("list.mhd", header("").replace("LOCAL", "LIST").as_bytes(), "not a list");
    expect_error("short.mha", format!("{}abc", header("")).as_bytes(), "truncated");
    expect_error(
        "zlib.mha",
        format!("{}abcdefgh", header("CompressedData = True\n")).as_bytes(),
        "zlib",
    );
    expect_error("endless.mha", b"ObjectType = Image\nNDims = 3\n", "ElementDataFile");
    expect_error(
        "mesh.mha",
        header("").replace("Image", "Mesh").as_bytes(),
        "only images",
    );
}

/// A 20 x 16 x 12 volume whose voxel axes run posterior, inferior and to the patient's right
/// (ITK directions, spacing 1, 1.5, 2), with a block of 100s at voxels (0..3)^3: its
/// anterior-superior-left corner. Written by SimpleITK 2.5 as NIfTI (sform and qform, and a copy
/// with the sform code cleared), NRRD and MetaImage: each is turned onto the patient's RAS axes
/// alike, the block at low x (left), high y (anterior), high z (superior).
#[test]
fn oriented_volumes_are_turned_onto_the_patients_axes() {
    let names = ["marker.nii.gz", "marker_qform.nii.gz", "marker.nrrd", "marker.mha"];
    let volumes: Vec<_> = names
        .iter()
        .map(|name| load_default(&repo_data(&format!("volumes/oriented/{name}"))))
        .collect();
    for (name, scene) in names.iter().zip(&volumes) {
        let v = &scene.volumes[0];
        assert_eq!(v.dims, [12, 20, 16], "{name}");
        assert!(
            (v.spacing - glam::Vec3::new(2.0, 1.0, 1.5)).length() < 1e-6,
            "{name}: {}",
            v.spacing
        );
        assert_eq!(v.data, volumes[0].volumes[0].data, "{name}");
        // Voxel (i, j, k) of the file is at (k, 19 - i, 15 - j); values as SimpleITK reads them.
        for ((i, j, k), value) in [
            ((5, 7, 2), 3.750_910_3),
            ((19, 0, 11), 0.658_937_7),
            ((3, 15, 0), 5.694_944_4),
        ] {
            assert_eq!(v.voxel(k, 19 - i, 15 - j), value, "{name}");
        }
        let block: Vec<f32> = (0..3)
            .flat_map(|x| (17..20).flat_map(move |y| (13..16).map(move |z| (x, y, z))))
            .map(|(x, y, z)| v.voxel(x, y, z))
            .collect();
        assert!(block.iter().all(|&value| value == 100.0), "{name}");
        // An oriented scan is seen from the front (+y), but for a cut there: the block is cut
        // open by the scan's anterior, left and superior faces, so the first view turns to the
        // back (-y), which sees only the superior cut, and least of it.
        assert!(
            matches!(scene.view, ssrao_scene::ViewHint::Framing { direction, .. } if direction.y < -0.9),
            "{name}"
        );
    }
}

/// Files written by VTK 9.7 (Python): the skull at every 4th voxel as XML image data
/// (zlib, base64) and legacy binary structured points; its isosurface at 2.9 by VTK's marching
/// cubes (2,024 triangles on 1,028 points) as XML and legacy binary poly data; the tetrahedra of
/// a Delaunay ball (`.vtu`) and a 4 x 3 x 2 block of hexahedra (legacy), drawn as the boundary
/// VTK's own surface filter finds (144 triangles; 52 quads).
#[test]
fn vtk_files_load_as_volumes_and_surfaces() {
    let (skull16, spacing16) = skull_every(4);
    for name in ["skull16.vti", "skull16.vtk"] {
        let v = load_default(&repo_data(&format!("vtk/{name}"))).volumes.remove(0);
        assert_eq!(v.dims, [16; 3], "{name}");
        assert!(
            (v.spacing - spacing16).abs().max_element() < 1e-4,
            "{name}: {}",
            v.spacing
        );
        assert!(v.data == skull16, "{name}: voxels differ");
    }
    let iso: Vec<Scene> = ["skull16_iso.vtp", "skull16_iso.vtk"]
        .iter()
        .map(|name| load_default(&repo_data(&format!("vtk/{name}"))))
        .collect();
    for scene in &iso {
        assert_eq!(triangles(scene), 2024);
        let positions = &scene.meshes[0].positions;
        // VTK's first and last points (smooth normals keep every point once per crease side).
        for point in [
            glam::Vec3::new(110.4054, 47.3166, 14.28278),
            glam::Vec3::new(141.9498, 189.2664, 210.0868),
        ] {
            assert!(positions.iter().any(|p| p.distance(point) < 1e-3), "{point}");
        }
    }
    let ball = load_default(&repo_data("vtk/ball_tets.vtu"));
    assert_eq!(triangles(&ball), 144);
    let block = load_default(&repo_data("vtk/block_hex.vtk"));
    assert_eq!(triangles(&block), 104);
    // Every boundary face is wound outward: seen from outside, each normal points away from the
    // solid's centre.
    for (scene, centre) in [(&ball, glam::Vec3::ZERO), (&block, glam::Vec3::new(2.0, 1.5, 1.0))] {
        let mesh = &scene.meshes[0];
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let normal = (b - a).cross(c - a);
            assert!(normal.dot((a + b + c) / 3.0 - centre) > 0.0, "a face winds inward");
        }
    }
    expect_error(
        "grid.vtk",
        b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET RECTILINEAR_GRID\n\
        DIMENSIONS 2 2 2\nX_COORDINATES 2 float\n0 1\nY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 \
        float\n0 1\n",
        "rectilinear",
    );
    expect_error(
        "cut.vtp",
        &std::fs::read(repo_data("vtk/skull16_iso.vtp")).unwrap()[..3000],
        "VTK",
    );
}

/// Parallel VTK files (VTK 9.7's P-writers, two pieces each, from streaming sources): every piece
/// is read, as VTK's own readers read them: a sphere's 672 triangles; the wavelet image's
/// 16 x 12 x 10 samples across its two extents; its tetrahedra's boundary per piece (1,992
/// triangles, VTK's surface filter on the appended pieces).
#[test]
fn parallel_vtk_files_load_every_piece() {
    let sphere = load_default(&repo_data("vtk/parallel/sphere.pvtp"));
    assert_eq!(triangles(&sphere), 672);
    let wavelet = load_default(&repo_data("vtk/parallel/wavelet.pvti")).volumes.remove(0);
    assert_eq!(wavelet.dims, [16, 12, 10]);
    assert_eq!(
        (wavelet.voxel(3, 4, 5), wavelet.voxel(15, 11, 9)),
        (115.898636, 18.130066)
    );
    assert!(wavelet.data.iter().all(|v| v.is_finite()), "a sample no piece covers");
    let tets = load_default(&repo_data("vtk/parallel/wavelet_tets.pvtu"));
    assert_eq!(triangles(&tets), 1992);
    // A piece that is missing is named.
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(repo_data("vtk/parallel/sphere.pvtp"), dir.path().join("sphere.pvtp")).unwrap();
    let error = load_error(&dir.path().join("sphere.pvtp"));
    assert!(error.contains("sphere_0.vtp"), "{error}");
}

/// A CT series written by pydicom 3.0 from the skull (every 2nd voxel across, every 4th slice;
/// int16 with rescale slope 0.01 and intercept -1, axial, LPS identity), its 16 files in
/// shuffled order beside a scout image of another series. Loaded from the directory or from any
/// one of its files: the slices in position order at the spacing of their positions, the
/// modality LUT applied, turned onto RAS (x and y reversed).
#[test]
fn a_dicom_series_loads_as_a_volume_in_slice_order() {
    let skull = committed_skull();
    let series = repo_data("dicom/skull_series");
    for path in [series.clone(), series.join("IM0003")] {
        let v = load_default(&path).volumes.remove(0);
        assert_eq!(v.dims, [32, 32, 16], "{path:?}");
        let expected = glam::Vec3::new(3.94305 * 2.0, 3.94305 * 2.0, 3.65079 * 4.0);
        assert!((v.spacing - expected).abs().max_element() < 1e-3, "{}", v.spacing);
        let mut worst = 0f32;
        for k in 0..16 {
            for j in 0..32 {
                for i in 0..32 {
                    let truth = skull.voxel(2 * (31 - i), 2 * (31 - j), 4 * k);
                    worst = worst.max((v.voxel(i, j, k) - truth).abs());
                }
            }
        }
        // Stored in hundredths.
        assert!(worst <= 0.0051, "{path:?}: worst {worst}");
    }
    // The same series compressed by pydicom (RLE Lossless): decoded to the same voxels.
    let plain = load_default(&series).volumes.remove(0);
    let rle = load_default(&repo_data("dicom/skull_series_rle")).volumes.remove(0);
    assert!(rle.data == plain.data && rle.dims == plain.dims);
    // One image alone is no volume; a folder without DICOM files says so.
    let lone = tempfile::tempdir().unwrap();
    std::fs::copy(series.join("SCOUT"), lone.path().join("scout.dcm")).unwrap();
    let error = load_error(&lone.path().join("scout.dcm"));
    assert!(error.contains("scout.dcm") && error.contains("one image"), "{error}");
    let empty = tempfile::tempdir().unwrap();
    std::fs::write(empty.path().join("notes.txt"), "no images").unwrap();
    let error = load_error(empty.path());
    assert!(error.contains("no DICOM files"), "{error}");
}

/// Microscopy-style TIFF stacks written by tifffile 2026.3 from the skull (every 2nd voxel
/// across, every 4th slice): an ImageJ hyperstack (uint16 x 1000, zlib; x/y spacing in the
/// resolution tags, z in `spacing=`), a two-channel ImageJ stack (the second channel inverted:
/// the first is shown) and an OME-TIFF (float32, `PhysicalSize*`).
#[test]
fn tiff_stacks_load_their_first_channel_at_their_spacing() {
    let skull = committed_skull();
    let expected_spacing = glam::Vec3::new(3.94305 * 2.0, 3.94305 * 2.0, 3.65079 * 4.0);
    for (name, scale) in [
        ("skull_imagej.tif", 1000.0),
        ("skull_2ch_imagej.tif", 1000.0),
        ("skull.ome.tif", 1.0),
    ] {
        let v = load_default(&repo_data(&format!("tiff/{name}"))).volumes.remove(0);
        assert_eq!(v.dims, [32, 32, 16], "{name}");
        assert!(
            (v.spacing - expected_spacing).abs().max_element() < 1e-3,
            "{name}: {}",
            v.spacing
        );
        let mut worst = 0f32;
        for k in 0..16 {
            for j in 0..32 {
                for i in 0..32 {
                    let truth = skull.voxel(2 * i, 2 * j, 4 * k) * scale;
                    let truth = if scale > 1.0 { truth.round().max(0.0) } else { truth };
                    worst = worst.max((v.voxel(i, j, k) - truth).abs());
                }
            }
        }
        assert_eq!(worst, 0.0, "{name}");
    }
    // One page is an image, not a volume.
    let tiff = std::fs::read(repo_data("tiff/skull_imagej.tif")).unwrap();
    expect_error("cut.tif", &tiff[..tiff.len() / 3], "TIFF");
}

/// A plain multi-page TIFF (tifffile without ImageJ or OME metadata, 300 dpi in its resolution
/// tags, as scanners and image editors write): unit spacing, not 1/300 across.
#[test]
fn a_plain_tiff_stack_keeps_unit_spacing() {
    let v = load_default(&repo_data("tiff/plain_300dpi.tif")).volumes.remove(0);
    assert_eq!((v.dims, v.spacing), ([8, 6, 4], glam::Vec3::ONE));
}
