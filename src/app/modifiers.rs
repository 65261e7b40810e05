//! Which modifier keys are held, the same way for every shortcut and drag: either Ctrl
//! and either Shift alike, and a chord pressed and let go between two frames still seen.

use bevy::prelude::*;

/// Whether Ctrl (left or right) was held for this frame's key presses: held now, or
/// released in this frame. At a few frames per second a quick Ctrl+E is pressed and
/// released between two frames: the E press is then seen with Ctrl already up, and only
/// Ctrl's release in the same frame says it was down.
pub fn ctrl_held(keys: &ButtonInput<KeyCode>) -> bool {
    held(keys, [KeyCode::ControlLeft, KeyCode::ControlRight])
}

/// [`ctrl_held`] for Shift.
pub fn shift_held(keys: &ButtonInput<KeyCode>) -> bool {
    held(keys, [KeyCode::ShiftLeft, KeyCode::ShiftRight])
}

fn held(keys: &ButtonInput<KeyCode>, either: [KeyCode; 2]) -> bool {
    either
        .iter()
        .any(|&k| keys.pressed(k) || keys.just_released(k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn either_ctrl_counts_and_a_quick_chord_between_two_frames_is_seen() {
        let mut keys = ButtonInput::<KeyCode>::default();
        assert!(!ctrl_held(&keys));
        keys.press(KeyCode::ControlRight);
        assert!(ctrl_held(&keys), "right Ctrl as left");
        keys.clear();
        keys.release(KeyCode::ControlRight);
        // Ctrl+E pressed and let go between two frames (3 frames per second): in the next
        // frame E is just pressed and Ctrl just released.
        keys.clear();
        keys.press(KeyCode::ControlLeft);
        keys.press(KeyCode::KeyE);
        keys.release(KeyCode::ControlLeft);
        assert!(keys.just_pressed(KeyCode::KeyE) && !keys.pressed(KeyCode::ControlLeft));
        assert!(ctrl_held(&keys), "the chord is seen");
        keys.clear();
        assert!(!ctrl_held(&keys), "and only in that frame");
        keys.press(KeyCode::ShiftRight);
        assert!(shift_held(&keys));
    }
}
