//! Output file names built from data (a scene's `name`, a script's screenshot name):
//! they must stay inside the folder the user gave.

/// `name` as a safe file stem: every character outside `[A-Za-z0-9._-]` becomes `_`,
/// leading dots are dropped (no `..`, no hidden files), empty becomes `scene`.
pub fn file_stem(name: &str) -> String {
    let mapped: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let trimmed = mapped.trim_start_matches('.');
    if trimmed.is_empty() {
        "scene".into()
    } else {
        trimmed.chars().take(120).collect()
    }
}

/// A name that would leave the output folder.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{name:?} must be a relative name inside the output folder (no `..`, no absolute path)")]
pub struct NotRelative {
    pub name: String,
}

/// Checks that `name` is a plain relative path below an output folder: not empty, not
/// absolute, no `..`, no control characters.
pub fn check_relative(name: &str) -> Result<(), NotRelative> {
    let p = std::path::Path::new(name);
    let bad = name.is_empty()
        || name.chars().any(|c| c.is_control())
        || p.is_absolute()
        || p.components().any(|c| {
            !matches!(
                c,
                std::path::Component::Normal(_) | std::path::Component::CurDir
            )
        });
    if bad {
        return Err(NotRelative {
            name: name.to_string(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_stay_inside() {
        assert_eq!(file_stem("../../x"), "_.._x");
        assert_eq!(file_stem("teaser"), "teaser");
        assert_eq!(file_stem("..."), "scene");
        assert_eq!(file_stem("a/b\\c d"), "a_b_c_d");
        assert!(check_relative("shot").is_ok());
        assert!(check_relative("sub/shot").is_ok());
        assert!(check_relative("../../x").is_err());
        assert!(check_relative("/etc/x").is_err());
        assert!(check_relative("").is_err());
        assert!(check_relative("a\rb").is_err());
    }
}
