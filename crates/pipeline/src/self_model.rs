//! The filmed person as the avatar (paper §VII, Fig. 15: "after determining the head motion, we
//! then can reconstruct most of the MPEG-4 feature points in 3-D space and generating the texture
//! image from the video sequence"): from a tracked clip, the head pose of every frame by PnP with a
//! nominal camera (§III-E), a neutral frontal frame and frames where the head turns left and right;
//! the 68 landmarks in 3-D — x, y from the frontal frame, depth triangulated from the rays of the
//! frontal and turned frames (the poses refined against the recovered shape, a few rounds); the
//! generic face fitted to them and textured from those frames by
//! [`animate::personalize::from_views`].

use std::collections::BTreeMap;
use std::time::Instant;

use animate::personalize::from_views::{personalize_from_views, SubjectPoints, ViewsOptions, ViewsReport};
use animate::personalize::view::{View, ViewCamera};
use animate::FaceModel;
use image::RgbImage;
use nalgebra::{Matrix3, Vector2, Vector3};
use recon::camera::Camera;
use recon::model::FaceModel3d;
use recon::pnp::{lift_single_view, solve_pnp, HeadPose, PnpOptions};
use serde::Serialize;
use track::video::VideoReader;

use crate::error::{Error, Result};

/// Largest |yaw| and |pitch| (degrees, against the 3-D landmark model's frontal pose) of a frontal
/// frame.
pub const FRONTAL_YAW_DEG: f64 = 12.0;
/// See [`FRONTAL_YAW_DEG`].
pub const FRONTAL_PITCH_DEG: f64 = 20.0;
/// Least head turn (degrees of yaw from the frontal frame) of a turned frame.
pub const MIN_TURN_DEG: f64 = 12.0;
/// Largest head turn used: beyond it the tracker's far-side landmarks slide along the silhouette.
pub const MAX_TURN_DEG: f64 = 45.0;
/// Inner-lip gap / inter-ocular distance below which a mouth counts as closed.
pub const CLOSED_MOUTH: f64 = 0.06;

/// What to build.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfOptions {
    /// Turned frames used per side (left, right).
    pub turned_per_side: usize,
    /// Rounds of pose refinement and triangulation (the alternation converges slowly: on exact
    /// projections 3 rounds leave 1.8 mm RMS, 30 rounds 0.07 mm).
    pub rounds: usize,
    /// The fit and texture settings.
    pub views: ViewsOptions,
}

impl Default for SelfOptions {
    fn default() -> Self {
        SelfOptions { turned_per_side: 2, rounds: 40, views: ViewsOptions::default() }
    }
}

/// One frame the self-model uses.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct UsedFrame {
    /// Frame number (0-based).
    pub frame: usize,
    /// Head yaw relative to the frontal frame, degrees (positive: turned to the subject's left).
    pub yaw_deg: f64,
    /// Head pitch relative to the frontal frame, degrees.
    pub pitch_deg: f64,
}

/// How the self-model was made (`summary.json`'s `self_model`).
#[derive(Debug, Clone, Serialize)]
pub struct SelfReport {
    /// The frontal neutral frame.
    pub frontal: UsedFrame,
    /// Its head yaw and pitch against the landmark model's frontal pose, degrees.
    pub frontal_pose_deg: [f64; 2],
    /// Turned frames (shape and texture).
    pub turned: Vec<UsedFrame>,
    /// Landmarks whose depth was triangulated (the rest keep the generic depth).
    pub landmarks_with_depth: usize,
    /// One line on what the shape and texture come from.
    pub method: String,
    /// The fit's figures (scales, texel shares per frame).
    pub fit: ViewsReport,
    /// Wall-clock seconds: choosing frames and poses, decoding them, fitting and texturing.
    pub seconds: f64,
}

