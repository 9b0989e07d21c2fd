//! Face tracking in video (paper §III-D): a Kalman filter in the PCA subspace of the aligned shape
//! ([`ShapePca`]: pose and shape coefficients, each with a velocity, [`kalman::CvFilter`]) predicts
//! each frame's face, the landmark model (the ERT, the ASM or the coarse-to-fine locator) measures it
//! in the box the prediction gives, implausible shapes, large innovations and drifting face scales
//! count as a loss of track that the face detector recovers in the same frame, and the irises are
//! located from the output landmarks ([`crate::iris`], filtered by [`irises`]). Settings are in
//! [`config`], the offline Rauch–Tung–Striebel pass over a whole file in `smoother` (via
//! [`Tracker::smooth`]), steadiness measures in [`jitter`](mod@jitter), drawing in [`overlay`]; the output is a
//! [`Track`] ([`crate::io::track_file`]).

pub mod config;
pub mod irises;
pub mod jitter;
pub mod kalman;
mod measurement;
mod mesh_tracking;
pub mod overlay;
mod smoother;

use std::sync::Arc;
use std::time::{Duration, Instant};

use image::{GrayImage, RgbImage};

use crate::detect::adapter::dlib_box_from_landmarks;
use crate::detect::{FaceDetector, FallbackDetector};
use crate::ert::{grey_like_dlib, ShapePredictor};
use crate::iris::{locate_irises_near, IrisParams, IrisSearch};
use crate::landmarks::{FaceBox, Point2};
use crate::shape::Similarity2;
use crate::video::{Frame, VideoReader};
use kalman::CvFilter;
use measurement::{flat, pose_coords, pose_from, Measured, POSE};

pub use crate::error::TrackError;
pub use crate::io::{IrisDetail, Track, TrackFrame};
pub use crate::pca;
pub use crate::pca::{Projection, ShapePca, ShapePcaError};
pub use config::{Landmarker, TrackerConfig};
pub use irises::{IrisFilterConfig, IrisSmoother};
pub use jitter::{iris_jitter, jitter, landmark_subset_jitter, mean_distance_pct, Jitter};
pub use overlay::draw_overlay;

/// Counters and times accumulated by a [`Tracker`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackerStats {
    /// Frames processed.
    pub frames: usize,
    /// Detector runs.
    pub detections: usize,
    /// Frames without a face on which no search ran ([`TrackerConfig::search_every`]).
    pub searches_skipped: usize,
    /// Time spent detecting.
    pub detect_time: Duration,
    /// Landmark-model runs.
    pub landmark_calls: usize,
    /// Time spent in the landmark model.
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
    /// Frames whose landmark model failed to run (the mesh landmarker's models), counted as frames
    /// without a face.
    pub landmark_errors: usize,
    /// The first such failure's message.
    pub first_error: Option<String>,
}

/// The filter state: pose coordinates then shape coefficients.
#[derive(Clone, Debug)]
struct State {
    filters: Vec<CvFilter>,
}

/// Why a measurement was refused.
enum Reject {
    Implausible,
    Innovation,
}

