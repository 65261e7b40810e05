//! Input a headless script makes as a person would ([`ScriptedInput`]): key presses and
//! mouse buttons land in Bevy's input state right after Bevy's own input systems, and
//! the pointer stands where the script put it, so the editor's shortcuts, hover, pick
//! and tools handle them exactly as they handle a window's.

use bevy::input::InputSystems;
use bevy::prelude::*;

use crate::editing::script::KeyChord;

/// What a script presses and releases next frame, and where its pointer is (window
/// coordinates, logical pixels; used where there is no window cursor).
#[derive(Resource, Default, Debug)]
pub struct ScriptedInput {
    pub pointer: Option<Vec2>,
    press_keys: Vec<KeyCode>,
    release_keys: Vec<KeyCode>,
    press_buttons: Vec<MouseButton>,
    release_buttons: Vec<MouseButton>,
}

impl ScriptedInput {
    /// Presses `chord`'s modifiers and key together next frame.
    pub fn press_chord(&mut self, chord: &KeyChord) -> Result<(), String> {
        let keys = chord_keys(chord)?;
        self.press_keys.extend(&keys);
        Ok(())
    }

    /// Releases `chord`'s keys next frame.
    pub fn release_chord(&mut self, chord: &KeyChord) -> Result<(), String> {
        let keys = chord_keys(chord)?;
        self.release_keys.extend(&keys);
        Ok(())
    }

    /// Presses the left button next frame, with the modifiers asked for.
    pub fn press_left(&mut self, shift: bool, ctrl: bool) {
        self.press_keys.extend(modifier_keys(shift, ctrl, false));
        self.press_buttons.push(MouseButton::Left);
    }

    /// Releases the left button and the modifiers next frame.
    pub fn release_left(&mut self, shift: bool, ctrl: bool) {
        self.release_keys.extend(modifier_keys(shift, ctrl, false));
        self.release_buttons.push(MouseButton::Left);
    }
}

/// Adds [`ScriptedInput`] and applies it each frame after Bevy's input systems.
pub struct ScriptedInputPlugin;

impl Plugin for ScriptedInputPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<ScriptedInput>()
            .add_systems(PreUpdate, apply_scripted_input.after(InputSystems));
    }
}

fn apply_scripted_input(
    mut scripted: ResMut<ScriptedInput>,
    mut keys: ResMut<ButtonInput<KeyCode>>,
    mut buttons: ResMut<ButtonInput<MouseButton>>,
) {
    for k in std::mem::take(&mut scripted.release_keys) {
        keys.release(k);
    }
    for b in std::mem::take(&mut scripted.release_buttons) {
        buttons.release(b);
    }
    for k in std::mem::take(&mut scripted.press_keys) {
        keys.press(k);
    }
    for b in std::mem::take(&mut scripted.press_buttons) {
        buttons.press(b);
    }
}

fn modifier_keys(shift: bool, ctrl: bool, alt: bool) -> Vec<KeyCode> {
    [
        (ctrl, KeyCode::ControlLeft),
        (shift, KeyCode::ShiftLeft),
        (alt, KeyCode::AltLeft),
    ]
    .into_iter()
    .filter_map(|(on, k)| on.then_some(k))
    .collect()
}

/// The keys of `chord`: its modifiers, then its key.
fn chord_keys(chord: &KeyChord) -> Result<Vec<KeyCode>, String> {
    let mut keys = modifier_keys(chord.shift, chord.ctrl, chord.alt);
    keys.push(key_code(&chord.key).ok_or_else(|| format!("no key code for {:?}", chord.key))?);
    Ok(keys)
}

/// The key code of a [`KeyChord`]'s key name.
fn key_code(name: &str) -> Option<KeyCode> {
    const LETTERS: [KeyCode; 26] = [
        KeyCode::KeyA,
        KeyCode::KeyB,
        KeyCode::KeyC,
        KeyCode::KeyD,
        KeyCode::KeyE,
        KeyCode::KeyF,
        KeyCode::KeyG,
        KeyCode::KeyH,
        KeyCode::KeyI,
        KeyCode::KeyJ,
        KeyCode::KeyK,
        KeyCode::KeyL,
        KeyCode::KeyM,
        KeyCode::KeyN,
        KeyCode::KeyO,
        KeyCode::KeyP,
        KeyCode::KeyQ,
        KeyCode::KeyR,
        KeyCode::KeyS,
        KeyCode::KeyT,
        KeyCode::KeyU,
        KeyCode::KeyV,
        KeyCode::KeyW,
        KeyCode::KeyX,
        KeyCode::KeyY,
        KeyCode::KeyZ,
    ];
    const DIGITS: [KeyCode; 10] = [
        KeyCode::Digit0,
        KeyCode::Digit1,
        KeyCode::Digit2,
        KeyCode::Digit3,
        KeyCode::Digit4,
        KeyCode::Digit5,
        KeyCode::Digit6,
        KeyCode::Digit7,
        KeyCode::Digit8,
        KeyCode::Digit9,
    ];
    const FUNCTION: [KeyCode; 12] = [
        KeyCode::F1,
        KeyCode::F2,
        KeyCode::F3,
        KeyCode::F4,
        KeyCode::F5,
        KeyCode::F6,
        KeyCode::F7,
        KeyCode::F8,
        KeyCode::F9,
        KeyCode::F10,
        KeyCode::F11,
        KeyCode::F12,
    ];
    let mut chars = name.chars();
    if let (Some(c), None) = (chars.next(), chars.next()) {
        return match c {
            'A'..='Z' => Some(LETTERS[(c as u8 - b'A') as usize]),
            '0'..='9' => Some(DIGITS[(c as u8 - b'0') as usize]),
            _ => None,
        };
    }
    if let Some(n) = name.strip_prefix('F').and_then(|n| n.parse::<usize>().ok()) {
        return FUNCTION.get(n.checked_sub(1)?).copied();
    }
    Some(match name {
        "Enter" => KeyCode::Enter,
        "Escape" => KeyCode::Escape,
        "Space" => KeyCode::Space,
        "Tab" => KeyCode::Tab,
        "Backspace" => KeyCode::Backspace,
        "Delete" => KeyCode::Delete,
        "Left" => KeyCode::ArrowLeft,
        "Right" => KeyCode::ArrowRight,
        "Up" => KeyCode::ArrowUp,
        "Down" => KeyCode::ArrowDown,
        "PageUp" => KeyCode::PageUp,
        "PageDown" => KeyCode::PageDown,
        "Slash" => KeyCode::Slash,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::editing::script::NAMED_KEYS;

    #[test]
    fn every_key_a_script_may_name_has_its_key_code() {
        let names = ('A'..='Z')
            .chain('0'..='9')
            .map(String::from)
            .chain((1..=12).map(|n| format!("F{n}")))
            .chain(NAMED_KEYS.iter().map(|n| n.to_string()));
        for name in names {
            let chord = KeyChord::parse(&format!("ctrl+{name}")).expect(&name);
            let keys = chord_keys(&chord).expect(&name);
            assert_eq!(keys[0], KeyCode::ControlLeft);
            assert_eq!(keys.len(), 2, "{name}");
        }
        assert_eq!(key_code("E"), Some(KeyCode::KeyE));
        assert_eq!(key_code("Left"), Some(KeyCode::ArrowLeft));
        assert!(KeyChord::parse("Hyper+E").is_err());
        assert!(KeyChord::parse("Ctrl+").is_err());
        assert!(KeyChord::parse("F13").is_err());
        assert_eq!(KeyChord::parse("shift+/").expect("slash").key, "Slash");
    }
}
