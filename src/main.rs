//! The `optiworld` command line: parse, call the library, map errors to an exit code.

mod cli;

use clap::Parser as _;

fn main() -> std::process::ExitCode {
    keep_freed_memory();
    let args = cli::Cli::parse();
    match args.run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The reader of the output went away (`optiworld inspect … | head`): nothing
        // more to say.
        Err(e) if is_broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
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
