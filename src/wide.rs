//! Wider vector instructions for the hot image loops, where the CPU has them.
//!
//! The release build targets the x86-64 baseline (SSE2: 4 lanes of f32) so its binary
//! runs on any x86-64 machine. The point-map filters' loops are written to vectorise;
//! compiled for AVX2 they take 8 lanes. [`with_avx2_copy!`] defines a function that runs
//! its body's copy compiled for AVX2 when the CPU reports it at run time (the pattern of
//! `memchr` and `simdutf`), and the baseline one otherwise. Only lane-wise operations
//! change width, in the same order, so the results are the same bit for bit (IEEE `+ −
//! × ÷ min`, no fused multiply-add: Rust never contracts `a * b + c`).

/// Whether this CPU runs AVX2 (asked once; `OPTIWORLD_NO_AVX2` set turns it off, to
/// compare the two copies in one binary).
#[cfg(target_arch = "x86_64")]
pub fn avx2() -> bool {
    static AVAILABLE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        std::is_x86_feature_detected!("avx2") && std::env::var_os("OPTIWORLD_NO_AVX2").is_none()
    })
}

/// `fn name(args) { body }`: `name` runs `body` through a copy compiled for AVX2 where
/// [`avx2`] says so, and the baseline copy otherwise. The body is one
/// `#[inline(always)]` function, so that it is compiled into each copy.
macro_rules! with_avx2_copy {
    ($(#[$doc:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$doc])*
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2_copy($($arg: $ty),*) {
                    body($($arg),*)
                }
                if $crate::wide::avx2() {
                    // SAFETY: `avx2_copy` needs AVX2, which the CPU reported just above.
                    #[allow(unsafe_code)]
                    return unsafe { avx2_copy($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}
pub(crate) use with_avx2_copy;
