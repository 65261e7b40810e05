#![no_main]
//! Fuzzes the VLM client's HTTP response parser through `optiworld::fuzzing::feed`.

use libfuzzer_sys::fuzz_target;
use optiworld::fuzzing::{Importer, feed};

fuzz_target!(|data: &[u8]| {
    let _ = feed(Importer::Http, data);
});
