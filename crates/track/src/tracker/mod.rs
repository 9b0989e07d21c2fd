//! Face tracking in video (paper §III-D): a Kalman filter in the PCA subspace of the aligned shape
//! predicts each frame's face, seeds the landmark search there and smooths the output; loss of track is
//! detected and recovered by face detection.
//!
//! State: the [`ShapePca`] coefficients `b_k` of the shape plus its similarity pose (tx, ty in pixels,
//! log-scale, angle), each with a velocity (constant-velocity model, [`kalman::CvFilter`]). Per frame:
//! 1. predict the state one frame ahead and rebuild the predicted landmarks;
//! 2. derive from them the face box in the dlib HOG convention the 68-point ERT was trained with
//!    ([`crate::detect::adapter::dlib_box_from_landmarks`], fitted on the dlib boxes of
//!    `tests/fixtures/ert_dlib_reference.json`) — no detection while the track holds;
//! 3. run the ERT ([`crate::ert::ShapePredictor`]) in that box, project its landmarks into the state
//!    space ([`ShapePca::project`]) — the measurement;
//! 4. gate: the shape must be plausible under the model (Mahalanobis distance `Σ b²/λ` and the
//!    out-of-model residual below their gates) and the box on the image. A large innovation (normalised
//!    innovation squared above its gate: a fast move the prediction missed) gets one more ERT pass from
//!    the measured shape's own box and, if that is plausible, re-initialises the filter there;
//!    an implausible shape, a box off the image or a failed re-try is a **loss of track**, and the same
//!    frame is searched again by the detector (the largest face, or the `face`-th largest); so is a
//!    measured face scale more than [`TrackerConfig::scale_gate`] (0.12 in log-scale, ≈ 13%) from
//!    the last frame's, and one that has drifted more than [`TrackerConfig::scale_check`] (0.1) from
//!    the last (re)start or check is checked by the detector — on the tracked box's neighbourhood
//!    only, scaled to a small face, about half a whole frame's detection cost at 720×576 (a face
//!    whose box agrees confirms it, otherwise the track is lost):
//!    an ERT started from a box that lags a fast head shake returns a larger face, the adaptive update
//!    followed it and the box grew with it (d12, frames 37–41: the eye distance ran from 131 to
//!    194 px while per-frame ERT's stayed at 119–125; mean distance from per-frame ERT 7.8% IOD
//!    forward, 2.92% with the two gates; on the other clips the check runs 0–9 times per clip and
//!    never loses the track);
//!    A measurement whose pose is more than [`TrackerConfig::refine_shift`] of the face scale from the
//!    prediction (fast motion: the ERT started from a box off the face) gets a second ERT pass from
//!    its own box; if that pass moves the landmarks by more than [`TrackerConfig::refine_loss_iod`] of
//!    the eye distance the fit is not converging on a face and the track counts as lost;
//! 5. update the filter — adaptively: a coordinate whose innovation is improbable under the
//!    constant-velocity model gets its prior covariance inflated first
//!    ([`kalman::CvFilter::update_adaptive`], gate [`TrackerConfig::adapt_nis`]), so fast moves are
//!    followed without lag while steady motion is smoothed fully; the output landmarks are the
//!    filtered state's shape.
//!
//! With `kalman: false` ([`TrackerConfig::per_frame`]) every frame is detected afresh and the ERT runs in
//! the detector's box, as dlib's usual per-frame pipeline does — the baseline [`jitter`] compares with.
//!
//! **Offline smoothing** ([`TrackerConfig::smooth`], `mpeg4face track`'s default on a file;
//! `--no-smooth` and `--stdin`/live input keep the causal filter above): each tracked frame's
//! measurement is recorded — pose, shape coefficients and the out-of-model offsets
//! ([`Projection::offsets`], the person-specific detail 20 modes miss) — and at the end of the video
//! [`Tracker::smooth`] filters each run between two filter (re)starts forward again and backward with
//! the fixed-interval Rauch–Tung–Striebel smoother ([`kalman::rts_smooth`]), so every frame's estimate
//! uses the frames after it as well: no lag, so the process noise can be 4× the causal filter's
//! ([`TrackerConfig::smooth_q`], [`TrackerConfig::smooth_q_shape`]). The track's loss/re-detection
//! decisions and the irises are the forward pass's (the irises are image measurements located from the
//! forward landmarks; they are not moved).
//!
//! History of the forward filter (`mpeg4face track VIDEO --jitter-report`; jitter in % of the
//! outer-eye-corner distance, ratio Kalman / per-frame detection + ERT): the plain filter gave 0.37 on
//! carphone, 0.35–0.55 on most LivePortrait clips, 0.89 on d11 and 0.92 on d12, where it drifted off
//! the face (distance from per-frame ERT 58.6% IOD). The adaptive update (gate 4) and the refinement
//! pass (shift 0.05) brought d12 to 7.7% (`cargo test -p track --release --test tracker -- --ignored
//! sweep_adaptive --nocapture`) at 0.04–0.08 of ratio on d10, d14, d20. Known fragility: the
//! gate/shift pairs (4, 0.1) and (9, 0.05) let the track drift on carphone (distance 21%); (4, 0.05)
//! does not, on any clip here.
//!
//! Measured with the smoother (`cargo test -p track --release --test tracker -- --ignored
//! smoother_jitter_table --nocapture`, the same figures as `--jitter-report`; "dist" = mean distance
//! from per-frame ERT, % IOD): jitter ratio forward → smoothed, dist forward → smoothed —
//! carphone 0.42 → 0.28 (3.74 → 3.15%), d0 0.39 → 0.24 (1.16 → 0.72%), d3 0.37 → 0.23 (1.52 → 0.63%),
//! d10 0.60 → 0.36 (2.04 → 1.45%), d11 0.87 → 0.76 (1.72 → 0.75%), d12 0.96 → 0.84 (2.92 → 2.67%;
//! before the scale gates 0.98 → 0.84, 7.78 → 7.48%),
//! d13 0.52 → 0.29 (1.69 → 0.73%), d14 0.59 → 0.36 (1.41 → 0.87%), d18 0.35 → 0.19 (1.52 → 0.91%),
//! d19 0.44 → 0.24 (1.50 → 1.02%), d20 0.56 → 0.38 (1.61 → 0.77%), d6 0.58 → 0.38 (2.40 → 1.71%),
//! d9 0.51 → 0.35 (1.62 → 0.78%): under half of per-frame on carphone and 10 of the 12 LivePortrait
//! clips, and closer to per-frame ERT on all. On LFPW faces moved with known landmarks
//! (`MOVING_FACES=4 cargo test -p track --release --test tracker moving -- --nocapture`) NME68 is
//! 1.87% smoothed, 2.30% forward, 1.88% per-frame, and the jitter of the error 0.53 / 0.76 / 0.81: the
//! forward filter's loss there was mostly the 20-mode subspace (per-frame ERT projected on it: 2.08%),
//! which the offsets restore. Without the offsets the smoother's NME is 2.09% (same jitter); with the
//! causal filter's noise (× 1) 2.19%.
//!
//! What remains on d11 and d12 is rigid head motion. Split of the jitter into the similarity pose
//! moving the mean shape and the shape coefficients at a fixed pose (same test): d11 per-frame 2.59
//! rigid / 1.43 shape, smoothed 2.15 / 0.76 — the non-rigid part is halved, the rigid part only 0.83×;
//! d12 per-frame 14.3 / 2.5, smoothed 12.0 / 2.5. d12 is fast head shaking whose per-frame motion is
//! 13.9% IOD between distinct frames, and 38 of its 182 frame pairs are repeated frames (mean grey
//! difference < 0.3 of 255 on a 64×64 thumbnail; per-frame ERT moves 0.8% IOD across them): the video
//! itself stutters, so its second difference (14.4% IOD) is mostly real motion — on the triples with
//! no repeated frame per-frame jitter is still 14.1%. d11 has no repeated frames and sustained fast
//! motion. Forcing the ratio down there costs accuracy (measured without the offsets): a plain
//! (non-adaptive) offline update, noise × 2, run across restarts ([`TrackerConfig::smooth_across_restarts`])
//! gives d12 0.35 but moves it to 9.6% from per-frame (lag), and the causal filter's process noise
//! (× 1) gives no lower d11 jitter (0.76) at 1.69% distance. Lower shape process noise
//! (× 1 instead of × 4) trims the shape jitter (d0 0.24 → 0.17) but lags the eyes and mouth (eye-shape
//! distance from per-frame d0 0.50 → 0.58%, d10 0.57 → 0.64%, mouth on d11 0.46 → 0.70%), so the
//! default keeps pose and shape at × 4.
//!
//! **How low can the jitter go on d11 and d12** (`cargo test -p track --release --test tracker --
//! --ignored jitter_floor_analysis --nocapture`): the per-frame trajectories split into motion and
//! white noise three ways — the GCV-optimal Whittaker smoother of order 2 (constant velocity, what the
//! RTS smoother models) and 3 (constant acceleration), whose fit plus simulated white noise of the
//! estimated σ reproduces per-frame's jitter within 5% (d12: on its distinct frames), and the
//! spectrum (white noise is at most the power next to Nyquist). On d11 the motion's own jitter is 0.80 (order 3) – 0.88
//! (order 2) of per-frame's, the spectral floor of the RMS jitter ratio 0.75: the head moves at
//! 2.5–5 Hz with 20× the noise power, and that motion alone has more than half of per-frame's
//! jitter. The smoother is already there (0.76, RMS 0.75, 0.53–0.62% IOD from the fit), the adaptive
//! gate does not switch it off (gate 0: 0.756), and halving per-frame's jitter takes λ × 256–512 on the
//! fit: an estimated RMS error of 2.4–3.1% IOD against per-frame's 0.4–0.6%. d12 repeats 38 of its 183
//! frames (mean |Δ byte| under 0.5 of 255, none byte-identical); on the 145 distinct frames, the video's real
//! motion, the floor is 0.69–0.85 and halving costs 4.7–5.8% RMS error against per-frame's 2.5–3.4%.
//! On all frames the stalls on repeated frames count as noise to a white-noise model (floor
//! 0.41–0.59); a track moving through them would be off the picture there by half a step (≈ 7% IOD),
//! so repeated frames are not treated specially. Before the scale gates the forward track limited
//! d12 (7.3–7.7% IOD from the fitted motion where per-frame ERT is 1.3–2.5%); with them it is
//! 3.0–3.8% (29 losses, each re-detected in its frame), at the same jitter ratio (0.83). The
//! constant-acceleration model fits d11 and d12's distinct frames slightly better by GCV (score
//! 2.31 against 2.34 px², 44.0 against 45.8) but leaves a floor above 0.5 as well. So
//! the issue's "half of per-frame" target is not reachable on d11 or d12 without losing accuracy; it
//! is met on the other 9 clips of the table. The moving LFPW faces show the same with known truth:
//! their true motion's own jitter is 0.93–0.97 of per-frame's, and the smoothed track lands on it
//! (0.94–0.95, NME 1.87% against per-frame's 1.88%; its error's jitter is 0.66 of per-frame's).
//!
//! Output: [`Track`] (serde JSON `{fps, width, height, method, model, frames: [{index, time, landmarks,
//! irises, iris_radii, iris_confidence, box, confidence}]}`); the irises are located in each frame from its output
//! landmarks ([`crate::iris`]), those below [`IrisFilterConfig::min_confidence`] dropped, and in Kalman
//! mode filtered in the eye frames ([`irises`], measurement noise scaled by 1/confidence).
//! `iris_radii` and `iris_confidence` are optional keys: absent when `irises` is `null`, and tracks
//! written without them still read.

