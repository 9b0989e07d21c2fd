//! Errors of the learn crate: each names the file or frame and what was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: not a usable track mapper: {reason}", path.display())]
    Corrupt { path: PathBuf, reason: String },
    #[error(
        "{}: track mapper written by format version {found}, this is version {expected}; \
         retrain it with `mpeg4face train-mapper`",
        path.display()
    )]
    Version { path: PathBuf, found: u32, expected: u32 },
    #[error("track: {0}")]
    Track(String),
    #[error("{0}")]
    Data(String),
    #[error(transparent)]
    Fba(#[from] fba::FbaError),
}
