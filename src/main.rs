//! The `optiworld` command line: parse, call the library, map errors to an exit code.

mod cli;

use clap::Parser as _;

fn main() -> std::process::ExitCode {
    keep_freed_memory();
    let args = cli::Cli::parse();
    // Only the editor and its headless twin start the graphics stack.
    let runtime = args.needs_graphics().then(ensure_runtime_dir).flatten();
    let result = args.run();
    if let Some(dir) = runtime {
        let _ = std::fs::remove_dir_all(dir);
    }
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The reader of the output went away (`optiworld inspect … | head`): nothing
        // more to say.
        Err(e) if is_broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            if e.downcast_ref::<cli::CasesFailed>().is_some() {
                std::process::ExitCode::from(2)
            } else if e.downcast_ref::<cli::PartialPlan>().is_some() {
                std::process::ExitCode::from(3)
            } else {
                std::process::ExitCode::FAILURE
            }
        }
    }
}

/// The error and its causes on one line, each cause once: an error that already quotes
/// its source (`…: cannot create folder: File exists`) is not followed by it again.
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Gives the process a private `XDG_RUNTIME_DIR` when it has none that is usable (CI, a
/// container, `sudo`): the graphics stack looks for it when the editor or its headless
/// twin starts and otherwise prints "error: XDG_RUNTIME_DIR is invalid", which reads as
/// a failure. A usable one (a real folder of this user's that only its owner may enter)
/// is left alone.
///
/// The new folder has a fresh unpredictable name and is made by this process (`mkdir`
/// with mode 0700 fails on any existing name, a planted link or another user's folder
/// included), so nobody else can have prepared it; it is removed when the process ends.
fn ensure_runtime_dir() -> Option<std::path::PathBuf> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _, PermissionsExt as _};
        // This process's user: the owner of its own /proc entry (Linux); elsewhere the
        // mode check alone.
        let own_uid = std::fs::metadata("/proc/self").ok().map(|m| m.uid());
        let usable = |p: &std::path::Path| {
            std::fs::symlink_metadata(p).is_ok_and(|m| {
                m.is_dir()
                    && m.permissions().mode() & 0o077 == 0
                    && own_uid.is_none_or(|uid| uid == m.uid())
            })
        };
        let me = std::env::temp_dir();
        if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| usable(std::path::Path::new(&d))) {
            return None;
        }
        let dir = me.join(format!(
            "optiworld-runtime-{}",
            optiworld::files::unique_suffix()
        ));
        if std::fs::DirBuilder::new().mode(0o700).create(&dir).is_ok() {
            // SAFETY: called first thing in `main`, before any other thread exists, so
            // nothing reads the environment concurrently.
            #[allow(unsafe_code)]
            unsafe {
                std::env::set_var("XDG_RUNTIME_DIR", &dir);
            }
            return Some(dir);
        }
    }
    None
}

/// Keeps the memory of one world build for the next (glibc only).
///
/// A world build allocates ~40 arrays of 0.2–4 MB (voxel fields, point-map passes) and
/// frees them when the next build replaces it. By default glibc serves such blocks with
/// `mmap` below a threshold that it raises only as larger blocks are freed, and gives
/// the top of its heaps back to the system, so rebuilds of one scene — every goal click
/// and hazard stroke in the editor — kept paying page faults on fresh memory: ~50 k per
/// ten builds of the outlet scene, 14.0 → 11.2 ms for its fresh build, 11.0 → 8.5 ms for
/// its rebuild. With blocks under 32 MB always from the heap and up to 256 MB of freed
/// memory kept, the memory is reused. The cost is that much more resident memory after
/// a peak, at most.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only changes two of glibc's allocator parameters; it is called
    // before any other thread exists, and both values are within their documented range.
    #[allow(unsafe_code)]
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}
