//! FAPs by analysis by synthesis: per frame, the head pose and the FAP values that make the face
//! model, deformed by the FAP engine, project onto the tracked 68 landmarks. It extends the paper's
//! 3-D recovery (§III-E, which reads FAPs off feature points recovered in 3-D with a calibrated
//! camera) and its evaluation by re-synthesis (§VI) into one fit through the model itself: the
//! subject's proportions from the neutral frame ([`subject`]), the model's landmark points as a
//! linear function of the FAPs taken from the engine's displacement fields ([`basis`]), and per
//! frame Levenberg–Marquardt over a 6-DoF pose and the FAPs in their ranges, with a prior toward
//! neutral and a pull toward the previous frame ([`solve`]). The camera is a pinhole with focal
//! length = the frame width unless a calibrated one is given. Depth the single view cannot see
//! (FAPs 14, 16, 17 thrust and push, 39–42 puffs and cheeks) is not fitted: those FAPs are left
//! unset, and the eyeballs (23–26) come from the irises as on the mapper path.

pub mod basis;
pub mod solve;
pub mod subject;

use std::path::Path;

use animate::{FaceModel, FapEngine};
use fba::{FapFrame, FapSequence, FapUnit};
use track::tracker::Track;

use crate::avatar::landmark_binding;
use crate::error::{Error, Result};
pub use basis::LandmarkBasis;
pub use solve::{FrameFit, Pinhole, Pose};
pub use subject::Subject;

/// The FAPs the fit solves for: jaw opening and sideways shift, inner and outer lips, eyelids,
/// brows — the ones whose motion the 68 landmarks show in the image plane.
pub const FIT_FAPS: &[u8] = &[
    3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15, 19, 20, 21, 22, 31, 32, 33, 34, 35, 36, 37, 38, 51, 52, 53, 54,
    55, 56, 57, 58, 59, 60,
];

/// The weights and limits of the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Weight of the prior toward neutral: a FAP value costs `prior ×` the landmark motion it makes.
    pub prior: f64,
    /// Weight of the pull toward the previous frame's values, in the same terms.
    pub temporal: f64,
    /// Weight of the jaw-contour landmarks 0–16 (except the chin, 8): a silhouette, not a surface
    /// point.
    pub contour_weight: f64,
    /// Levenberg–Marquardt iterations per frame at most.
    pub max_iterations: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { prior: 0.05, temporal: 0.2, contour_weight: 0.5, max_iterations: 5 }
    }
}

/// The fit, loaded: the model's landmark basis, the camera (or none for the nominal one) and the
/// options.
#[derive(Clone, Debug)]
pub struct FapFit {
    /// The model's landmark basis.
    pub basis: LandmarkBasis,
    /// A calibrated camera, or `None` for [`Pinhole::nominal`] of the track's frame size.
    pub camera: Option<recon::camera::Camera>,
    /// The weights and limits.
    pub options: FitOptions,
    /// The model's angle unit (radians per FAP unit of 48–50).
    au: f64,
}

/// The fit of a whole track.
#[derive(Clone, Debug)]
pub struct TrackFit {
    /// One frame per track frame; frames without a face carry no values.
    pub faps: FapSequence,
    /// The neutral frame.
    pub neutral_frame: usize,
    /// The subject's neutral face.
    pub subject: Subject,
    /// Per frame: the fit's RMS landmark error (eye-corner distances), `None` without a face.
    pub rms: Vec<Option<f64>>,
}

impl FapFit {
    /// The fit through `model` as `engine` deforms it; `data`: the shared data folder (some models
    /// read their landmark points there). A model without a 68-point landmark binding is an error
    /// naming it.
    pub fn new(model: &FaceModel, engine: &FapEngine, data: &Path) -> Result<FapFit> {
        let binding = landmark_binding(model, data)
            .map_err(|e| Error::Input(format!("the FAP fit cannot use this model: {e}")))?;
        let basis = LandmarkBasis::new(model, engine, &binding)?;
        Ok(FapFit {
            basis,
            camera: None,
            options: FitOptions::default(),
            au: engine.fapu.get(FapUnit::Au) as f64,
        })
    }

    /// With a calibrated camera (its distortion is removed from the landmarks before the fit).
    pub fn with_camera(mut self, camera: recon::camera::Camera) -> FapFit {
        self.camera = Some(camera);
        self
    }

