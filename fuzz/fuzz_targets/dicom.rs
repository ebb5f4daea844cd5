//! DICOM files (`.dcm`), read from a file as the DICOM loader needs: it opens the file itself
//! and may look for the rest of its series beside it, so each input is written to a folder of
//! its own.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fuzz_target!(init: ssrao_fuzz::init(), |data: &[u8]| {
    static FOLDER: OnceLock<tempfile::TempDir> = OnceLock::new();
    let Some((_, contents)) = ssrao_fuzz::split(data, &["dcm"]) else { return };
    let folder = FOLDER.get_or_init(|| tempfile::tempdir().expect("a temporary folder"));
    let path = folder.path().join("input.dcm");
    std::fs::write(&path, contents).expect("the input written");
    if let Ok(scene) = ssrao_scene::load(&path, &ssrao_fuzz::options()) {
        ssrao_fuzz::check_scene(&scene);
    }
});
