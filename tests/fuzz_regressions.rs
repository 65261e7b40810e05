//! Replays what the fuzzers found (`tests/fuzz/<target>/*`, minimised inputs that once
//! crashed, hung or exhausted an importer) and checks the seed corpora still load, under
//! plain stable `cargo test`. Each input goes through `optiworld::fuzzing::feed`, the
//! function the fuzz target calls, so a fix is tested exactly where it was found.

use std::path::Path;
use std::time::Instant;

use optiworld::fuzzing::{Importer, feed, write_seeds};

#[test]
fn every_committed_fuzz_finding_is_refused_cleanly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz");
    let mut replayed = 0;
    for (importer, name) in Importer::ALL {
        let dir = root.join(name);
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut files: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        files.sort();
        for file in files {
            let bytes = std::fs::read(&file).expect("read finding");
            let t = Instant::now();
            // A panic fails the test; an error is the expected answer.
            let answer = feed(importer, &bytes);
            let s = t.elapsed().as_secs_f32();
            assert!(s < 10.0, "{}: took {s:.1} s", file.display());
            // Every finding so far is malformed: it must be refused, and one whose name
            // says where the fix is ("header", "elements", "channels") refused there,
            // before anything large was allocated.
            let e = answer.expect_err(&format!("{}: accepted", file.display()));
            let name = file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            for (tag, needle) in [
                ("header", "header"),
                ("elements", "junk"),
                ("channels", "decode budget"),
            ] {
                if name.contains(tag) {
                    assert!(e.0.contains(needle), "{}: {e}", file.display());
                }
            }
            replayed += 1;
        }
    }
    assert!(replayed > 0, "no findings under {}", root.display());
}

#[test]
fn seed_corpora_are_accepted() {
    let dir = optiworld::scratch::tempdir().expect("scratch");
    let n = write_seeds(dir.path()).expect("seeds");
    assert!(n >= 10, "only {n} seeds");
    for (importer, name) in Importer::ALL {
        let d = dir.path().join(name);
        let files: Vec<_> = std::fs::read_dir(&d)
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
            .flatten()
            .map(|e| e.path())
            .collect();
        assert!(!files.is_empty(), "no seed for {name}");
        for f in files {
            let bytes = std::fs::read(&f).expect("seed");
            if let Err(e) = feed(importer, &bytes) {
                panic!("{name} seed {} refused: {e}", f.display());
            }
        }
    }
}