/// The frames a self-model is built from, chosen from a track.
#[derive(Debug, Clone)]
pub struct SelfPlan {
    /// The nominal camera of the clip.
    pub camera: Camera,
    /// The frontal neutral frame.
    pub frontal: usize,
    /// Turned frames, the most useful first.
    pub turned: Vec<usize>,
    /// Head pose of every frame with a face (against the 3-D landmark model).
    pub poses: Vec<Option<HeadPose>>,
}

impl SelfPlan {
    /// Every frame the model needs the image of: the frontal one first.
    pub fn frames(&self) -> Vec<usize> {
        std::iter::once(self.frontal).chain(self.turned.iter().copied()).collect()
    }
}

fn px(lm: &[[f32; 2]]) -> Vec<Option<Vector2<f64>>> {
    lm.iter().map(|p| Some(Vector2::new(p[0] as f64, p[1] as f64))).collect()
}

fn gap(lm: &[[f32; 2]], a: usize, b: usize) -> f64 {
    ((lm[a][0] - lm[b][0]) as f64).hypot((lm[a][1] - lm[b][1]) as f64)
}

fn mouth_open(lm: &[[f32; 2]]) -> f64 {
    gap(lm, 62, 66) / gap(lm, 36, 45).max(1e-9)
}

fn eyes_open(lm: &[[f32; 2]]) -> f64 {
    (gap(lm, 37, 41) + gap(lm, 38, 40) + gap(lm, 43, 47) + gap(lm, 44, 46))
        / (4.0 * gap(lm, 36, 45).max(1e-9))
}

