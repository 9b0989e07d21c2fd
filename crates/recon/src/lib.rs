//! 3-D recovery with a known camera (paper §III-E) and extraction of MPEG-4 FAPs from 3-D feature points.

pub mod camera;
mod default_face;
pub mod error;
pub mod model;
pub mod pnp;
pub mod similarity;
pub mod synthetic;
pub mod two_view;

pub use camera::{Camera, Distortion, Intrinsics, StereoRig};
pub use error::{Degeneracy, ReconError};
pub use model::FaceModel3d;
pub use similarity::{fit_rigid, fit_similarity, Similarity, SimilarityFit};
