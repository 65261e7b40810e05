//! Exports: DaS inputs (first frame, tracking video, prompt, motions), DaS datasets for
//! batches, and Rerun recordings.

pub mod batch;
pub mod das;
pub mod dataset;
pub mod error;
pub mod overview;
pub mod prompt;
pub mod rerun_log;
pub mod video;

pub use error::ExportError;
