//! The depth and normal buffers `ssrao ao` reads (EXR, NumPy, PFM, PNG), one channel as a depth
//! and three as normals.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(init: ssrao_fuzz::init(), |data: &[u8]| {
    let Some((extension, contents)) = ssrao_fuzz::split(data, ssrao_fuzz::BUFFERS) else { return };
    let path = ssrao_fuzz::detached_name(extension);
    let depth: &[&[&str]] = &[&["depth.Z", "depth", "Z", "R", "Y", "V"]];
    let normals: &[&[&str]] = &[&["normal.X", "X", "R"], &["normal.Y", "Y", "G"], &["normal.Z", "Z", "B"]];
    for channels in [depth, normals] {
        if let Ok(image) = ssrao_scene::buffers::decode_channels(&path, contents, channels) {
            let pixels = image.width as usize * image.height as usize;
            assert_eq!(image.planes.len(), channels.len());
            assert!(image.planes.iter().all(|plane| plane.len() == pixels));
        }
    }
});