/// The Kalman-PCA face tracker (see the module doc).
pub struct Tracker {
    /// The settings (may be changed between frames).
    pub config: TrackerConfig,
    pca: ShapePca,
    ert: ShapePredictor,
    detector: Box<dyn FaceDetector>,
    state: Option<State>,
    /// Counters and times since the tracker was made.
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
    /// Frames in a row whose search for a face found none (see [`TrackerConfig::search_patience`]).
    misses: usize,
    /// With the mesh landmarker: the face crop for the next frame while a face is tracked.
    mesh_roi: Option<crate::mesh::NormRect>,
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
    /// MediaPipe's face mesh with irises ([`crate::mesh`]), tracked by re-cropping from each
    /// frame's mesh (see `mesh_tracking`); BlazeFace replaces the tracker's detector.
    Mesh(Arc<crate::mesh::MeshLandmarker>),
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
        LandmarkMethod::Mesh(_) => "MediaPipe face mesh (468 points) and iris model, 68 points taken from the mesh; \
             detector: BlazeFace short range"
            .to_string(),
    };
    if matches!(method, LandmarkMethod::Mesh(_)) {
        return format!("{landmarks}; shape PCA: {} modes from {}", pca.n_modes(), pca.source);
    }
    format!("{landmarks}; shape PCA: {} modes from {}; detector: {detector}", pca.n_modes(), pca.source)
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
            misses: 0,
            checked_scale: 0.0,
            mesh_roi: None,
        }
    }

    /// dlib's model from its Debian path, the committed shape PCA and the SeetaFace-then-Haar
    /// detector; with [`Landmarker::Mesh`] in `config` also MediaPipe's committed models
    /// ([`crate::mesh::MeshLandmarker::load_default`]), which then measure every frame.
    pub fn with_default_models(config: TrackerConfig) -> Result<Self, crate::Error> {
        Self::with_mesh_models(config, &crate::mesh::default_model_dir())
    }

    /// [`Tracker::with_default_models`] with MediaPipe's models read from `mesh_dir` (with
    /// [`Landmarker::Mesh`]); a missing, truncated or foreign model file is an error naming it.
    pub fn with_mesh_models(config: TrackerConfig, mesh_dir: &std::path::Path) -> Result<Self, crate::Error> {
        let ert = ShapePredictor::load(ShapePredictor::default_path())?;
        let pca = ShapePca::default_model()?;
        let det = FallbackDetector::seeta_then_haar()?;
        let landmarker = config.landmarker;
        let mut t = Self::new(config, pca, ert, Box::new(det));
        if landmarker == Landmarker::Mesh {
            let mesh = crate::mesh::MeshLandmarker::load(mesh_dir, crate::mesh::MeshOptions::default())?;
            t.set_method(LandmarkMethod::Mesh(Arc::new(mesh)));
        }
        Ok(t)
    }

    /// The `method` string of the tracks it makes, e.g. `"ert+kalman-pca"`.
    pub fn method(&self) -> &'static str {
        match (&self.method, self.config.kalman) {
            (LandmarkMethod::Ert, true) => "ert+kalman-pca",
            (LandmarkMethod::Ert, false) => "ert-per-frame",
            (LandmarkMethod::Asm(_), true) => "asm+kalman-pca",
            (LandmarkMethod::Asm(_), false) => "asm-per-frame",
            (LandmarkMethod::C2f(_), true) => "c2f+kalman-pca",
            (LandmarkMethod::C2f(_), false) => "c2f-per-frame",
            (LandmarkMethod::Mesh(_), true) => "mesh+kalman-pca",
            (LandmarkMethod::Mesh(_), false) => "mesh-per-frame",
        }
    }

    /// The `model` string of the tracks it makes: landmark model, shape model and detector.
    pub fn model(&self) -> &str {
        &self.model_name
    }

    /// The shape model the filter works in.
    pub fn pca(&self) -> &ShapePca {
        &self.pca
    }

    /// Forgets the current track (the next frame starts with detection).
    pub fn reset(&mut self) {
        self.state = None;
        self.irises.reset();
        self.near_irises = [None, None];
        self.mesh_roi = None;
    }

    /// Whether a track is currently held.
    pub fn is_tracking(&self) -> bool {
        self.state.is_some() || self.mesh_roi.is_some()
    }

    fn landmarks(&mut self, rgb: &RgbImage, grey: &GrayImage, face: &FaceBox) -> Vec<Point2> {
        let t = Instant::now();
        let l = match &self.method {
            LandmarkMethod::Ert => self.ert.predict(grey, face).points,
            LandmarkMethod::Asm(m) => m.fit_in_box(grey, face),
            LandmarkMethod::C2f(m) => crate::c2f::locate(rgb, grey, face, m).points,
            LandmarkMethod::Mesh(m) => {
                let roi = crate::mesh::face_mesh::roi_from_box(face, rgb.dimensions());
                match m.landmarks(rgb, &roi) {
                    Ok(Some(l)) => l.ibug68.points,
                    _ => Vec::new(),
                }
            }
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
        self.config.noise(&self.pca.eigenvalues, s)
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
        smoother::smooth(&self.config, &self.pca, &self.history, frames)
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
            // not the raw measurement (the raw measurement differs from the filtered shape of the
            // next, identical frame, and the first frame is often the neutral frame)
            if let Some(shape) = self.state_shape() {
                out.landmarks = Some(shape);
            }
        }
    }

    /// Tracks one frame: the face's landmarks, then its irises ([`crate::iris`]) from them.
    pub fn process(&mut self, rgb: &RgbImage, index: usize, time: f64) -> TrackFrame {
        if let LandmarkMethod::Mesh(m) = &self.method {
            let m = Arc::clone(m);
            return self.process_mesh(&m, rgb, index, time);
        }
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
        let mut out = TrackFrame::empty(index, time);
        let (w, h) = rgb.dimensions();
        if !self.config.kalman || self.state.is_none() {
            let patience = self.config.search_patience;
            let every = self.config.search_every.max(1);
            if self.config.kalman
                && self.misses >= patience
                && !(self.misses - patience + 1).is_multiple_of(every)
            {
                self.misses += 1;
                self.stats.searches_skipped += 1;
                return out;
            }
            self.acquire(rgb, grey, &mut out);
            if out.landmarks.is_some() {
                self.misses = 0;
            } else {
                self.misses += 1;
            }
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
                                let moved = jitter::mean_distance(&points, &points2)
                                    / jitter::iod(&points2).max(1e-6);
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
    /// ([`Tracker::smooth`]). Stops at the first decoding error or the first error of `on_frame`
    /// (returned with the frame number reached; [`TrackError::Output`] holds the callback's error).
    pub fn track_video<E>(
        &mut self,
        reader: &mut VideoReader,
        mut on_frame: impl FnMut(&Frame, &TrackFrame) -> Result<(), E>,
    ) -> Result<Track, TrackError>
    where
        E: Into<Box<dyn std::error::Error + Send + Sync>>,
    {
        let info = reader.info().clone();
        let mut frames = Vec::new();
        self.clear_history();
        for f in reader.by_ref() {
            let f = f.map_err(|e| TrackError::Video { frame: frames.len(), source: e })?;
            let t = self.process(&f.image, f.index, f.time_s);
            on_frame(&f, &t).map_err(|e| TrackError::Output { frame: f.index, source: e.into() })?;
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
