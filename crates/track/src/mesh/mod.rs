//! A dense face mesh with eye contours and irises from MediaPipe's Apache-2.0 models (BlazeFace short
//! range, the 468-point face mesh, the iris model), run by tract: 478 points a face (468 mesh points
//! in pixels with relative depth, then 5 + 5 iris points) and the 68 iBUG points derived from them.
//! This is the tracking stage of paper §III with a landmarker that sees eyelids, lip contours and the
//! iris.
//!
//! The pipeline is MediaPipe's, step for step, so that the models see the pixels they were trained on:
//! [`detector`] (BlazeFace with MediaPipe's anchors, decoding and weighted NMS), [`face_mesh`] (the
//! rotated, 1.5 x square crop from a detection or from the previous mesh), [`iris`] (one crop an eye,
//! the left eye mirrored) with the crop rules in [`crop`] and [`eye_crop`], model loading in [`model`]
//! (with MediaPipe's PReLU as one operation, [`prelu`]) and the 468 -> 68 mapping in [`ibug`]. The
//! models are ONNX conversions of MediaPipe's `.tflite` files (`models/mediapipe/NOTICE`, made by
//! `bench/mediapipe_models.sh`), because tract's TFLite front end refuses them.

#![deny(missing_docs)]

pub mod anchors;
pub mod crop;
pub mod detector;
pub mod error;
pub mod eye_crop;
pub mod eyes;
pub mod face_mesh;
pub mod ibug;
pub mod iris;
pub mod model;
pub mod prelu;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use image::RgbImage;

pub use crop::NormRect;
pub use detector::{FaceDetection, FaceDetector};
pub use error::MeshError;
pub use face_mesh::{roi_from_detection, roi_from_mesh, FaceMeshModel, MESH_POINTS};
pub use iris::{Eye, IrisModel, EYE_CONTOUR_POINTS, IRIS_POINTS};
pub use model::Optimisation;

use crate::Landmarks68;

/// Points a face: the mesh, then the subject's right iris (5), then the left iris (5).
pub const POINTS: usize = MESH_POINTS + 2 * IRIS_POINTS;

/// The folder of the committed models.
pub fn default_model_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join("mediapipe")
}

/// How the landmarker is prepared: tract's optimiser level and whether both eyes share one iris run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshOptions {
    /// tract optimisation of all three models.
    pub optimisation: Optimisation,
    /// Run the iris model once on a batch of both eyes instead of once an eye.
    pub batch_eyes: bool,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions { optimisation: Optimisation::FusedPrelu, batch_eyes: false }
    }
}

/// The landmarks of one face.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshLandmarks {
    /// [`POINTS`] points in pixels: x, y, and z (depth relative to the face centre for the mesh,
    /// to the eye for the irises, in pixels of the frame width; smaller is nearer the camera).
    pub points: Vec<[f32; 3]>,
    /// The 71 eye-contour and brow points of the iris model for the right and left eye, in pixels.
    pub eye_contours: [Vec<[f32; 3]>; 2],
    /// The 68 iBUG points taken from the mesh ([`ibug::IBUG68_FROM_MESH`]).
    pub ibug68: Landmarks68,
    /// The face-mesh model's face-presence score in [0, 1].
    pub presence: f32,
    /// The crop the mesh was found in.
    pub roi: NormRect,
    /// The crop for the next frame, from this mesh (MediaPipe's re-crop while tracking).
    pub next_roi: NormRect,
}

/// The three models together: detect faces, then mesh and irises on a crop.
#[derive(Debug)]
pub struct MeshLandmarker {
    /// BlazeFace short range.
    pub detector: FaceDetector,
    /// The 468-point face mesh.
    pub mesh: FaceMeshModel,
    /// The iris model.
    pub iris: IrisModel,
}

impl MeshLandmarker {
    /// Loads the committed models ([`default_model_dir`]) with the default options.
    pub fn load_default() -> Result<Self, MeshError> {
        Self::load(&default_model_dir(), MeshOptions::default())
    }

    /// Loads the three models from `dir`.
    pub fn load(dir: &Path, options: MeshOptions) -> Result<Self, MeshError> {
        Ok(MeshLandmarker {
            detector: FaceDetector::load(dir, options.optimisation)?,
            mesh: FaceMeshModel::load(dir, options.optimisation)?,
            iris: IrisModel::load(dir, options.optimisation, options.batch_eyes)?,
        })
    }

    /// The faces in a frame, best first.
    pub fn detect(&self, frame: &RgbImage) -> Result<Vec<FaceDetection>, MeshError> {
        self.detector.detect(frame)
    }

    /// Mesh and irises in `roi` ([`roi_from_detection`] of a detection, or the previous frame's
    /// [`MeshLandmarks::next_roi`]); `None` when the mesh model finds no face there.
    pub fn landmarks(&self, frame: &RgbImage, roi: &NormRect) -> Result<Option<MeshLandmarks>, MeshError> {
        let mut iris_time = Duration::ZERO;
        self.landmarks_timed(frame, roi, &mut iris_time)
    }

    /// [`MeshLandmarker::landmarks`], adding the time spent on the irises (eye crops and iris model)
    /// to `iris_time`.
    pub fn landmarks_timed(
        &self,
        frame: &RgbImage,
        roi: &NormRect,
        iris_time: &mut Duration,
    ) -> Result<Option<MeshLandmarks>, MeshError> {
        let (w, h) = frame.dimensions();
        if w == 0 || h == 0 {
            return Err(MeshError::Frame { width: w, height: h, reason: "empty frame" });
        }
        let Some(mesh) = self.mesh.run(frame, roi)? else {
            return Ok(None);
        };
        let t = Instant::now();
        let eyes = self.iris.run(frame, &mesh.points);
        *iris_time += t.elapsed();
        let eyes = eyes?;
        let next_roi = roi_from_mesh(&mesh.points, (w, h));
        let (wf, hf) = (w as f32, h as f32);
        let px = |p: &[f32; 3]| [p[0] * wf, p[1] * hf, p[2] * wf];
        let mut points: Vec<[f32; 3]> = mesh.points.iter().map(px).collect();
        for e in &eyes {
            points.extend(e.iris.iter().map(px));
        }
        let ibug68 = ibug::ibug68(&points);
        let eye_contours =
            [eyes[0].contour.iter().map(px).collect(), eyes[1].contour.iter().map(px).collect()];
        Ok(Some(MeshLandmarks { points, eye_contours, ibug68, presence: mesh.presence, roi: *roi, next_roi }))
    }
}
