#![no_main]
//! Fuzzes the text rules (label names, the moved object's name, instructions: vocabulary,
//! WordNet, instruction parser, role rules) through `optiworld::fuzzing::feed`. Run with
//! `-max_len=20000` so names and instructions reach their limits.

use libfuzzer_sys::fuzz_target;
use optiworld::fuzzing::{Importer, feed};

fuzz_target!(|data: &[u8]| {
    let _ = feed(Importer::Text, data);
});
