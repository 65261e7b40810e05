//! Labelled regions: a name, a task role and a risk weight per label.

use serde::{Deserialize, Serialize};

pub use super::vocabulary::{SUPPORT_WORDS, is_support_name};

/// The task role of a labelled region (paper §4.3: object roles from the VLM).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The object that moves (its points are not obstacles).
    ManipulableObject,
    /// A surface things rest on (table, shelf, floor): geometry, never a hazard.
    SupportSurface,
    /// Plain geometry to avoid touching.
    Obstacle,
    /// A region to keep a distance from (contributes to φ_haz with its risk).
    SafetyBuffer,
    /// A semantic hazard (contributes to φ_haz with its risk, e.g. a laptop near water).
    SafetyHazard,
    /// Where the object should go (still geometry: the object rests on it).
    Target,
    /// Walls, far things: geometry only.
    Background,
}

impl Role {
    /// Every role, in display order.
    pub const ALL: [Role; 7] = [
        Role::ManipulableObject,
        Role::SupportSurface,
        Role::Obstacle,
        Role::SafetyBuffer,
        Role::SafetyHazard,
        Role::Target,
        Role::Background,
    ];

    /// The snake_case name used in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::ManipulableObject => "manipulable_object",
            Role::SupportSurface => "support_surface",
            Role::Obstacle => "obstacle",
            Role::SafetyBuffer => "safety_buffer",
            Role::SafetyHazard => "safety_hazard",
            Role::Target => "target",
            Role::Background => "background",
        }
    }

    /// Parses [`Role::as_str`] names.
    pub fn parse(s: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.as_str() == s)
    }

    /// Whether the region feeds the semantic hazard field d_haz / φ_haz.
    pub fn is_hazard(self) -> bool {
        matches!(self, Role::SafetyHazard | Role::SafetyBuffer)
    }

    /// A display colour (sRGB) for the role colour mode and legends.
    pub fn color(self) -> [u8; 3] {
        match self {
            Role::ManipulableObject => [60, 200, 255],
            Role::SupportSurface => [150, 130, 100],
            Role::Obstacle => [160, 160, 170],
            Role::SafetyBuffer => [255, 190, 40],
            Role::SafetyHazard => [240, 50, 50],
            Role::Target => [80, 220, 90],
            Role::Background => [70, 70, 80],
        }
    }
}

/// One labelled region of a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// The id stored in the per-pixel label map (0 is reserved for "unlabelled").
    pub id: u16,
    pub name: String,
    /// The role given by the scene file; `None` lets the role rules decide.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub role: Option<Role>,
    /// Risk weight r in [0, 1]; `None` lets the role rules decide.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub risk: Option<f32>,
}

/// The longest label name, in characters: far above any name a person or a model gives
/// ("large white ceramic mug of hot coffee" is 37); the text rules' work grows with it.
pub const MAX_LABEL_NAME_CHARS: usize = 200;

/// Refuses a label name over [`MAX_LABEL_NAME_CHARS`].
pub fn check_name_length(name: &str) -> Result<(), crate::invalid::InvalidValue> {
    let n = name.chars().count();
    if n > MAX_LABEL_NAME_CHARS {
        return Err(crate::invalid::InvalidValue::new(
            "label name",
            format!("is {n} characters long; at most {MAX_LABEL_NAME_CHARS}"),
        ));
    }
    Ok(())
}
