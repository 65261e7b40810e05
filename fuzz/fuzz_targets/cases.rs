#![no_main]
//! Fuzzes the dataset case list reader (`cases.jsonl`) through `optiworld::fuzzing::feed`.

use libfuzzer_sys::fuzz_target;
use optiworld::fuzzing::{Importer, feed};

fuzz_target!(|data: &[u8]| {
    let _ = feed(Importer::Cases, data);
});