/// Choose the frames of a self-model from a track's landmarks (`None`: no face), filmed at
/// `width` × `height`: a frontal frame (|yaw| ≤ 12°, |pitch| ≤ 20°) with the mouth closed and the
/// eyes open — `neutral` when it qualifies, else the most frontal such frame — and up to
/// `per_side` frames turned 12°–45° to each side (the nearest to 30° first, a closed mouth
/// preferred), at least 8° apart in yaw. An error
/// naming what is missing when no frame qualifies as frontal.
pub fn plan_self_model(
    frames: &[Option<Vec<[f32; 2]>>],
    width: u32,
    height: u32,
    neutral: Option<usize>,
    per_side: usize,
) -> Result<SelfPlan> {
    let camera = recon::nominal_camera(width, height).map_err(crate::error::input)?;
    let model = FaceModel3d::default_face();
    let poses: Vec<Option<HeadPose>> = frames
        .iter()
        .map(|f| {
            let f = f.as_ref().filter(|l| l.len() == 68)?;
            solve_pnp(&camera, &model.points, &px(f), &PnpOptions::default()).ok()
        })
        .collect();
    let deg = |r: f64| r.to_degrees();
    let angles: Vec<Option<(f64, f64)>> =
        poses.iter().map(|p| p.map(|p| (deg(p.angles().yaw), deg(p.angles().pitch)))).collect();
    let tracked: Vec<usize> = (0..frames.len()).filter(|&i| angles[i].is_some()).collect();
    if tracked.is_empty() {
        return Err(Error::Input("no frame has a face with a head pose".into()));
    }
    let lm = |i: usize| frames[i].as_deref().unwrap_or(&[]);
    let mut eyes: Vec<f64> = tracked.iter().map(|&i| eyes_open(lm(i))).collect();
    eyes.sort_by(|a, b| a.total_cmp(b));
    let median_eyes = eyes[eyes.len() / 2];
    let frontal_ok = |i: usize| {
        angles[i].is_some_and(|(y, p)| y.abs() <= FRONTAL_YAW_DEG && p.abs() <= FRONTAL_PITCH_DEG)
            && mouth_open(lm(i)) <= CLOSED_MOUTH
            && eyes_open(lm(i)) >= 0.8 * median_eyes
    };
    let frontal = match neutral.filter(|&n| n < frames.len() && frontal_ok(n)) {
        Some(n) => n,
        None => {
            let best = tracked.iter().copied().filter(|&i| frontal_ok(i)).min_by(|&a, &b| {
                let y = |i: usize| angles[i].map_or(f64::INFINITY, |(y, p)| y.abs() + 0.5 * p.abs());
                y(a).total_cmp(&y(b))
            });
            match best {
                Some(b) => b,
                None => {
                    let most = tracked
                        .iter()
                        .copied()
                        .min_by(|&a, &b| {
                            let y = |i: usize| angles[i].map_or(f64::INFINITY, |(y, _)| y.abs());
                            y(a).total_cmp(&y(b))
                        })
                        .unwrap_or(0);
                    let (y, p) = angles[most].unwrap_or((f64::NAN, f64::NAN));
                    return Err(Error::Input(format!(
                        "no frame shows the face frontal (|yaw| ≤ {FRONTAL_YAW_DEG}°, |pitch| ≤ \
                         {FRONTAL_PITCH_DEG}°) with the mouth closed and the eyes open: the most frontal \
                         tracked frame, {most}, is at yaw {y:.0}°, pitch {p:.0}°, mouth gap {:.2} of the eye \
                         distance",
                        mouth_open(lm(most))
                    )));
                }
            }
        }
    };
    let yaw0 = angles[frontal].map_or(0.0, |a| a.0);
    let mut turned = vec![];
    for side in [1.0f64, -1.0] {
        // candidates on this side, the nearest to 30° first
        let mut c: Vec<(usize, f64)> = tracked
            .iter()
            .filter_map(|&i| {
                let (y, p) = angles[i]?;
                let rel = side * (y - yaw0);
                let ok = (MIN_TURN_DEG..=MAX_TURN_DEG).contains(&rel)
                    && (p - angles[frontal].map_or(0.0, |a| a.1)).abs() <= FRONTAL_PITCH_DEG;
                ok.then_some((i, rel))
            })
            .collect();
        // the nearest to 30°, a closed mouth counting as 10° nearer (its lips triangulate too)
        let cost = |&(i, rel): &(usize, f64)| {
            (rel - 30.0).abs() - if mouth_open(lm(i)) <= CLOSED_MOUTH { 10.0 } else { 0.0 }
        };
        c.sort_by(|a, b| cost(a).total_cmp(&cost(b)));
        let mut chosen: Vec<(usize, f64)> = vec![];
        for (i, rel) in c {
            if chosen.len() >= per_side {
                break;
            }
            if chosen.iter().all(|(_, r)| (r - rel).abs() >= 8.0) {
                chosen.push((i, rel));
            }
        }
        turned.extend(chosen.into_iter().map(|x| x.0));
    }
    Ok(SelfPlan { camera, frontal, turned, poses })
}