pub mod irises;
pub mod kalman;
pub mod pca;

use std::time::{Duration, Instant};

use image::{GrayImage, Rgb, RgbImage};
use serde::{Deserialize, Serialize};

use crate::detect::adapter::dlib_box_from_landmarks;
use crate::detect::{FaceDetector, FallbackDetector};
use crate::ert::{grey_like_dlib, ShapePredictor};
use crate::iris::{locate_irises_near, IrisParams, IrisSearch};
use crate::landmarks::{FaceBox, Point2};
use crate::shape::Similarity2;
use crate::video::{Frame, VideoError, VideoReader};

pub use irises::{IrisFilterConfig, IrisSmoother};
use kalman::CvFilter;
pub use pca::{Projection, ShapePca, ShapePcaError};

/// Tracker settings. Noise levels are standard deviations per frame; pose translations are in units
/// of the face scale (the pose's scale: pixels per unit of the model's RMS radius), shape coefficients
/// in units of the RMS radius.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackerConfig {
    /// `true`: Kalman-PCA tracking; `false`: detection and ERT on every frame, no smoothing.
    pub kalman: bool,
    /// Which face to follow on (re)detection: 0 = the largest, 1 = the second largest, ...
    pub face: usize,
    /// Measurement noise of the translation (fraction of the face scale).
    pub r_pos: f64,
    /// Acceleration noise of the translation (fraction of the face scale per frame²).
    pub q_pos: f64,
    /// Measurement / acceleration noise of the log-scale.
    pub r_scale: f64,
    pub q_scale: f64,
    /// Measurement / acceleration noise of the in-plane angle (radians).
    pub r_angle: f64,
    pub q_angle: f64,
    /// Measurement noise of each shape coefficient (RMS-radius units; ERT noise is about isotropic per
    /// point, so the same for every orthonormal mode).
    pub r_shape: f64,
    /// Acceleration noise of shape coefficient k, as a fraction of the mode's standard deviation √λ_k.
    pub q_shape: f64,
    /// Loss gate on the shape's squared Mahalanobis distance `Σ b²/λ` (about `modes` on average).
    pub shape_gate: f64,
    /// Loss gate on the out-of-model residual ([`Projection::residual`], RMS-radius units).
    pub residual_gate: f64,
    /// Re-initialisation gate on the normalised innovation squared (per state coordinate, averaged).
    pub nis_gate: f64,
    /// Normalised innovation squared (per coordinate) above which the filter's prior covariance is
    /// inflated before the update ([`kalman::CvFilter::update_adaptive`]); 0 = plain Kalman update.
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
    /// [`Tracker::smooth`] can run the fixed-interval RTS smoother over the whole track;
    /// [`Tracker::track_video`] then returns the smoothed landmarks. Off for live input (it needs the
    /// future frames).
    #[serde(default)]
    pub smooth: bool,
    /// Process-noise multiplier of the offline pass ([`Tracker::smooth`]); 1 = the forward filter's model.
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
    /// Smooth and output the out-of-model part of the measured shapes too ([`Projection::offsets`]),
    /// not only the shape model's modes: the person-specific detail the modes miss.
    #[serde(default = "yes")]
    pub smooth_offsets: bool,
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

