//! The settings of the world build: what changes them rebuilds the world (the λ weights
//! do not).

use serde::Serialize;

/// Parameters of the world build (not λ weights: changing these rebuilds the world).
/// The grid resolution is the annotation's (`weights.resolution`): it is saved with the
/// scene, so it has one source.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WorldConfig {
    /// Horizontal margin around start and goals, metres (at least this, more for long moves).
    pub margin_m: f32,
    /// Head room above the higher of start and goal, metres.
    pub headroom_m: f32,
    /// Contact tolerance: how far the body may sink into its support (metres).
    pub contact_tolerance_m: f32,
    /// Treat objects as solid down to their support along −up (hidden volume is occupied);
    /// supports, targets and background are not.
    pub solidify_objects: bool,
    /// Height of the spill column above hazards when the object carries liquid, metres:
    /// a cup of water above a laptop is as unsafe as beside it (0 disables).
    pub spill_column_m: f32,
    /// Supports are solid slabs this thick below their seen top surface, metres: the
    /// inside of a table top or a board is not free space to plan through (0 disables).
    pub support_thickness_m: f32,
    /// The most pixels a world is built from: a larger point map is reduced to blocks of
    /// pixels first ([`super::working_scene`]), so that an edit costs the same at every
    /// image size (`usize::MAX`: always the full image).
    pub working_pixels: usize,
    /// The object's goal rotation (grid frame, rows) when it fits its goal only turned:
    /// the C-space is then dilated by the outline it keeps through the turn (its box
    /// where it overlaps the box of the turned body, along the ground; its full height),
    /// and the turn is checked with the whole turned body. `None`: the box as it stands.
    pub turned_body: Option<[[f32; 3]; 3]>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            margin_m: 0.25,
            headroom_m: 0.35,
            contact_tolerance_m: 0.01,
            solidify_objects: true,
            spill_column_m: 0.3,
            support_thickness_m: 0.04,
            working_pixels: super::working_scene::WORKING_PIXELS,
            turned_body: None,
        }
    }
}
