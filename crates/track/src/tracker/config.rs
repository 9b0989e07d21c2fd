//! The tracker's settings (paper §III-D): the Kalman filter's noise levels, the loss and
//! re-initialisation gates, the iris filter and the offline smoother, with the defaults a track file
//! made without a key reads with.

use serde::{Deserialize, Serialize};

use super::irises::IrisFilterConfig;

/// Which landmark model measures the face in each frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Landmarker {
    /// dlib's 68-point ERT ([`crate::ert`]) in the box the Kalman prediction gives, irises from the
    /// image ([`crate::iris`]).
    #[default]
    Ert,
    /// MediaPipe's face mesh ([`crate::mesh`]): BlazeFace, 468 mesh points on the rotated crop of the
    /// previous frame's mesh, the iris model on each eye; the 68 points are taken from the mesh.
    Mesh,
}

/// Tracker settings. Noise levels are standard deviations per frame; pose translations are in units
/// of the face scale (the pose's scale: pixels per unit of the model's RMS radius), shape coefficients
/// in units of the RMS radius.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackerConfig {
    /// The landmark model [`super::Tracker::with_default_models`] loads.
    #[serde(default)]
    pub landmarker: Landmarker,
    /// `true`: Kalman-PCA tracking; `false`: detection and landmarks on every frame, no smoothing.
    pub kalman: bool,
    /// Which face to follow on (re)detection: 0 = the largest, 1 = the second largest, ...
    pub face: usize,
    /// Measurement noise of the translation (fraction of the face scale).
    pub r_pos: f64,
    /// Acceleration noise of the translation (fraction of the face scale per frame²).
    pub q_pos: f64,
    /// Measurement noise of the log-scale.
    pub r_scale: f64,
    /// Acceleration noise of the log-scale (per frame²).
    pub q_scale: f64,
    /// Measurement noise of the in-plane angle (radians).
    pub r_angle: f64,
    /// Acceleration noise of the in-plane angle (radians per frame²).
    pub q_angle: f64,
    /// Measurement noise of each shape coefficient (RMS-radius units; ERT noise is about isotropic per
    /// point, so the same for every orthonormal mode).
    pub r_shape: f64,
    /// Acceleration noise of shape coefficient k, as a fraction of the mode's standard deviation √λ_k.
    pub q_shape: f64,
    /// Loss gate on the shape's squared Mahalanobis distance `Σ b²/λ` (about `modes` on average).
    pub shape_gate: f64,
    /// Loss gate on the out-of-model residual ([`crate::pca::Projection::residual`], RMS-radius units).
    pub residual_gate: f64,
    /// Re-initialisation gate on the normalised innovation squared (per state coordinate, averaged).
    pub nis_gate: f64,
    /// Normalised innovation squared (per coordinate) above which the filter's prior covariance is
    /// inflated before the update ([`super::kalman::CvFilter::update_adaptive`]); 0 = plain Kalman update.
    #[serde(default)]
    pub adapt_nis: f64,
    /// Loss gate on the measured face scale's change from the last frame's estimate (|Δ ln scale|):
    /// a face does not grow or shrink by this much between two frames, but an ERT started from a box
    /// that lags a fast move returns a larger shape, and the adaptive update would follow it (the box
    /// then grows with the shape: a runaway). Above the gate the track counts as lost and the frame is
    /// detected afresh; 0 = no gate.
    #[serde(default = "scale_gate")]
    pub scale_gate: f64,
    /// Change of the measured face scale (|Δ ln scale|) since the track's last (re)start or check
    /// above which the detector is run to check it: a box that creeps larger by less than
    /// [`TrackerConfig::scale_gate`] a frame runs away as well. A detected face whose box width agrees
    /// with the measured shape's within 0.2 (|Δ ln width|; detector boxes vary more than shapes)
    /// confirms the scale, and the check restarts from it; none, or one that disagrees, is a loss of
    /// track. 0 = no check.
    #[serde(default = "scale_check")]
    pub scale_check: f64,
    /// Distance of the measured pose from the predicted one (in face-scale units) above which the ERT
    /// runs a second time from the measured shape's box; 0 = never.
    #[serde(default = "refine_shift")]
    pub refine_shift: f64,
    /// Mean landmark move of that second pass (fraction of the inter-ocular distance) above which the
    /// track counts as lost.
    #[serde(default = "refine_loss_iod")]
    pub refine_loss_iod: f64,
    /// Smallest face box side in pixels the track may shrink to.
    pub min_box: f32,
    /// Locate the irises in every tracked frame.
    #[serde(default = "yes")]
    pub irises: bool,
    /// Smoothing of the irises in the eye frames (Kalman mode only).
    #[serde(default)]
    pub iris_filter: IrisFilterConfig,
    /// Offline smoothing (Kalman mode only): record every frame's measurement so that
    /// [`super::Tracker::smooth`] can run the fixed-interval RTS smoother over the whole track;
    /// [`super::Tracker::track_video`] then returns the smoothed landmarks. Off for live input (it needs the
    /// future frames).
    #[serde(default)]
    pub smooth: bool,
    /// Process-noise multiplier of the offline pass ([`super::Tracker::smooth`]); 1 = the forward filter's model.
    #[serde(default = "smooth_q")]
    pub smooth_q: f64,
    /// The same for the shape coefficients and out-of-model offsets (non-rigid motion: mouth, blinks).
    #[serde(default = "smooth_q_shape")]
    pub smooth_q_shape: f64,
    /// The offline pass's adaptive-update gate (as [`TrackerConfig::adapt_nis`]; 0 = plain update).
    #[serde(default = "smooth_adapt_nis")]
    pub smooth_adapt_nis: f64,
    /// Let the offline pass run through the forward filter's restarts (a re-initialisation on a large
    /// innovation, or a loss re-detected in the same frame) instead of starting afresh there: the
    /// adaptive update follows the jump, and the frames either side are smoothed together.
    #[serde(default)]
    pub smooth_across_restarts: bool,
    /// Smooth and output the out-of-model part of the measured shapes too ([`crate::pca::Projection::offsets`]),
    /// not only the shape model's modes: the person-specific detail the modes miss.
    #[serde(default = "yes")]
    pub smooth_offsets: bool,
    /// Searching for a face that is not there costs a whole-frame detection per frame (the detector
    /// chain, ~0.5 s a frame at 960×540): after this many frames in a row without one, the tracker
    /// searches only every [`TrackerConfig::search_every`]-th frame until it finds a face again.
    #[serde(default = "search_patience")]
    pub search_patience: usize,
    /// While searching past [`TrackerConfig::search_patience`]: detect on one frame in this many
    /// (1 = every frame). A face that appears is found at most `search_every − 1` frames late. Per-frame
    /// tracking (`kalman` off) always detects on every frame.
    #[serde(default = "search_every")]
    pub search_every: usize,
}

