//! Why no world could be built.

/// Why no world could be built. Each says how to fix it.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WorldError {
    /// The annotation names no object: click one of its points (or set `object`).
    #[error("no object selected: choose the object to move")]
    NoObject,
    /// The object label has no valid point in the point map.
    #[error("object label {0} has no valid point in the point map")]
    EmptyObject(u16),
    /// No goal: click a surface point (or pass --goal / --goal-pixel).
    #[error("no goal set: click a surface point for the object to go to")]
    NoGoal,
    /// A goal pixel outside the image or on an invalid point.
    #[error("goal {index}: {why}")]
    BadGoal { index: usize, why: String },
    /// A via-point pixel outside the image or on an invalid point.
    #[error("via-point {}: {why}", index + 1)]
    BadVia { index: usize, why: String },
    /// A value of the request out of its documented range (too many via-points, an
    /// instruction too long…).
    #[error(transparent)]
    Invalid(#[from] crate::invalid::InvalidValue),
}