/// The 3-D landmarks of the subject in the landmark model's face frame, with whether each depth was
/// triangulated, and the refined head pose of each planned frame (frontal first).
pub fn subject_points(
    plan: &SelfPlan,
    frames: &[Option<Vec<[f32; 2]>>],
    rounds: usize,
) -> Result<(SubjectPoints, Vec<HeadPose>)> {
    let model = FaceModel3d::default_face();
    let cam = &plan.camera;
    let ids = plan.frames();
    let lm: Vec<Vec<Option<Vector2<f64>>>> =
        ids.iter().map(|&i| px(frames[i].as_deref().unwrap_or(&[]))).collect();
    let mut poses: Vec<HeadPose> = ids
        .iter()
        .map(|&i| plan.poses[i].ok_or_else(|| Error::Internal(format!("frame {i}: no head pose"))))
        .collect::<Result<_>>()?;
    // the frontal frame's landmarks on the model at its pose, into the face frame
    let to_face = |pose: &HeadPose, y: Vector3<f64>| pose.rotation.inverse() * (y - pose.translation);
    let lifted = lift_single_view(cam, &poses[0], &model.points, &lm[0]);
    let mut shape: Vec<Vector3<f64>> =
        lifted.iter().zip(&model.points).map(|(l, m)| l.map_or(*m, |y| to_face(&poses[0], y))).collect();
    let mut measured = vec![false; 68];
    let closed: Vec<bool> =
        ids.iter().map(|&i| mouth_open(frames[i].as_deref().unwrap_or(&[])) <= CLOSED_MOUTH).collect();
    let rays = |pose: &HeadPose, p: &Option<Vector2<f64>>| -> Option<(Vector3<f64>, Vector3<f64>)> {
        let n = cam.normalise((*p)?)?;
        let d = pose.rotation.inverse() * Vector3::new(n.x, n.y, 1.0).normalize();
        Some((pose.rotation.inverse() * -pose.translation, d))
    };
    if ids.len() > 1 {
        for _ in 0..rounds.max(1) {
            for (k, pose) in poses.iter_mut().enumerate() {
                let opts = PnpOptions {
                    initial: Some(*pose),
                    weights: Some(surface_weights()),
                    ..PnpOptions::default()
                };
                if let Ok(p) = solve_pnp(cam, &shape, &lm[k], &opts) {
                    *pose = p;
                }
            }
            // the brows, nose, eyes and mouth are surface points every view sees; the contour
            // (0–16) is a silhouette that slides over the face as it turns
            for (i, point) in shape.iter_mut().enumerate().skip(17) {
                // the lips only from frames whose mouth is closed, as the frontal frame's is
                let r: Vec<(Vector3<f64>, Vector3<f64>)> = poses
                    .iter()
                    .zip(&lm)
                    .zip(&closed)
                    .filter(|(_, c)| i < 48 || **c)
                    .filter_map(|((p, l), _)| rays(p, &l[i]))
                    .collect();
                let spread = r.iter().skip(1).map(|(_, d)| d.angle(&r[0].1)).fold(0.0f64, f64::max);
                if r.len() < 2 || spread.to_degrees() < 0.5 * MIN_TURN_DEG {
                    continue;
                }
                let (mut a, mut b) = (Matrix3::<f64>::zeros(), Vector3::<f64>::zeros());
                for (c, d) in &r {
                    let m = Matrix3::identity() - d * d.transpose();
                    a += m;
                    b += m * c;
                }
                if let Some(x) = a.try_inverse().map(|inv| inv * b) {
                    if x.iter().all(|v| v.is_finite()) {
                        *point = x;
                        measured[i] = true;
                    }
                }
            }
        }
    }
    let pts = SubjectPoints {
        ibug68: shape.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
        depth_measured: measured,
    };
    Ok((pts, poses))
}

/// PnP weights against the recovered shape: [`recon::pnp::rigid_weights`] without the face
/// contour (0–16), which is where the face turns away from the camera, not a point on it.
fn surface_weights() -> Vec<f64> {
    let mut w = recon::pnp::rigid_weights().to_vec();
    w[..17].iter_mut().for_each(|x| *x = 0.0);
    w
}

fn view_camera(cam: &Camera, pose: &HeadPose) -> ViewCamera {
    let r = pose.rotation.matrix();
    ViewCamera {
        rotation: [0, 1, 2].map(|i| [0, 1, 2].map(|j| r[(i, j)] as f32)),
        translation: [0, 1, 2].map(|i| pose.translation[i] as f32),
        focal: cam.intrinsics.fx as f32,
        principal: [cam.intrinsics.cx as f32, cam.intrinsics.cy as f32],
    }
}

