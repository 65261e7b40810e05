#![no_main]
//! Fuzzes the PCL point cloud reader (`import pcd`) through `optiworld::fuzzing::feed`.

use libfuzzer_sys::fuzz_target;
use optiworld::fuzzing::{Importer, feed};

fuzz_target!(|data: &[u8]| {
    let _ = feed(Importer::Pcd, data);
});
