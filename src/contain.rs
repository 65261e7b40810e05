//! Third-party decoders that panic on crafted input (the `mp4` crate unwraps its sample
//! tables, `openh264` asserts its buffer sizes): [`contain`] runs one and turns a panic
//! into an error, without the panic message on stderr, so a bad file is a clean error
//! that names it. Checks of our own come first; this is the backstop for what the
//! crates cannot be told.

use std::cell::Cell;
use std::panic::{self, AssertUnwindSafe};
use std::sync::Once;

thread_local! {
    /// Whether this thread is inside [`contain`] (its panics are reported as errors).
    static CONTAINED: Cell<bool> = const { Cell::new(false) };
}

/// A third-party decoder panicked; `message` is its panic message.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct Panicked {
    pub message: String,
}

/// Runs `f`; a panic inside it comes back as [`Panicked`] with the panic's message.
pub fn contain<T>(f: impl FnOnce() -> T) -> Result<T, Panicked> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if !CONTAINED.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let was = CONTAINED.with(|c| c.replace(true));
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    CONTAINED.with(|c| c.set(was));
    result.map_err(|payload| Panicked {
        message: payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "the decoder failed".into()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_an_error_and_values_pass_through() {
        assert_eq!(contain(|| 7), Ok(7));
        let e = contain(|| -> u8 { panic!("bad sample table") }).expect_err("panics");
        assert!(e.message.contains("bad sample table"), "{e}");
        // Panics outside still panic (the hook passes them on).
        assert!(panic::catch_unwind(|| contain(|| 1).map(|_| panic!("outside"))).is_err());
    }
}