/// One frame of a [`Track`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackFrame {
    pub index: usize,
    /// Presentation time in seconds.
    pub time: f64,
    /// The 68 iBUG landmarks (0-based pixels), `null` when no face is tracked in this frame.
    pub landmarks: Option<Vec<Point2>>,
    /// Two iris centres `[left, right]` (subject's left first, [`crate::iris`]); `null` without a face,
    /// or when either eye is closed or shows no iris.
    pub irises: Option<[Point2; 2]>,
    /// The two irises' radii and confidences, beside `irises` (JSON keys `iris_radii` and
    /// `iris_confidence`; both absent when `irises` is `null`). The field keeps its first member's
    /// name so that frames written before the confidence existed, and code building them, still work.
    #[serde(flatten)]
    pub iris_radii: Option<IrisDetail>,
    /// The dlib-convention box the ERT ran in.
    #[serde(rename = "box")]
    pub face_box: Option<FaceBox>,
    /// 1 for a typical face shape and a well-predicted measurement, falling to 0 at the loss gates.
    pub confidence: f32,
}

/// Per-iris details of a [`TrackFrame`], `[left, right]` like its `irises`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IrisDetail {
    /// Radii in pixels.
    #[serde(rename = "iris_radii")]
    pub radii: [f32; 2],
    /// 0–1, how clearly each iris was seen ([`crate::iris::Iris::confidence`]): a consumer that needs
    /// one robust iris position (e.g. the neutral pupil) can take a confidence-weighted median over
    /// several frames. 0 in tracks written before the field existed.
    #[serde(rename = "iris_confidence", default)]
    pub confidence: [f32; 2],
}

/// A whole tracked video.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub fps: f64,
    pub width: u32,
    pub height: u32,
    /// e.g. `"ert+kalman-pca"` (forward filter), `"ert+kalman-pca+rts"` (smoothed) or `"ert-per-frame"`.
    pub method: String,
    /// The landmark and shape models used.
    pub model: String,
    pub frames: Vec<TrackFrame>,
}

impl Track {
    /// Frames with a face.
    pub fn tracked_frames(&self) -> usize {
        self.frames.iter().filter(|f| f.landmarks.is_some()).count()
    }

    /// Per-frame rows for [`crate::io::format_sequence_csv`].
    pub fn csv_rows(&self) -> Vec<crate::io::SequenceRow> {
        self.frames
            .iter()
            .map(|f| crate::io::SequenceRow { index: f.index, time_s: f.time, points: f.landmarks.clone() })
            .collect()
    }
}

/// Counters and times accumulated by a [`Tracker`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackerStats {
    pub frames: usize,
    pub detections: usize,
    pub detect_time: Duration,
    pub landmark_calls: usize,
    pub landmark_time: Duration,
    /// Times the track was lost (and detection searched again).
    pub losses: usize,
    /// Times a large innovation re-initialised the filter without a detection.
    pub reinits: usize,
    /// Second ERT passes after a measurement far from the prediction.
    pub refines: usize,
    /// Detector runs checking a drifted face scale ([`TrackerConfig::scale_check`]).
    pub scale_checks: usize,
    /// Time spent converting frames to grey.
    pub grey_time: Duration,
    /// Time spent locating irises.
    pub iris_time: Duration,
    /// Eye searches by kind: `[window, whole eye (asked for), whole eye (the window's best on its
    /// border)]` ([`crate::iris::IrisSearch`]).
    pub iris_searches: [usize; 3],
}

const POSE: usize = 4;

/// The filter state: pose coordinates then shape coefficients.
#[derive(Clone, Debug)]
struct State {
    filters: Vec<CvFilter>,
}

/// One tracked frame's measurement as the filter took it, for the offline smoother: `start` when it
/// (re)started the filter, the state-space measurement (angle unwrapped next to the filter's) and the
/// face scale its noise was set at.
#[derive(Clone, Debug)]
struct Measured {
    start: bool,
    z: Vec<f64>,
    scale: f64,
    /// [`Projection::offsets`], flattened `x0 y0 x1 y1 …`.
    offsets: Vec<f64>,
}

/// Why a measurement was refused.
enum Reject {
    Implausible,
    Innovation,
}

/// The Kalman-PCA face tracker (see the module doc).
pub struct Tracker {
    pub config: TrackerConfig,
    pca: ShapePca,
    ert: ShapePredictor,
    detector: Box<dyn FaceDetector>,
    state: Option<State>,
    pub stats: TrackerStats,
    model_name: String,
    method: LandmarkMethod,
    irises: IrisSmoother,
    /// The last located (unsmoothed) irises, where the next frame's search is centred, and the
    /// frames since the last search of the whole eye.
    near_irises: [Option<Point2>; 2],
    since_full_iris_search: usize,
    /// With [`TrackerConfig::smooth`]: one entry per processed frame, `None` where no filtered shape
    /// was output; `pending` is the current frame's until it is pushed.
    history: Vec<Option<Measured>>,
    /// Log-scale at the track's last (re)start or detector check ([`TrackerConfig::scale_check`]).
    checked_scale: f64,
    pending: Option<Measured>,
}

/// How far (|Δ ln width|) a detected face's box may be from the measured shape's to confirm a drifted
/// scale ([`TrackerConfig::scale_check`]): detector boxes vary more than shapes do.
const SCALE_CHECK_AGREEMENT: f32 = 0.2;

/// The scale check's detector sees the tracked box's neighbourhood, this many box sides either
/// side of its centre (room for a face twice the box)...
const NEAR_MARGIN: f32 = 1.0;
/// ... scaled so the box is this many pixels wide (dlib's HOG window is 80 px).
const NEAR_FACE_PX: f32 = 160.0;

/// A tracked iris is searched round its last position ([`crate::iris::locate_iris_near`]); every
/// this many frames the whole eye is searched again, so a wrong disc cannot hold the track.
const FULL_IRIS_SEARCH_EVERY: usize = 8;

/// Which landmark model the tracker runs in each frame's box.
#[derive(Clone, Debug)]
pub enum LandmarkMethod {
    /// dlib's 68-point ERT ([`crate::ert`]).
    Ert,
    /// The enhanced ASM from the box's mean shape ([`crate::asm`]).
    Asm(crate::asm::AsmModel),
    /// The paper's coarse-to-fine locator refined by the ASM ([`crate::c2f`]).
    C2f(crate::asm::AsmModel),
}

/// The `model` string of a [`Track`]: which landmark model, shape model and detector made it.
fn model_description(method: &LandmarkMethod, pca: &ShapePca, detector: &str) -> String {
    let landmarks = match method {
        LandmarkMethod::Ert => "ERT: dlib shape_predictor_68_face_landmarks".to_string(),
        LandmarkMethod::Asm(m) => format!("enhanced ASM ({} points) from {}", m.box_mean.len(), m.source),
        LandmarkMethod::C2f(m) => format!(
            "coarse-to-fine organ locator (region-grown irises, projections, lip Fisher + template) refined by \
             the enhanced ASM ({} points) from {}",
            m.box_mean.len(),
            m.source
        ),
    };
    format!("{landmarks}; shape PCA: {} modes from {}; detector: {detector}", pca.n_modes(), pca.source)
}

fn pose_coords(p: &Similarity2) -> [f64; 4] {
    [p.tx, p.ty, p.scale().ln(), p.angle()]
}

