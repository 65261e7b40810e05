//! One memory budget for every decoder, checked against what a file *declares* before
//! anything is allocated: a 5 KB EXR header can declare 256 channels of 16384², a
//! 160-byte PLY a quintillion elements, an NPZ entry a gigabyte behind a few bytes of
//! deflate. Default 2 GiB; `OPTIWORLD_MAX_DECODE_BYTES` sets another (bytes).

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use super::SceneError;

/// The default budget: 2 GiB.
pub const DEFAULT_DECODE_BUDGET: u64 = 2 << 30;

/// A budget set by the program itself (0 = none), above the environment variable.
static PROCESS_BUDGET: AtomicU64 = AtomicU64::new(0);

/// Sets the budget for the rest of this process (the fuzz targets use a small one).
pub fn set_decode_budget(bytes: u64) {
    PROCESS_BUDGET.store(bytes, Ordering::Relaxed);
}

/// The budget in force: one set by [`set_decode_budget`], else the environment
/// variable, else the default.
pub fn decode_budget() -> u64 {
    let own = PROCESS_BUDGET.load(Ordering::Relaxed);
    if own > 0 {
        return own;
    }
    std::env::var("OPTIWORLD_MAX_DECODE_BYTES")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&v| v > 0)
        .unwrap_or(DEFAULT_DECODE_BUDGET)
}

thread_local! {
    /// Bytes decoded so far in the open [`DecodeScope`] of this thread (`None`: none open).
    static SPENT: std::cell::Cell<Option<u64>> = const { std::cell::Cell::new(None) };
}

/// One budget for everything decoded while it lives (on this thread): a command, or one
/// file of several arrays. Scopes nest: an inner one counts into the outer one.
pub struct DecodeScope {
    outermost: bool,
}

impl DecodeScope {
    /// Opens a scope (or joins the one already open on this thread).
    pub fn begin() -> DecodeScope {
        let outermost = SPENT.with(|s| {
            let none = s.get().is_none();
            if none {
                s.set(Some(0));
            }
            none
        });
        DecodeScope { outermost }
    }
}

impl Drop for DecodeScope {
    fn drop(&mut self) {
        if self.outermost {
            SPENT.with(|s| s.set(None));
        }
    }
}

/// Refuses a decode of `bytes` (what the file declares, computed without overflow by
/// the caller or saturated) above the budget, naming the file and what was declared.
/// Inside a [`DecodeScope`] the budget covers this decode and every one before it.
pub fn check_decode(path: &Path, bytes: u64, what: &str) -> Result<(), SceneError> {
    let budget = decode_budget();
    let before = SPENT.with(|s| s.get());
    let total = before.unwrap_or(0).saturating_add(bytes);
    if total > budget {
        let earlier = match before {
            Some(b) if b > 0 => format!(
                " with the {} MiB decoded before it in this command",
                b / (1 << 20)
            ),
            _ => String::new(),
        };
        return Err(SceneError::format(
            path,
            format!(
                "{what} would need {} MiB{earlier}, above the decode budget of {} MiB \
                 (OPTIWORLD_MAX_DECODE_BYTES raises it)",
                bytes / (1 << 20),
                budget / (1 << 20)
            ),
        ));
    }
    if before.is_some() {
        SPENT.with(|s| s.set(Some(total)));
    }
    Ok(())
}

/// The largest NPY header accepted (numpy's own `max_header_size` default is 10 000).
pub const MAX_NPY_HEADER: u64 = 64 << 10;

/// Checks the header an NPY stream starting with `head` declares before a reader parses
/// it: its length (a 22-byte file can declare a 4 GiB header) at most
/// [`MAX_NPY_HEADER`] and within `total` bytes when the stream's length is known, and,
/// as far as `head` holds it, its nesting.
pub fn check_npy_header(path: &Path, head: &[u8], total: Option<u64>) -> Result<(), SceneError> {
    if head.len() < 10 || &head[..6] != b"\x93NUMPY" {
        return Err(SceneError::format(
            path,
            "not a NPY file (no \\x93NUMPY magic)",
        ));
    }
    let (len, prefix) = match head[6] {
        1 => (u64::from(u16::from_le_bytes([head[8], head[9]])), 10u64),
        2 | 3 if head.len() >= 12 => (
            u64::from(u32::from_le_bytes([head[8], head[9], head[10], head[11]])),
            12,
        ),
        v => {
            return Err(SceneError::format(
                path,
                format!("NPY format version {v} is not 1, 2 or 3"),
            ));
        }
    };
    if len > MAX_NPY_HEADER {
        return Err(SceneError::format(
            path,
            format!("the NPY header declares {len} bytes (at most {MAX_NPY_HEADER})"),
        ));
    }
    if let Some(t) = total
        && prefix + len > t
    {
        return Err(SceneError::format(path, "truncated NPY header"));
    }
    // The header is a Python dict literal; its parser backtracks exponentially on deep
    // nesting (a 192-byte header of `{` took minutes). Real headers nest 2 deep (4 for
    // structured dtypes).
    let end = ((prefix + len) as usize).min(head.len());
    let mut depth = 0i32;
    let mut deepest = 0i32;
    for &b in &head[(prefix as usize).min(end)..end] {
        match b {
            b'{' | b'(' | b'[' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b'}' | b')' | b']' => depth -= 1,
            _ => {}
        }
    }
    if deepest > 4 {
        return Err(SceneError::format(
            path,
            format!("the NPY header nests {deepest} deep (a numpy header nests at most 4)"),
        ));
    }
    Ok(())
}
