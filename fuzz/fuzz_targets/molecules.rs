//! Every molecule and point format ssrao reads from one file, as `ssrao render` loads it.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(init: ssrao_fuzz::init(), |data: &[u8]| {
    if let Some((extension, contents)) = ssrao_fuzz::split(data, ssrao_fuzz::MOLECULES) {
        ssrao_fuzz::load(extension, contents);
    }
});
