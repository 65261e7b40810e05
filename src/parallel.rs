//! Work split over the cores without changing its result: two jobs at once, or an
//! image's rows in bands.

use std::sync::OnceLock;

/// The environment variable that sets how many cores the work may use (a cluster job's
/// share of a node, or a check that results do not depend on the count).
pub const THREADS_VAR: &str = "OPTIWORLD_THREADS";

/// The cores this process works on: `OPTIWORLD_THREADS` where set to a positive number,
/// else the cores the operating system lets it run on. Read once.
pub fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| {
        std::env::var(THREADS_VAR)
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&n| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    })
}

/// `a()` on this thread and `b()` on another, at the same time (a panic in either is
/// raised here).
pub fn side_by_side<A, B: Send>(a: impl FnOnce() -> A, b: impl FnOnce() -> B + Send) -> (A, B) {
    std::thread::scope(|s| {
        let b = s.spawn(b);
        let a = a();
        let b = b
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (a, b)
    })
}

/// Fills `out`, an image `width` wide, row by row with `row(y, out_row)`; the rows are
/// split in bands over the cores when the image is large enough to pay for the threads.
/// Each row is computed from read-only inputs, so the result does not depend on the split.
pub fn rows_in_parallel<T: Send>(
    out: &mut [T],
    width: usize,
    row: impl Fn(usize, &mut [T]) + Sync,
) {
    bands_in_parallel(out, width, |rows, band| {
        for (y, line) in rows.zip(band.chunks_mut(width)) {
            row(y, line);
        }
    });
}

/// Fills `out`, an image `width` wide, a band of rows at a time with
/// `band(rows, out_rows)`: one band per core when the image is large enough to pay for
/// the threads, else one. For work that streams through its rows (keeping a few rows of
/// intermediate results instead of whole images); the result must not depend on where
/// the bands split.
pub fn bands_in_parallel<T: Send>(
    out: &mut [T],
    width: usize,
    band: impl Fn(std::ops::Range<usize>, &mut [T]) + Sync,
) {
    if width == 0 {
        return;
    }
    let height = out.len() / width;
    let bands = if out.len() < 1 << 16 {
        1
    } else {
        cores().clamp(1, 4)
    };
    let per = height.div_ceil(bands).max(1);
    let rows = |b: usize, chunk: &[T]| b * per..b * per + chunk.len() / width;
    if bands == 1 {
        band(0..height, out);
        return;
    }
    std::thread::scope(|s| {
        let band = &band;
        let mut chunks = out.chunks_mut(per * width).enumerate();
        let first = chunks.next();
        for (b, chunk) in chunks {
            s.spawn(move || band(rows(b, chunk), chunk));
        }
        if let Some((b, chunk)) = first {
            band(rows(b, chunk), chunk);
        }
    });
}
