//! Errors of the FBA crate. Every message names the file, the line and what was expected.

use std::path::PathBuf;

use crate::fdp::FeaturePoint;

#[derive(Debug, thiserror::Error)]
pub enum FbaError {
    #[error("{0:?} is not an MPEG-4 feature point (expected group.index such as \"8.3\")")]
    BadFeaturePoint(String),
    #[error("feature point {point} is missing; it is needed for {needed_for}")]
    MissingFeaturePoint { point: FeaturePoint, needed_for: &'static str },
    #[error("FAPU {unit} would be {value}: a neutral face needs a positive distance there")]
    DegenerateFapu { unit: &'static str, value: f32 },
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}: {message}", path.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "<input>".into()))]
    Parse { path: Option<PathBuf>, line: usize, message: String },
    #[error("{}: {message}", path.display())]
    Format { path: PathBuf, message: String },
    #[error("cannot write a FAP sequence: {0}")]
    Write(String),
}

impl FbaError {
    /// Attach a file name to an error that came from parsing text.
    pub fn in_file(self, file: impl Into<PathBuf>) -> FbaError {
        match self {
            FbaError::Parse { path: None, line, message } => {
                FbaError::Parse { path: Some(file.into()), line, message }
            }
            other => other,
        }
    }
}
