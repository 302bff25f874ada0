//! How a job fails: [`JobError`] for a request (its flags, its files, its scene) and
//! [`RunError`] for the render loop, so every file of `job` can return them without importing
//! the file that plans or runs.

use std::path::PathBuf;

use crate::checkpoint::CheckpointError;
use crate::output::OutputError;
use crate::output::video::VideoError;
use crate::render::RenderError;
use crate::scene::SceneError;
use crate::sim::SimError;

#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// A flag combination or value that cannot work, said in one line with the fix.
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Run(#[from] RunError),
}

impl JobError {
    pub(crate) fn invalid(message: impl Into<String>) -> JobError {
        JobError::Invalid(message.into())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("cannot resume from {path}: {problem}; delete {path} (or its folder) to start over")]
    Resume { path: PathBuf, problem: String },
}