/// Build the self-model from `generic`, the track's landmarks and the images of the planned frames
/// (`images[frame]`).
pub fn build_self_model(
    generic: &FaceModel,
    plan: &SelfPlan,
    frames: &[Option<Vec<[f32; 2]>>],
    images: &BTreeMap<usize, RgbImage>,
    opts: &SelfOptions,
) -> Result<(FaceModel, SelfReport)> {
    let t = Instant::now();
    let (points, poses) = subject_points(plan, frames, opts.rounds)?;
    let ids = plan.frames();
    let a0 = poses[0].angles();
    let mut views = vec![];
    let mut used = vec![];
    for (k, &i) in ids.iter().enumerate() {
        let image = images.get(&i).ok_or_else(|| Error::Internal(format!("frame {i} was not decoded")))?;
        let a = poses[k].angles();
        let u = UsedFrame {
            frame: i,
            yaw_deg: (a.yaw - a0.yaw).to_degrees(),
            pitch_deg: (a.pitch - a0.pitch).to_degrees(),
        };
        views.push(View {
            image,
            camera: view_camera(&plan.camera, &poses[k]),
            landmarks: frames[i].as_deref().unwrap_or(&[]),
            name: format!("frame {i}, yaw {:+.0}°", u.yaw_deg),
        });
        used.push(u);
    }
    let fit = personalize_from_views(generic, &points, &views, &opts.views)
        .map_err(|e| Error::Input(format!("fitting the face to the clip: {e}")))?;
    let with_depth = points.depth_measured.iter().filter(|m| **m).count();
    let method = if ids.len() > 1 {
        format!(
            "shape: x, y from frontal frame {}, depth of {with_depth} landmarks triangulated with {} turned \
             frame(s); texture from those {} frames by multi-direction mapping",
            plan.frontal,
            ids.len() - 1,
            ids.len()
        )
    } else {
        format!(
            "little head motion (no frame turned {MIN_TURN_DEG}°–{MAX_TURN_DEG}°): \
             shape x, y from frontal frame {}, depth of the generic face; texture from the frontal frame \
             only, the sides grown from its edge",
            plan.frontal
        )
    };
    let mut frontal = used.remove(0);
    frontal.yaw_deg = 0.0;
    frontal.pitch_deg = 0.0;
    let report = SelfReport {
        frontal,
        frontal_pose_deg: [a0.yaw.to_degrees(), a0.pitch.to_degrees()],
        turned: used,
        landmarks_with_depth: with_depth,
        method,
        fit: fit.report,
        seconds: t.elapsed().as_secs_f64(),
    };
    Ok((fit.model, report))
}

/// Decode the frames `wanted` of a video.
pub fn decode_frames(reader: &mut VideoReader, wanted: &[usize]) -> Result<BTreeMap<usize, RgbImage>> {
    let mut out = BTreeMap::new();
    let last = wanted.iter().copied().max().unwrap_or(0);
    for f in reader.by_ref() {
        let f = f.map_err(crate::error::input)?;
        if wanted.contains(&f.index) {
            out.insert(f.index, f.image);
        }
        if f.index >= last {
            break;
        }
    }
    if let Some(m) = wanted.iter().find(|i| !out.contains_key(i)) {
        return Err(Error::Input(format!("frame {m} could not be decoded a second time")));
    }
    Ok(out)
}

/// The whole self-model of a tracked clip: plan, decode the frames (`reader` opened afresh), build.
pub fn self_model_from_clip(
    generic: &FaceModel,
    track: &track::tracker::Track,
    reader: &mut VideoReader,
    neutral: Option<usize>,
    opts: &SelfOptions,
) -> Result<(FaceModel, SelfReport)> {
    let t = Instant::now();
    let frames: Vec<Option<Vec<[f32; 2]>>> = track
        .frames
        .iter()
        .map(|f| {
            f.landmarks
                .as_ref()
                .filter(|l| l.len() == 68 && l.iter().all(|p| p[0].is_finite() && p[1].is_finite()))
                .cloned()
        })
        .collect();
    let (w, h) = (reader.info().width, reader.info().height);
    let plan = plan_self_model(&frames, w, h, neutral, opts.turned_per_side)?;
    let images = decode_frames(reader, &plan.frames())?;
    let (model, mut report) = build_self_model(generic, &plan, &frames, &images, opts)?;
    report.seconds = t.elapsed().as_secs_f64();
    Ok((model, report))
}
