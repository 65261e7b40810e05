//! The editor's logic without the editor: undo history, picking and brush maths, and
//! cost-slice sampling. Pure functions over core types, so they are unit-tested here
//! and the Bevy app stays a thin shell.

pub mod brush;
pub mod pick;
pub mod slice;
pub mod undo;

pub use pick::ScreenProjector;
pub use undo::History;