fn search_patience() -> usize {
    3
}

fn search_every() -> usize {
    4
}

fn smooth_q() -> f64 {
    TrackerConfig::default().smooth_q
}

fn smooth_q_shape() -> f64 {
    TrackerConfig::default().smooth_q_shape
}

fn smooth_adapt_nis() -> f64 {
    TrackerConfig::default().smooth_adapt_nis
}

fn yes() -> bool {
    true
}

fn scale_gate() -> f64 {
    TrackerConfig::default().scale_gate
}

fn scale_check() -> f64 {
    TrackerConfig::default().scale_check
}

fn refine_shift() -> f64 {
    TrackerConfig::default().refine_shift
}

fn refine_loss_iod() -> f64 {
    TrackerConfig::default().refine_loss_iod
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            landmarker: Landmarker::Ert,
            kalman: true,
            face: 0,
            r_pos: 0.02,
            q_pos: 0.01,
            r_scale: 0.02,
            q_scale: 0.005,
            r_angle: 0.02,
            q_angle: 0.005,
            r_shape: 0.04,
            q_shape: 0.1,
            shape_gate: 3.0,
            residual_gate: 0.12,
            nis_gate: 40.0,
            adapt_nis: 4.0,
            scale_gate: 0.12,
            scale_check: 0.1,
            refine_shift: 0.05,
            refine_loss_iod: 0.1,
            min_box: 16.0,
            irises: true,
            iris_filter: IrisFilterConfig::default(),
            smooth: false,
            smooth_q: 4.0,
            smooth_q_shape: 4.0,
            smooth_adapt_nis: 4.0,
            smooth_across_restarts: false,
            smooth_offsets: true,
            search_patience: search_patience(),
            search_every: search_every(),
        }
    }
}

impl TrackerConfig {
    /// Detection + ERT on every frame, no filter (dlib's per-frame pipeline).
    pub fn per_frame() -> Self {
        TrackerConfig { kalman: false, ..Self::default() }
    }

    /// The Kalman tracker with the offline RTS smoother (for files: `mpeg4face track`'s default).
    pub fn offline() -> Self {
        TrackerConfig { smooth: true, ..Self::default() }
    }
}

impl TrackerConfig {
    /// Per state coordinate (pose, then one per shape mode of variance `eigenvalues`): the
    /// measurement variance and the acceleration standard deviation at face scale `s` (pixels per
    /// RMS radius).
    pub(crate) fn noise(&self, eigenvalues: &[f64], s: f64) -> Vec<(f64, f64)> {
        let c = self;
        let mut v = vec![
            ((c.r_pos * s).powi(2), c.q_pos * s),
            ((c.r_pos * s).powi(2), c.q_pos * s),
            (c.r_scale.powi(2), c.q_scale),
            (c.r_angle.powi(2), c.q_angle),
        ];
        v.extend(eigenvalues.iter().map(|l| (c.r_shape.powi(2), c.q_shape * l.sqrt())));
        v
    }
}
