//! Errors of 3-D recovery. Every failure says which input was wrong and how, so that a caller (or the
//! CLI) can report it; no function of this crate returns NaN in place of an error.

use thiserror::Error;

/// Why a reconstruction could not be made from the correspondences given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Degeneracy {
    /// The second view is (within the noise) a pure rotation of the first: no parallax, no depth.
    PureRotation,
    /// All scene points lie on one plane: the 8-point system has a family of solutions.
    CoplanarPoints,
    /// The linear system has more than one solution for another reason (too few distinct rays).
    RankDeficient,
}

impl std::fmt::Display for Degeneracy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Degeneracy::PureRotation => "pure rotation between the views (no parallax)",
            Degeneracy::CoplanarPoints => "all points lie on one plane",
            Degeneracy::RankDeficient => "the linear system is rank deficient",
        })
    }
}

#[derive(Debug, Error)]
pub enum ReconError {
    #[error("{what}: need at least {needed} points, got {got}")]
    TooFewPoints { what: &'static str, needed: usize, got: usize },
    #[error("{what}: the two point lists differ in length ({a} and {b})")]
    LengthMismatch { what: &'static str, a: usize, b: usize },
    #[error("{what}: point {index} is not finite")]
    NonFinite { what: &'static str, index: usize },
    #[error("{what}: points {first} and {second} are duplicates")]
    DuplicatePoints { what: &'static str, first: usize, second: usize },
    #[error("{what}: degenerate input: {kind}")]
    Degenerate { what: &'static str, kind: Degeneracy },
    #[error("{what}: {reason}")]
    Failed { what: &'static str, reason: String },
    #[error("camera {source_name}: {reason}")]
    BadCamera { source_name: String, reason: String },
    #[error("reading {path}: {reason}")]
    Io { path: String, reason: String },
}

pub type Result<T> = std::result::Result<T, ReconError>;
