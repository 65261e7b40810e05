#![no_main]
//! Fuzzes the MP4/H.264 reader of `evaluate --video` through `optiworld::fuzzing::feed`.

use libfuzzer_sys::fuzz_target;
use optiworld::fuzzing::{Importer, feed};

fuzz_target!(|data: &[u8]| {
    let _ = feed(Importer::Mp4, data);
});