    fn pinhole_and_points(
        &self,
        track: &Track,
        frame: &recon::pipeline::Frame2d,
    ) -> Option<(Pinhole, Vec<[f64; 2]>)> {
        match &self.camera {
            None => Some((
                Pinhole::nominal(track.width, track.height),
                frame.landmarks.iter().map(|p| [p.x, p.y]).collect(),
            )),
            Some(c) => {
                let pts = frame
                    .landmarks
                    .iter()
                    .map(|p| c.normalise(*p).map(|n| [n.x, n.y]))
                    .collect::<Option<Vec<_>>>()?;
                Some((Pinhole { fx: 1.0, fy: 1.0, cx: 0.0, cy: 0.0 }, pts))
            }
        }
    }

    /// FAPs for every frame of `track`; `neutral`: the neutral frame, or `None` to choose it
    /// ([`recon::pipeline::Track2d::neutral_frame`]).
    pub fn fit_track(&self, track: &Track, neutral: Option<usize>) -> Result<TrackFit> {
        let t2 = recon::pipeline::Track2d::from_track(track);
        let n0 = t2.neutral_frame(neutral).map_err(|e| Error::Input(e.to_string()))?;
        let bad_frame =
            |k: usize| Error::Input(format!("frame {k}: a landmark cannot be undistorted by the camera"));
        let f0 = t2.frames[n0].as_ref().ok_or_else(|| Error::Input(format!("frame {n0} has no face")))?;
        let (cam0, obs0) = self.pinhole_and_points(track, f0).ok_or_else(|| bad_frame(n0))?;
        let subject = subject::fit_subject(&self.basis, &cam0, &obs0, &self.options);
        let mut faps = FapSequence::new("mpeg4face fit", t2.fps);
        let mut rms = Vec::with_capacity(t2.frames.len());
        let mut ws = solve::Workspace::default();
        let zero = vec![0.0; subject.basis.faps.len()];
        let mut last: Option<FrameFit> = None;
        let neutral_inv = solve::transpose(&subject.pose.r);
        for (k, f) in t2.frames.iter().enumerate() {
            let Some(f) = f else {
                faps.frames.push(FapFrame::default());
                rms.push(None);
                last = None;
                continue;
            };
            let (cam, obs) = self.pinhole_and_points(track, f).ok_or_else(|| bad_frame(k))?;
            let fit = self.fit_frame(&subject, &cam, &obs, last.as_ref(), &zero, &mut ws);
            faps.frames.push(self.frame_faps(&subject.basis, &fit, &neutral_inv));
            rms.push(Some(fit.rms));
            last = Some(fit);
        }
        Ok(TrackFit { faps, neutral_frame: n0, subject, rms })
    }

    /// One frame: warm-started from the previous frame's fit (which is also the temporal term),
    /// or from the neutral pose after a gap.
    pub fn fit_frame(
        &self,
        subject: &Subject,
        camera: &Pinhole,
        observed: &[[f64; 2]],
        previous: Option<&FrameFit>,
        zero: &[f64],
        ws: &mut solve::Workspace,
    ) -> FrameFit {
        let problem = solve::FrameProblem {
            basis: &subject.basis,
            shape: &subject.shape,
            camera,
            observed,
            scale_px: subject.scale_px,
            model_iod: subject.model_iod,
            previous: previous.map(|p| p.theta.as_slice()),
            with_faps: true,
        };
        let (pose, theta) = match previous {
            Some(p) => (p.pose, p.theta.as_slice()),
            None => (subject.pose, zero),
        };
        problem.solve(pose, theta, &self.options, ws)
    }

    /// The FAP frame of a fit: the fitted FAPs rounded to whole units, and FAPs 48–50 from the
    /// head rotation relative to the neutral frame's, `R(t) R(n₀)⁻¹`.
    fn frame_faps(&self, basis: &LandmarkBasis, fit: &FrameFit, neutral_inv: &solve::Mat3) -> FapFrame {
        let mut out = FapFrame::default();
        for (&n, &v) in basis.faps.iter().zip(&fit.theta) {
            out.set(n, v.round() as f32);
        }
        let rel = solve::mat_mul(&fit.pose.r, neutral_inv);
        let (yaw, pitch, roll) = solve::yaw_pitch_roll(&rel);
        for (n, a) in [(48u8, pitch), (49, yaw), (50, roll)] {
            out.set(n, (a / self.au).round() as f32);
        }
        out
    }
}
