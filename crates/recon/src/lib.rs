//! 3-D recovery with a known camera (paper §III-E) and extraction of MPEG-4 FAPs from 3-D feature
//! points (paper §II-C).
//!
//! - [`camera`]: pinhole intrinsics, radial distortion k1/k2, extrinsics, JSON camera and rig files.
//! - [`two_view`]: essential matrix (8-point, Hartley, RANSAC), R|t (eqs. 3–4, cheirality),
//!   triangulation (eq. 5) and refinement, scale from known points ([`similarity`]).
//! - [`pnp`]: head pose from one calibrated view (DLT + Levenberg–Marquardt), FAPs 48–50.
//! - [`model`]: the 68-landmark 3-D face (built-in default derived from menpo3d "james", BSD-3).
//! - [`faps`]: iBUG 68 + irises → FDP feature points → the paper's 51 FAPs (44 observable).
//! - [`neutral`]: automatic choice of the neutral frame.
//! - [`gaze`]: eyeball FAPs of a whole track re-centred on a robust rest pupil, gated by the
//!   oculomotor range and binocular agreement, de-spiked.
//! - [`pipeline`]: whole tracks for the CLI: one view, stereo, two-view SfM of the neutral face.
//! - [`synthetic`]: scenes with exact ground truth for tests and measurements.
//!
//! ## Accuracy on synthetic ground truth
//! Noise-free input is recovered to better than 1e-6 relative everywhere (tests
//! `noise_free_*`, `known_faps_*`, property tests over random motions and cameras). With Gaussian
//! noise on the 2-D points (68 landmarks, face ≈ 250 px wide, f = 500–1500 px):
//!
//! | measurement (`cargo test -p recon -- --nocapture`) | σ = 0.5 px | σ = 1 px |
//! |---|---|---|
//! | PnP head rotation, mean (worst of 100) | 0.125° (0.31°) | 0.25° (0.63°) |
//! | PnP translation, mean relative | 0.085 % | 0.17 % |
//! | two-view (head turned 15–25° before a fixed camera): median rotation error | 1.3° | 2.7° |
//! | two-view: median translation-direction error | 0.67° | 1.3° |
//! | two-view: median 3-D RMS after the 6-point similarity | 2.7 mm | 5.4 mm |
//! | two-view: scenes off by > 5° (rotation–translation ambiguity) | 2 % | 18 % |
//!
//! Two-view geometry of a face-sized object under a narrow field of view is ill-conditioned: the
//! error is dominated by the rotation–translation ambiguity, not by the algorithm (the Sampson
//! optimum starting from the true pose shows the same spread). With 20 % gross outliers at 0.5 px:
//! median 3.2° / 2.0° / 5.0 mm, 35 % of scenes off by > 5°.
//!
//! FAP error (mean absolute, in FAP units; AU for rotations) with stereo (f = 1000 px, 120 mm
//! baseline, face at 600 mm) and with one view (PnP against the neutral shape, each ray lifted to
//! the neutral depth), 30 random frames of the 44 observable FAPs at a quarter of their range:
//!
//! | FAP group | stereo 0.5 px | stereo 1 px | one view 0.5 px | one view 1 px |
//! |---|---|---|---|---|
//! | 2 jaw, chin, inner lips (in-plane) | 26 | 52 | 19 | 31 |
//! | 2 depth FAPs 14, 16, 17 | 98 | 183 | 115 (unobservable) | 115 |
//! | 3 eyelids (IRISD) | 43 | 86 | 32 | 63 |
//! | 3 eyeball yaw/pitch (AU) | 2800 | 5590 | 2310 | 4540 |
//! | 4 eyebrows (ENS, ES) | 6.5 | 13 | 4.6 | 9.0 |
//! | 7 head pitch/yaw/roll (AU) | 373 | 746 | 122 | 236 |
//! | 8 outer lips | 40 | 64 | 29 | 41 |
//!
//! (The one-view figures assume the subject's neutral shape is known exactly, as it is in these
//! synthetic scenes; stereo needs no shape prior. Random FAPs at a quarter of their range have a mean
//! magnitude of about 115–135 FAPU, so the depth FAPs from one view are pure guesswork.)
//!
//! The tests `*_stay_within_measured_bounds` fail if these grow beyond about twice the figures.
//!
//! ## Speed per frame (68 landmarks)
//! `cargo bench -p recon --bench per_frame`: each path next to the code as it was before the speed
//! work (`benches/per_frame/baseline.rs`) in the same run, after checking that both give the same
//! answer. Thread CPU time (`cpu_*` rows; the shared 2-core machine had a load average of ≈ 9):
//!
//! | path | now | before | target |
//! |---|---|---|---|
//! | PnP head pose (DLT + LM) | 12 µs | 33 µs | ≤ 50 µs |
//! | stereo triangulation + FAP extraction | 8.4 µs | 34 µs | ≤ 20 µs |
//!
//! Wall time under that load: PnP 29 µs (75 before), triangulation 17 µs (56), FAP extraction
//! 5.0 µs (13.4), the two together 16.5 µs (67). Where it came from: triangulation corrects each
//! pair onto its optimal epipolar match (Lindstrom's niter2) so eq. 5 is already the
//! reprojection optimum and Gauss–Newton is only a fallback; PnP's DLT is a 4 × 4 Schur
//! complement instead of a 12 × 12 eigenproblem and its LM evaluates cost and normal equations in
//! one pass and stops on the step size; FAP extraction works on arrays instead of ordered maps.

pub mod camera;
mod default_face;
pub mod error;
pub mod faps;
pub mod gaze;
pub mod model;
pub mod neutral;
pub mod pipeline;
pub mod pnp;
pub mod similarity;
pub mod synthetic;
pub mod two_view;

pub use camera::{Camera, Distortion, Intrinsics, StereoRig};
pub use error::{Degeneracy, ReconError};
pub use faps::{
    extract_faps, extract_faps_from_landmarks, FdpSource, NeutralFace, IBUG_TO_FDP, UNOBSERVABLE_FAPS,
};
pub use gaze::{stabilise_gaze, GazeOptions, GazeReject, GazeReport};
pub use model::FaceModel3d;
pub use neutral::{select_neutral, NeutralChoice};
pub use pnp::{solve_pnp, HeadAngles, HeadPose, PnpOptions};
pub use similarity::{fit_rigid, fit_similarity, Similarity, SimilarityFit};
pub use two_view::{
    essential_ransac, reconstruct, recover_pose, triangulate, triangulate_pixels, RelativePose,
    TwoViewOptions,
};
