#![no_main]
//! Fuzzes the plan file reader (`plan.json`) through `optiworld::fuzzing::feed`.

use libfuzzer_sys::fuzz_target;
use optiworld::fuzzing::{Importer, feed};

fuzz_target!(|data: &[u8]| {
    let _ = feed(Importer::Plan, data);
});