fn flat(offsets: &[[f64; 2]]) -> Vec<f64> {
    offsets.iter().flatten().copied().collect()
}

fn pose_from(c: &[f64]) -> Similarity2 {
    let s = c[2].exp();
    Similarity2 { a: s * c[3].cos(), b: s * c[3].sin(), tx: c[0], ty: c[1] }
}

impl Tracker {
    /// A tracker with the given models and detector.
    pub fn new(
        config: TrackerConfig,
        pca: ShapePca,
        ert: ShapePredictor,
        detector: Box<dyn FaceDetector>,
    ) -> Self {
        let model_name = model_description(&LandmarkMethod::Ert, &pca, detector.name());
        let iris_filter = config.iris_filter;
        Tracker {
            config,
            pca,
            ert,
            detector,
            state: None,
            stats: TrackerStats::default(),
            model_name,
            method: LandmarkMethod::Ert,
            irises: IrisSmoother::new(iris_filter),
            near_irises: [None, None],
            since_full_iris_search: 0,
            history: Vec::new(),
            pending: None,
            checked_scale: 0.0,
        }
    }

    /// dlib's model from its Debian path, the committed shape PCA and the SeetaFace-then-Haar detector.
    pub fn with_default_models(config: TrackerConfig) -> Result<Self, String> {
        let ert = ShapePredictor::load(ShapePredictor::default_path()).map_err(|e| e.to_string())?;
        let pca = ShapePca::default_model().map_err(|e| e.to_string())?;
        let det = FallbackDetector::seeta_then_haar()?;
        Ok(Self::new(config, pca, ert, Box::new(det)))
    }

