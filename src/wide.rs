//! Wider vector instructions for the hot image loops, where the CPU has them.
//!
//! The release build targets the x86-64 baseline (SSE2: 4 lanes of f32) so its binary
//! runs on any x86-64 machine. The point-map filters' loops are written to vectorise;
//! compiled for AVX2 they take 8 lanes. [`wide`] runs a closure in a copy of its code
//! compiled for AVX2 when the CPU reports it at run time (the pattern of `memchr` and
//! `simdutf`), and as it is otherwise. Only lane-wise operations change width, in the
//! same order, so the results are the same bit for bit (IEEE `+ − × ÷ min`, no fused
//! multiply-add: Rust never contracts `a * b + c`).

/// `f()`, compiled for AVX2 where the CPU has it. What `f` calls runs in AVX2 code only
/// where it is inlined into `f` (mark the hot callees `#[inline(always)]`).
#[inline(always)]
pub fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if avx2_available() {
        // SAFETY: `with_avx2` needs AVX2, which the CPU reported just above.
        #[allow(unsafe_code)]
        return unsafe { with_avx2(f) };
    }
    f()
}

/// Whether this CPU runs AVX2 (asked once; `OPTIWORLD_NO_AVX2` set turns it off, to
/// compare the two builds of a loop).
#[cfg(target_arch = "x86_64")]
fn avx2_available() -> bool {
    static AVAILABLE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        std::is_x86_feature_detected!("avx2") && std::env::var_os("OPTIWORLD_NO_AVX2").is_none()
    })
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}
