//! What a run leaves in results/RUN/: one result struct (the [`rows::TrialRow`]) and its
//! reporters, one small file per format.

pub mod agreement;
pub mod arms;
pub mod manifest;
pub mod plots;
pub mod reasoning;
pub mod rows;
pub mod same_run;
pub mod scaling;
pub mod summary;
pub mod video;