    pub fn method(&self) -> &'static str {
        match (&self.method, self.config.kalman) {
            (LandmarkMethod::Ert, true) => "ert+kalman-pca",
            (LandmarkMethod::Ert, false) => "ert-per-frame",
            (LandmarkMethod::Asm(_), true) => "asm+kalman-pca",
            (LandmarkMethod::Asm(_), false) => "asm-per-frame",
            (LandmarkMethod::C2f(_), true) => "c2f+kalman-pca",
            (LandmarkMethod::C2f(_), false) => "c2f-per-frame",
        }
    }

    pub fn model(&self) -> &str {
        &self.model_name
    }

    pub fn pca(&self) -> &ShapePca {
        &self.pca
    }

    /// Forgets the current track (the next frame starts with detection).
    pub fn reset(&mut self) {
        self.state = None;
        self.irises.reset();
        self.near_irises = [None, None];
    }

    /// Whether a track is currently held.
    pub fn is_tracking(&self) -> bool {
        self.state.is_some()
    }

    fn landmarks(&mut self, rgb: &RgbImage, grey: &GrayImage, face: &FaceBox) -> Vec<Point2> {
        let t = Instant::now();
        let l = match &self.method {
            LandmarkMethod::Ert => self.ert.predict(grey, face).points,
            LandmarkMethod::Asm(m) => m.fit_in_box(grey, face),
            LandmarkMethod::C2f(m) => crate::c2f::locate(rgb, grey, face, m).points,
        };
        self.stats.landmark_time += t.elapsed();
        self.stats.landmark_calls += 1;
        l
    }

    /// Switches the landmark method (ERT by default); the [`Tracker::model`] string follows.
    pub fn set_method(&mut self, method: LandmarkMethod) {
        self.model_name = model_description(&method, &self.pca, self.detector.name());
        self.method = method;
    }

    fn detect(&mut self, rgb: &RgbImage) -> Option<FaceBox> {
        let t = Instant::now();
        let grey = crate::detect::to_grey(rgb);
        let faces = self.detector.detect(&grey);
        self.stats.detect_time += t.elapsed();
        self.stats.detections += 1;
        let adapter = self.detector.dlib_adapter();
        faces.get(self.config.face).map(|d| adapter.apply(&d.face))
    }

    /// The detector run on the neighbourhood of `around` only (the scale check), scaled so the
    /// face is about [`NEAR_FACE_PX`] wide: a fraction of a whole frame's detection cost. The
    /// detection nearest `around`'s centre, in frame pixels and the landmark model's convention —
    /// the tracked face's, whatever other faces the frame holds.
    fn detect_near(&mut self, rgb: &RgbImage, around: &FaceBox) -> Option<FaceBox> {
        let t = Instant::now();
        let (w, h) = rgb.dimensions();
        let side = around.width.max(around.height);
        let [cx, cy] = around.centre();
        let half = NEAR_MARGIN * side;
        let (x0, y0) = ((cx - half).floor().max(0.0) as u32, (cy - half).floor().max(0.0) as u32);
        let (x1, y1) = ((cx + half).ceil().min(w as f32) as u32, (cy + half).ceil().min(h as f32) as u32);
        if !side.is_finite() || x1 < x0 + 16 || y1 < y0 + 16 {
            return None;
        }
        let crop = image::imageops::crop_imm(rgb, x0, y0, x1 - x0, y1 - y0).to_image();
        let s = (NEAR_FACE_PX / side).min(1.0);
        let (cw, ch) = (((x1 - x0) as f32 * s).round().max(1.0), ((y1 - y0) as f32 * s).round().max(1.0));
        let grey = crate::detect::to_grey(&if s < 1.0 {
            image::imageops::resize(&crop, cw as u32, ch as u32, image::imageops::FilterType::Triangle)
        } else {
            crop
        });
        let (sx, sy) = ((x1 - x0) as f32 / grey.width() as f32, (y1 - y0) as f32 / grey.height() as f32);
        let faces = self.detector.detect(&grey);
        self.stats.detect_time += t.elapsed();
        self.stats.detections += 1;
        let adapter = self.detector.dlib_adapter();
        let dist = |f: &FaceBox| {
            let [x, y] = f.centre();
            (x - cx).hypot(y - cy)
        };
        faces
            .iter()
            .map(|d| {
                let f = &d.face;
                adapter.apply(&FaceBox {
                    left: x0 as f32 + f.left * sx,
                    top: y0 as f32 + f.top * sy,
                    width: f.width * sx,
                    height: f.height * sy,
                })
            })
            .min_by(|a, b| dist(a).total_cmp(&dist(b)))
    }

    fn box_ok(&self, b: &FaceBox, w: u32, h: u32) -> bool {
        let [cx, cy] = b.centre();
        b.width.is_finite()
            && b.height.is_finite()
            && b.width.min(b.height) >= self.config.min_box
            && b.width.max(b.height) <= 3.0 * w.max(h) as f32
            && (0.0..w as f32).contains(&cx)
            && (0.0..h as f32).contains(&cy)
    }

    /// The dlib-convention box of the model's mean shape placed by `pose`: the ERT's search box. Using
    /// the mean shape (not the current shape) keeps the box from creeping with the shape's own errors
    /// (a feedback loop that made the box grow on carphone's head turn).
    fn pose_box(&self, pose: &Similarity2) -> Option<FaceBox> {
        let zeros = vec![0.0; self.pca.n_modes()];
        dlib_box_from_landmarks(&self.pca.reconstruct(pose, &zeros))
    }

    /// Confidence from the shape plausibility (1 at the mean shape, 0 at the gate).
    fn shape_confidence(&self, p: &Projection) -> f32 {
        let m = self.pca.mahalanobis2(&p.b) / self.pca.n_modes() as f64;
        (1.0 - m / self.config.shape_gate).clamp(0.0, 1.0) as f32
    }

    fn plausible(&self, p: &Projection) -> bool {
        let m = self.pca.mahalanobis2(&p.b) / self.pca.n_modes() as f64;
        m <= self.config.shape_gate && p.residual <= self.config.residual_gate && p.pose.scale().is_finite()
    }

    /// Per-coordinate (measurement variance, acceleration sd) at face scale `s` (pixels per radius).
    fn noise(&self, s: f64) -> Vec<(f64, f64)> {
        let c = &self.config;
        let mut v = vec![
            ((c.r_pos * s).powi(2), c.q_pos * s),
            ((c.r_pos * s).powi(2), c.q_pos * s),
            (c.r_scale.powi(2), c.q_scale),
            (c.r_angle.powi(2), c.q_angle),
        ];
        v.extend(self.pca.eigenvalues.iter().map(|l| (c.r_shape.powi(2), c.q_shape * l.sqrt())));
        v
    }

    fn measurement(p: &Projection) -> Vec<f64> {
        let mut z = pose_coords(&p.pose).to_vec();
        z.extend_from_slice(&p.b);
        z
    }

    fn start(&mut self, p: &Projection) {
        self.checked_scale = p.pose.scale().ln();
        let z = Self::measurement(p);
        self.state = Some(State { filters: self.initial_filters(&z, p.pose.scale()) });
        if self.config.smooth {
            self.pending =
                Some(Measured { start: true, z, scale: p.pose.scale(), offsets: flat(&p.offsets) });
        }
    }

    fn initial_filters(&self, z: &[f64], scale: f64) -> Vec<CvFilter> {
        let noise = self.noise(scale);
        z.iter().zip(&noise).map(|(&x, &(r2, q))| CvFilter::new(x, r2, (4.0 * q).powi(2) + r2)).collect()
    }

    /// Forgets the frames recorded for [`Tracker::smooth`] (the next processed frame is its first).
    pub fn clear_history(&mut self) {
        self.history.clear();
        self.pending = None;
    }

    /// The fixed-interval Rauch–Tung–Striebel smoothing of `frames`, the frames [`Tracker::process`]
    /// returned (in order) since the last [`Tracker::clear_history`], with [`TrackerConfig::smooth`]
    /// on: over each run of frames one filter followed (from a (re)start to the next), the recorded
    /// measurements are filtered forward again — the same constant-velocity model, process noise ×
    /// [`TrackerConfig::smooth_q`] (pose) and [`TrackerConfig::smooth_q_shape`] (shape), adaptive gate [`TrackerConfig::smooth_adapt_nis`] — and then backward ([`kalman::rts_smooth`]), and
    /// each frame's landmarks become the smoothed state's shape. Everything else (irises, box,
    /// confidence) is the forward pass's. Frames without a record are returned unchanged.
    pub fn smooth(&self, frames: &[TrackFrame]) -> Vec<TrackFrame> {
        let mut out = frames.to_vec();
        let n = frames.len().min(self.history.len());
        let mut i = 0;
        while i < n {
            if self.history[i].is_none() {
                i += 1;
                continue;
            }
            let mut j = i + 1;
            let across = self.config.smooth_across_restarts;
            while j < n && self.history[j].as_ref().is_some_and(|m| across || !m.start) {
                j += 1;
            }
            let segment: Vec<&Measured> = self.history[i..j].iter().flatten().collect();
            let modes = POSE + self.pca.n_modes();
            for (f, x) in out[i..j].iter_mut().zip(self.smooth_segment(&segment)) {
                if f.landmarks.is_some() {
                    let offsets: Vec<[f64; 2]> = x[modes..].chunks_exact(2).map(|c| [c[0], c[1]]).collect();
                    let pose = pose_from(&x[..POSE]);
                    f.landmarks = Some(self.pca.reconstruct_with_offsets(&pose, &x[POSE..modes], &offsets));
                }
            }
            i = j;
        }
        out
    }

    /// Smoothed states of one filter run (see [`Tracker::smooth`]).
    /// The state of each frame is the pose and shape coefficients followed (with
    /// [`TrackerConfig::smooth_offsets`]) by the flattened out-of-model offsets.
    fn smooth_segment(&self, segment: &[&Measured]) -> Vec<Vec<f64>> {
        let Some(first) = segment.first() else {
            return Vec::new();
        };
        let with_offsets = self.config.smooth_offsets;
        let coords = |m: &Measured| -> Vec<f64> {
            let mut z = m.z.clone();
            if with_offsets {
                z.extend_from_slice(&m.offsets);
            }
            z
        };
        // The offsets: each normalised point coordinate measured with the shape coefficients' noise
        // (ERT noise is about isotropic per point), moving like the least-varying mode.
        let noise = |s: f64| {
            let mut v = self.noise(s);
            if with_offsets {
                let c = &self.config;
                let q = c.q_shape * self.pca.eigenvalues.last().map_or(0.0, |l| l.sqrt());
                v.extend(std::iter::repeat_n((c.r_shape.powi(2), q), first.offsets.len()));
            }
            v
        };
        let z0 = coords(first);
        let mut filters: Vec<CvFilter> = z0
            .iter()
            .zip(noise(first.scale))
            .map(|(&x, (r2, q))| CvFilter::new(x, r2, (4.0 * q).powi(2) + r2))
            .collect();
        let mut steps: Vec<Vec<kalman::FilterStep>> =
            filters.iter().map(|f| vec![kalman::FilterStep { prior: *f, post: *f }]).collect();
        for m in &segment[1..] {
            let (qp, qs) = (self.config.smooth_q, self.config.smooth_q_shape);
            let q: Vec<f64> = noise(filters[2].x.exp())
                .iter()
                .enumerate()
                .map(|(i, &(_, q))| q * if i < POSE { qp } else { qs })
                .collect();
            let r: Vec<f64> = noise(m.scale).iter().map(|&(r2, _)| r2).collect();
            let z = coords(m);
            for (((f, q), r2), (z, st)) in filters.iter_mut().zip(q).zip(r).zip(z.iter().zip(&mut steps)) {
                f.predict(q);
                let prior = *f;
                let k = f.update_adaptive(*z, r2, self.config.smooth_adapt_nis);
                st.push(kalman::FilterStep { prior: prior.inflated(k), post: *f });
            }
        }
        let smoothed: Vec<Vec<CvFilter>> = steps.iter().map(|s| kalman::rts_smooth(s)).collect();
        (0..segment.len()).map(|t| smoothed.iter().map(|c| c[t].x).collect()).collect()
    }

    fn state_shape(&self) -> Option<Vec<Point2>> {
        let st = self.state.as_ref()?;
        let x: Vec<f64> = st.filters.iter().map(|f| f.x).collect();
        Some(self.pca.reconstruct(&pose_from(&x[..POSE]), &x[POSE..]))
    }

    /// Update with measurement `p`; refuses implausible shapes and (unless `force`) large innovations.
    fn update(&mut self, p: &Projection, force: bool) -> Result<f32, Reject> {
        if !self.plausible(p) {
            return Err(Reject::Implausible);
        }
        let noise = self.noise(p.pose.scale());
        let mut z = Self::measurement(p);
        let st = self.state.as_mut().expect("update only while tracking");
        // Unwrap the angle next to the filter's.
        let a = st.filters[3].x;
        z[3] = a + (z[3] - a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        // The last frame's log-scale (the prediction less its velocity, which a runaway inflates too).
        let last_scale = st.filters[2].x - st.filters[2].v;
        if !force && self.config.scale_gate > 0.0 && (z[2] - last_scale).abs() > self.config.scale_gate {
            return Err(Reject::Implausible);
        }
        let nis: f64 = st
            .filters
            .iter()
            .zip(&z)
            .zip(&noise)
            .map(|((f, &zi), &(r2, _))| {
                let (nu, s) = f.innovation(zi, r2);
                nu * nu / s
            })
            .sum::<f64>()
            / z.len() as f64;
        if !force && nis > self.config.nis_gate {
            return Err(Reject::Innovation);
        }
        let gate = self.config.adapt_nis;
        for ((f, &zi), &(r2, _)) in st.filters.iter_mut().zip(&z).zip(&noise) {
            f.update_adaptive(zi, r2, gate);
        }
        if self.config.smooth {
            self.pending =
                Some(Measured { start: false, z, scale: p.pose.scale(), offsets: flat(&p.offsets) });
        }
        let c_innov = (1.0 - nis / self.config.nis_gate).clamp(0.0, 1.0) as f32;
        Ok(self.shape_confidence(p).min(c_innov))
    }

    /// Start a track by detection in this frame; the frame's output.
    fn acquire(&mut self, rgb: &RgbImage, grey: &GrayImage, out: &mut TrackFrame) {
        let Some(face) = self.detect(rgb) else {
            return;
        };
        let points = self.landmarks(rgb, grey, &face);
        let Some(p) = self.pca.project(&points) else {
            return;
        };
        if self.config.kalman && !self.plausible(&p) {
            return;
        }
        out.confidence = self.shape_confidence(&p);
        out.landmarks = Some(points);
        out.face_box = Some(face);
        if self.config.kalman {
            self.start(&p);
            // the frame that starts a track reads like the frames that follow it: the filter's shape,
            // not the raw measurement (on the closed-loop render the raw first frame's eyelids were
            // 2.5 px more closed than the next, identical frame's, and it is often the neutral frame)
            if let Some(shape) = self.state_shape() {
                out.landmarks = Some(shape);
            }
        }
    }

    /// Tracks one frame: the face's landmarks, then its irises ([`crate::iris`]) from them.
    pub fn process(&mut self, rgb: &RgbImage, index: usize, time: f64) -> TrackFrame {
        let t = Instant::now();
        let grey = grey_like_dlib(rgb);
        self.stats.grey_time += t.elapsed();
        self.pending = None;
        let mut out = self.process_shape(rgb, &grey, index, time);
        if self.config.smooth && self.config.kalman {
            let m = self.pending.take().filter(|_| out.landmarks.is_some());
            self.history.push(m);
        }
        match (&out.landmarks, self.config.irises) {
            (Some(points), true) => {
                let t = Instant::now();
                let min = self.config.iris_filter.min_confidence;
                let near = if self.config.kalman && self.since_full_iris_search < FULL_IRIS_SEARCH_EVERY {
                    self.since_full_iris_search += 1;
                    self.near_irises
                } else {
                    self.since_full_iris_search = 0;
                    [None, None]
                };
                let searched = locate_irises_near(&grey, points, &IrisParams::default(), near);
                for (_, how) in searched {
                    match how {
                        IrisSearch::None => {}
                        IrisSearch::Window => self.stats.iris_searches[0] += 1,
                        IrisSearch::WholeEye => self.stats.iris_searches[1] += 1,
                        IrisSearch::WholeEyeFromBorder => self.stats.iris_searches[2] += 1,
                    }
                }
                let raw = searched.map(|(i, _)| i);
                self.near_irises = raw.map(|i| i.map(|i| i.centre));
                let mut found = raw.map(|f| f.filter(|i| i.confidence >= min));
                if self.config.kalman {
                    found = self.irises.update(points, found);
                }
                if let [Some(l), Some(r)] = found {
                    out.irises = Some([l.centre, r.centre]);
                    out.iris_radii = Some(IrisDetail {
                        radii: [l.radius, r.radius],
                        confidence: [l.confidence, r.confidence],
                    });
                }
                self.stats.iris_time += t.elapsed();
            }
            _ => {
                self.irises.reset();
                self.near_irises = [None, None];
            }
        }
        out
    }

    fn process_shape(&mut self, rgb: &RgbImage, grey: &GrayImage, index: usize, time: f64) -> TrackFrame {
        self.stats.frames += 1;
        let mut out = TrackFrame {
            index,
            time,
            landmarks: None,
            irises: None,
            iris_radii: None,
            face_box: None,
            confidence: 0.0,
        };
        let (w, h) = rgb.dimensions();
        if !self.config.kalman || self.state.is_none() {
            self.acquire(rgb, grey, &mut out);
            return out;
        }
        // Predict.
        let scale = {
            let st = self.state.as_mut().expect("tracking");
            let s = st.filters[2].x.exp();
            let noise: Vec<f64> = {
                let c = &self.config;
                let mut v = vec![c.q_pos * s, c.q_pos * s, c.q_scale, c.q_angle];
                v.extend(self.pca.eigenvalues.iter().map(|l| c.q_shape * l.sqrt()));
                v
            };
            for (f, q) in st.filters.iter_mut().zip(noise) {
                f.predict(q);
            }
            s
        };
        let _ = scale;
        let predicted_pose = self.state.as_ref().map(|st| {
            let x: Vec<f64> = st.filters[..POSE].iter().map(|f| f.x).collect();
            pose_from(&x)
        });
        let tracked = match predicted_pose.and_then(|p| self.pose_box(&p)).filter(|b| self.box_ok(b, w, h)) {
            None => None,
            Some(face) => {
                let mut points = self.landmarks(rgb, grey, &face);
                let mut face = face;
                let mut lost = false;
                // A measurement far from the prediction (fast motion): the ERT ran from a box off the
                // face, so run it once more from the measured shape's own box; if that pass moves the
                // shape a lot again, the fit is not converging on a face — a loss of track.
                if self.config.refine_shift > 0.0 {
                    if let (Some(p0), Some(pp)) = (self.pca.project(&points), predicted_pose) {
                        let shift = (p0.pose.tx - pp.tx).hypot(p0.pose.ty - pp.ty) / pp.scale().max(1e-9);
                        if shift > self.config.refine_shift {
                            if let Some(face2) = self.pose_box(&p0.pose).filter(|b| self.box_ok(b, w, h)) {
                                let points2 = self.landmarks(rgb, grey, &face2);
                                let moved = mean_distance(&points, &points2) / iod(&points2).max(1e-6);
                                self.stats.refines += 1;
                                lost = moved > self.config.refine_loss_iod;
                                points = points2;
                                face = face2;
                            }
                        }
                    }
                }
                let measured = self.pca.project(&points).filter(|_| !lost);
                if let Some(p) = measured.as_ref().filter(|_| self.config.scale_check > 0.0) {
                    let ls = p.pose.scale().ln();
                    if (ls - self.checked_scale).abs() > self.config.scale_check {
                        let b = self.pose_box(&p.pose);
                        let agrees = match (b.and_then(|b| self.detect_near(rgb, &b)), b) {
                            (Some(d), Some(b)) => (d.width / b.width).ln().abs() < SCALE_CHECK_AGREEMENT,
                            _ => false,
                        };
                        self.stats.scale_checks += 1;
                        if agrees {
                            self.checked_scale = ls;
                        } else {
                            lost = true;
                        }
                    }
                }
                match measured.filter(|_| !lost) {
                    None => None,
                    Some(p) => match self.update(&p, false) {
                        Ok(c) => Some((c, face)),
                        Err(Reject::Implausible) => None,
                        Err(Reject::Innovation) => {
                            // A move the prediction missed: one more pass from the measured shape's box.
                            self.pose_box(&p.pose).filter(|b| self.box_ok(b, w, h)).and_then(|face2| {
                                let points2 = self.landmarks(rgb, grey, &face2);
                                let p2 = self.pca.project(&points2)?;
                                self.plausible(&p2).then(|| {
                                    self.stats.reinits += 1;
                                    self.start(&p2);
                                    (self.shape_confidence(&p2) * 0.5, face2)
                                })
                            })
                        }
                    },
                }
            }
        };
        match tracked {
            Some((c, face)) => {
                out.landmarks = self.state_shape();
                out.face_box = Some(face);
                out.confidence = c;
            }
            None => {
                self.stats.losses += 1;
                self.pending = None;
                self.state = None;
                self.irises.reset();
                self.near_irises = [None, None];
                self.acquire(rgb, grey, &mut out);
            }
        }
        out
    }

    /// Tracks every frame of `reader`; `on_frame` sees each decoded frame and its forward result
    /// (progress, overlay). With [`TrackerConfig::smooth`] the returned track is the RTS-smoothed one
    /// ([`Tracker::smooth`]). Stops at the first decoding error (returned with the frame number reached).
    pub fn track_video(
        &mut self,
        reader: &mut VideoReader,
        mut on_frame: impl FnMut(&Frame, &TrackFrame) -> Result<(), String>,
    ) -> Result<Track, TrackError> {
        let info = reader.info().clone();
        let mut frames = Vec::new();
        self.clear_history();
        for f in reader.by_ref() {
            let f = f.map_err(|e| TrackError::Video { frame: frames.len(), source: e })?;
            let t = self.process(&f.image, f.index, f.time_s);
            on_frame(&f, &t).map_err(|message| TrackError::Output { frame: f.index, message })?;
            frames.push(t);
        }
        let mut method = self.method().to_string();
        if self.config.smooth && self.config.kalman {
            frames = self.smooth(&frames);
            method.push_str("+rts");
        }
        Ok(Track {
            fps: info.fps,
            width: info.width,
            height: info.height,
            method,
            model: self.model_name.clone(),
            frames,
        })
    }
}

