//! Video dynamics editing (paper §4.4 last paragraph, §5.3, appendix "Video dynamics
//! editing"): read SpatialTrackerV2 3D tracks, find the object's representative track,
//! re-plan a smoother, shorter, safer motion that keeps the intent (hybrid seed + anchor
//! to the source track), and apply it to the foreground tracks; and score a generated
//! video from its tracks as the paper does ([`evaluate`]).

pub mod edit;
pub mod evaluate;
pub mod rotation;
pub mod spatracker;

pub use edit::{EditOptions, EditResult, RotationEdit, edit_tracks, representative_track};
pub use spatracker::{TrackError, Tracks};
