//! penumbra's front ends on top of [`penumbra_core`]: the egui previewer, the bench and the
//! numerical-stability suite (the command line is the binary's own).

/// The egui previewer (feature `gui`).
#[cfg(feature = "gui")]
pub mod app;

pub mod bench;
pub mod format;
pub mod stress;