/// What can stop [`Tracker::track_video`].
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error("frame {frame}: {source}")]
    Video {
        frame: usize,
        #[source]
        source: VideoError,
    },
    #[error("frame {frame}: {message}")]
    Output { frame: usize, message: String },
}

fn mean_distance(a: &[Point2], b: &[Point2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| ((p[0] - q[0]) as f64).hypot((p[1] - q[1]) as f64)).sum::<f64>()
        / a.len().max(1) as f64
}

/// Mean distance of `a`'s landmarks from `reference`'s, frame by frame, in % of the reference's
/// inter-ocular distance (outer eye corners), over the frames both have; `None` when there are none.
pub fn mean_distance_pct(a: &[TrackFrame], reference: &[TrackFrame]) -> Option<f64> {
    let mut sum = 0.0;
    let mut n = 0;
    for (a, b) in a.iter().zip(reference) {
        if let (Some(a), Some(b)) = (&a.landmarks, &b.landmarks) {
            let d = iod(b);
            if a.len() == b.len() && d > 1e-6 {
                sum += mean_distance(a, b) / d;
                n += 1;
            }
        }
    }
    (n > 0).then(|| 100.0 * sum / n as f64)
}

/// Outer-eye-corner distance of a 68-point shape.
fn iod(p: &[Point2]) -> f64 {
    if p.len() < 46 {
        return 0.0;
    }
    ((p[36][0] - p[45][0]) as f64).hypot((p[36][1] - p[45][1]) as f64)
}

