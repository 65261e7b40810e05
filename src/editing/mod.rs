//! The editor's logic without the editor: the open annotation file and its autosave,
//! undo history, picking and brush maths, steering the path by hand, cost-slice sampling and headless scripts. Pure functions over core types, so they are unit-tested here
//! and the Bevy app stays a thin shell.

pub mod annotation_file;
pub mod brush;
pub mod label_edit;
pub mod pick;
pub mod pixel_bounds;
pub mod projector;
pub mod proposals;
pub mod script;
pub mod segment;
pub mod slice;
pub mod steering;
pub mod surfaces;
pub mod turning;
pub mod undo;

pub use projector::ScreenProjector;
pub use undo::History;