/// Jitter of a landmark track: the mean over frame triples (t−1, t, t+1 all tracked) and the 68 points of
/// `|p(t+1) − 2 p(t) + p(t−1)|`, in % of the inter-ocular distance (outer eye corners) at t.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Jitter {
    pub mean_pct: f64,
    pub triples: usize,
}

/// [`Jitter`] of `frames`; `None` when no three consecutive frames are tracked.
pub fn jitter(frames: &[TrackFrame]) -> Option<Jitter> {
    second_difference(frames, |_, f| f.landmarks.as_deref().filter(|l| l.len() == 68))
}

/// [`Jitter`] of the two iris centres: the mean second difference over frame triples with both irises
/// found in all three, in % of the inter-ocular distance (outer eye corners) at the middle frame.
pub fn iris_jitter(frames: &[TrackFrame]) -> Option<Jitter> {
    second_difference(frames, |_, f| f.irises.as_ref().map(|i| &i[..]))
}

/// [`Jitter`] of the landmarks `indices` only, over the frames that have irises when `with_irises`
/// (e.g. the four eye corners 36, 39, 42, 45 on the frames [`iris_jitter`] uses: the head motion the
/// irises ride on, the reference iris jitter is compared with).
pub fn landmark_subset_jitter(frames: &[TrackFrame], indices: &[usize], with_irises: bool) -> Option<Jitter> {
    let subsets: Vec<Option<Vec<Point2>>> = frames
        .iter()
        .map(|f| {
            if with_irises && f.irises.is_none() {
                return None;
            }
            let l = f.landmarks.as_ref().filter(|l| l.len() == 68)?;
            indices.iter().map(|&i| l.get(i).copied()).collect()
        })
        .collect();
    second_difference(frames, |i, _| subsets[i].as_deref())
}

/// Mean second difference of the `points` of consecutive frame triples (all three having them, and
/// landmarks in the middle one), in % of the middle frame's inter-ocular distance.
fn second_difference<'a, 'b>(
    frames: &'a [TrackFrame],
    points: impl Fn(usize, &'a TrackFrame) -> Option<&'b [Point2]>,
) -> Option<Jitter> {
    let mut sum = 0.0;
    let mut n = 0;
    for (i, w) in frames.windows(3).enumerate() {
        let (Some(a), Some(b), Some(c)) = (points(i, &w[0]), points(i + 1, &w[1]), points(i + 2, &w[2]))
        else {
            continue;
        };
        let Some(l) = w[1].landmarks.as_ref().filter(|l| l.len() == 68) else {
            continue;
        };
        if w[2].index != w[0].index + 2 || a.len() != b.len() || b.len() != c.len() || b.is_empty() {
            continue;
        }
        let iod = ((l[36][0] - l[45][0]) as f64).hypot((l[36][1] - l[45][1]) as f64);
        if iod <= 1e-6 {
            continue;
        }
        let d: f64 = (0..b.len())
            .map(|i| {
                let dx = c[i][0] as f64 - 2.0 * b[i][0] as f64 + a[i][0] as f64;
                let dy = c[i][1] as f64 - 2.0 * b[i][1] as f64 + a[i][1] as f64;
                dx.hypot(dy)
            })
            .sum::<f64>()
            / b.len() as f64;
        sum += 100.0 * d / iod;
        n += 1;
    }
    (n > 0).then(|| Jitter { mean_pct: sum / n as f64, triples: n })
}

/// Draws a frame's landmarks (green dots), box (yellow) and irises (red circle and centre cross) onto
/// `image`.
pub fn draw_overlay(image: &mut RgbImage, frame: &TrackFrame) {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let mut put = |x: i64, y: i64, c: Rgb<u8>| {
        if (0..w).contains(&x) && (0..h).contains(&y) {
            image.put_pixel(x as u32, y as u32, c);
        }
    };
    if let Some(b) = frame.face_box {
        let yellow = Rgb([255, 220, 0]);
        let (l, t) = (b.left.round() as i64, b.top.round() as i64);
        let (r, bt) = ((b.left + b.width).round() as i64, (b.top + b.height).round() as i64);
        if r - l < 100_000 && bt - t < 100_000 {
            for x in l..=r {
                put(x, t, yellow);
                put(x, bt, yellow);
            }
            for y in t..=bt {
                put(l, y, yellow);
                put(r, y, yellow);
            }
        }
    }
    if let Some(pts) = &frame.landmarks {
        let green = Rgb([0, 255, 0]);
        let rad = if w.min(h) >= 400 { 1 } else { 0 };
        for p in pts {
            if !(p[0].is_finite() && p[1].is_finite()) {
                continue;
            }
            let (x, y) = (p[0].round() as i64, p[1].round() as i64);
            for dy in -rad..=rad {
                for dx in -rad..=rad {
                    put(x + dx, y + dy, green);
                }
            }
        }
    }
    if let Some(irises) = &frame.irises {
        let red = Rgb([255, 40, 40]);
        for (k, c) in irises.iter().enumerate() {
            if !(c[0].is_finite() && c[1].is_finite()) || c[0].abs() > 1e6 || c[1].abs() > 1e6 {
                continue;
            }
            let (x, y) = (c[0].round() as i64, c[1].round() as i64);
            for d in -2..=2 {
                put(x + d, y, red);
                put(x, y + d, red);
            }
            let r = frame.iris_radii.map_or(0.0, |d| d.radii[k]);
            if r.is_finite() && r > 1.0 && r < 1e4 {
                let steps = (r * 8.0).ceil() as usize;
                for i in 0..steps {
                    let a = i as f32 * std::f32::consts::TAU / steps as f32;
                    put((c[0] + r * a.cos()).round() as i64, (c[1] + r * a.sin()).round() as i64, red);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(index: usize, dx: f32) -> TrackFrame {
        let mut pts = vec![[0.0f32, 0.0]; 68];
        pts[45] = [10.0, 0.0];
        for p in pts.iter_mut() {
            p[0] += dx;
        }
        TrackFrame {
            index,
            time: index as f64,
            landmarks: Some(pts),
            irises: None,
            iris_radii: None,
            face_box: None,
            confidence: 1.0,
        }
    }

    #[test]
    fn jitter_is_zero_for_uniform_motion_and_counts_a_zigzag() {
        let straight: Vec<_> = (0..5).map(|i| frame(i, i as f32 * 3.0)).collect();
        let j = jitter(&straight).unwrap();
        assert_eq!(j.triples, 3);
        assert!(j.mean_pct.abs() < 1e-9);
        // Zig-zag of ±0.5 px: second difference 2 px = 20% of the 10-px eye distance.
        let zig: Vec<_> = (0..5).map(|i| frame(i, if i % 2 == 0 { 0.5 } else { -0.5 })).collect();
        assert!((jitter(&zig).unwrap().mean_pct - 20.0).abs() < 1e-4);
        let mut gap = zig.clone();
        gap[2].landmarks = None;
        assert!(jitter(&gap).is_none());
    }

    /// The per-iris radii and confidences are optional frame keys: frames without them (older tracks,
    /// `"iris_radii": null`) read back as `None`, and a frame with them round-trips.
    #[test]
    fn iris_detail_keys_are_optional_and_round_trip() {
        let old = r#"{"index": 3, "time": 0.1, "landmarks": null, "irises": null, "iris_radii": null, "box": null, "confidence": 0.0}"#;
        let f: TrackFrame = serde_json::from_str(old).unwrap();
        assert_eq!(f.iris_radii, None);
        let older =
            r#"{"index": 3, "time": 0.1, "landmarks": null, "irises": null, "box": null, "confidence": 0.0}"#;
        assert_eq!(serde_json::from_str::<TrackFrame>(older).unwrap(), f);
        let radii_only = r#"{"index": 3, "time": 0.1, "landmarks": null, "irises": [[1.0, 2.0], [3.0, 4.0]], "iris_radii": [2.0, 2.5], "box": null, "confidence": 0.0}"#;
        let g: TrackFrame = serde_json::from_str(radii_only).unwrap();
        assert_eq!(g.iris_radii, Some(IrisDetail { radii: [2.0, 2.5], confidence: [0.0, 0.0] }));
        let mut h = frame(0, 0.0);
        h.irises = Some([[1.0, 2.0], [3.0, 4.0]]);
        h.iris_radii = Some(IrisDetail { radii: [2.0, 2.5], confidence: [0.75, 0.5] });
        let json = serde_json::to_string(&h).unwrap();
        assert!(
            json.contains(r#""iris_radii":[2.0,2.5]"#) && json.contains(r#""iris_confidence":[0.75,0.5]"#),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<TrackFrame>(&json).unwrap(), h);
    }

    /// The scale check's detector, run on two faces in one frame (an LFPW face and the same face at
    /// 0.6 of its size beside it): round each face's annotated box it finds that face, in frame pixels.
    #[test]
    fn the_scale_check_finds_the_tracked_face_among_two() {
        let dir = std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/landmarks/lfpw-train"
        ));
        let item = &crate::detect::eval::annotated_images(dir, Some(1)).unwrap()[0];
        let img = image::open(&item.image).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        let small =
            image::imageops::resize(&img, w * 3 / 5, h * 3 / 5, image::imageops::FilterType::Triangle);
        let mut both = RgbImage::new(w + small.width(), h);
        image::imageops::replace(&mut both, &img, 0, 0);
        image::imageops::replace(&mut both, &small, w as i64, 0);
        let big_pts = item.points.clone();
        let small_pts: Vec<Point2> = item
            .points
            .iter()
            .map(|p| {
                [w as f32 + p[0] * small.width() as f32 / w as f32, p[1] * small.height() as f32 / h as f32]
            })
            .collect();
        let mut t = Tracker::with_default_models(TrackerConfig::default()).unwrap();
        for pts in [big_pts, small_pts] {
            let truth = dlib_box_from_landmarks(&pts).unwrap();
            let found = t.detect_near(&both, &truth).expect("a face round the box");
            let [a, b] = [found.centre(), truth.centre()];
            let off = (a[0] - b[0]).hypot(a[1] - b[1]) / truth.width;
            assert!(off < 0.15, "centre {a:?} against {b:?}");
            assert!(
                (found.width / truth.width).ln().abs() < SCALE_CHECK_AGREEMENT,
                "{found:?} against {truth:?}"
            );
        }
    }

    #[test]
    fn overlay_draws_inside_and_ignores_outside() {
        let mut img = RgbImage::new(20, 20);
        let mut f = frame(0, 2.0);
        f.face_box = Some(FaceBox { left: -5.0, top: 1.0, width: 1e9, height: 8.0 });
        f.landmarks.as_mut().unwrap()[1] = [f32::NAN, 3.0];
        draw_overlay(&mut img, &f);
        assert_eq!(img.get_pixel(2, 0), &Rgb([0, 255, 0]));
    }
}
