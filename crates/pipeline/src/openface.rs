//! A landmark track as OpenFace 2 writes it (`FeatureExtraction`'s per-frame CSV), for the tools and
//! scripts built around OpenFace: `frame, face_id, timestamp, confidence, success`, the gaze
//! group (`gaze_0_*`, `gaze_1_*`, `gaze_angle_x/y`; OpenFace's 56 eye-region landmarks per eye are
//! not written), the head pose (`pose_Tx…pose_Rz`) and the 68 landmarks (`x_0…x_67, y_0…y_67`), with
//! OpenFace's ", " separators and its number formats.
//!
//! The values follow OpenFace's conventions: frames 1-based; timestamps in seconds; the camera frame
//! x right, y down, z forward; `pose_T*` the 3-D face model's origin (midpoint of the eye centres,
//! [`recon::FaceModel3d::default_face`]) in millimetres; `pose_R*` the head rotation in radians as
//! R = Rx · Ry · Rz, zero for a face looking into the camera; `gaze_0` the eye on the image's left
//! (the subject's right eye), `gaze_1` the other, unit vectors in the camera frame (looking into the
//! camera is (0, 0, −1)); `gaze_angle_x/y` = atan2(g.x, −g.z), atan2(g.y, −g.z) of their mean. The
//! camera is [`recon::single_view::nominal_camera`], as everywhere without a calibrated one, so
//! distances scale with the true focal length. Eye-in-head angles are the eyeball FAPs (23–26) of
//! [`crate::add_eyeballs`]; where they are not sent (eyes closed or gated out) the eyes look straight
//! ahead in the head, as a `.fap` player shows them. A frame without a face has `success` 0,
//! `confidence` 0 and zeros elsewhere, as OpenFace writes a failed frame.

use fba::{FapFrame, FapSequence};
use nalgebra::{Rotation3, Vector2, Vector3};
use recon::pnp::{solve_pnp, HeadPose, PnpOptions};
use recon::FaceModel3d;
use track::Track;

use crate::error::{Error, Result};

/// The header line (without its line end) of the columns [`openface_csv`] writes.
pub fn openface_header() -> String {
    let mut cols: Vec<String> =
        ["frame", "face_id", "timestamp", "confidence", "success"].iter().map(|s| s.to_string()).collect();
    for c in [
        "gaze_0_x",
        "gaze_0_y",
        "gaze_0_z",
        "gaze_1_x",
        "gaze_1_y",
        "gaze_1_z",
        "gaze_angle_x",
        "gaze_angle_y",
    ] {
        cols.push(c.into());
    }
    for c in ["pose_Tx", "pose_Ty", "pose_Tz", "pose_Rx", "pose_Ry", "pose_Rz"] {
        cols.push(c.into());
    }
    cols.extend((0..68).map(|i| format!("x_{i}")));
    cols.extend((0..68).map(|i| format!("y_{i}")));
    cols.join(", ")
}

/// One frame's head pose and gaze, in OpenFace's terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenFacePose {
    /// `pose_Tx, pose_Ty, pose_Tz`: the face model's origin in the camera frame, millimetres.
    pub translation: [f64; 3],
    /// `pose_Rx, pose_Ry, pose_Rz`: radians, R = Rx · Ry · Rz.
    pub rotation: [f64; 3],
    /// `gaze_0_*` (the subject's right eye) and `gaze_1_*` (left eye): unit vectors, camera frame.
    pub gaze: [[f64; 3]; 2],
}

impl OpenFacePose {
    /// `gaze_angle_x, gaze_angle_y` of the mean gaze direction.
    pub fn gaze_angles(&self) -> [f64; 2] {
        let g = Vector3::from(self.gaze[0]) + Vector3::from(self.gaze[1]);
        [g.x.atan2(-g.z), g.y.atan2(-g.z)]
    }
}

/// The rotation R·C of a pose R (face frame → camera) expressed from a face looking into the camera:
/// C = diag(1, −1, −1) is that face's rotation ([`recon::pnp::frontal`]), so a frontal face gives the
/// identity. Returned as OpenFace's Euler angles (R = Rx(a) · Ry(b) · Rz(c)).
pub fn openface_euler(pose: &HeadPose) -> [f64; 3] {
    let m = (pose.rotation * recon::pnp::frontal()).into_inner();
    let b = m[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-m[(1, 2)]).atan2(m[(2, 2)]);
    let c = (-m[(0, 1)]).atan2(m[(0, 0)]);
    [a, b, c]
}

/// The direction an eye looks in the camera frame, for a head pose and eye-in-head angles (FAP
/// units: 1e-5 rad, MPEG-4 signs, the same rotation order as the head's FAPs 48–50).
pub fn gaze_direction(pose: &HeadPose, yaw_au: f64, pitch_au: f64) -> [f64; 3] {
    let in_head = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw_au * 1e-5)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch_au * 1e-5)
        * Vector3::z();
    let g = (pose.rotation * in_head).normalize();
    [g.x, g.y, g.z]
}

/// Head pose and gaze of every frame of `track` (`None` without a face, or where no pose puts the
/// face in front of the camera), the eyes from `eyeballs` (one frame per track frame; FAPs 23–26).
pub fn openface_poses(track: &Track, eyeballs: &FapSequence) -> Result<Vec<Option<OpenFacePose>>> {
    let camera = recon::single_view::nominal_camera(track.width, track.height)
        .map_err(|e| Error::Input(format!("OpenFace CSV: {e}")))?;
    let model = FaceModel3d::default_face();
    let mut previous: Option<HeadPose> = None;
    let none = FapFrame::default();
    let mut out = Vec::with_capacity(track.frames.len());
    for (i, f) in track.frames.iter().enumerate() {
        let Some(lm) = f.landmarks.as_ref().filter(|l| l.len() == 68) else {
            out.push(None);
            continue;
        };
        let px: Vec<Option<Vector2<f64>>> =
            lm.iter().map(|p| Some(Vector2::new(p[0] as f64, p[1] as f64))).collect();
        let opts = PnpOptions { initial: previous, ..PnpOptions::default() };
        let Ok(pose) = solve_pnp(&camera, &model.points, &px, &opts) else {
            out.push(None);
            continue;
        };
        previous = Some(pose);
        let eyes = eyeballs.frames.get(i).unwrap_or(&none);
        let get = |n: u8| eyes.get(n).map_or(0.0, f64::from);
        // FAP 23/25: the subject's left eyeball (yaw, pitch); 24/26: the right one.
        let right = gaze_direction(&pose, get(24), get(26));
        let left = gaze_direction(&pose, get(23), get(25));
        out.push(Some(OpenFacePose {
            translation: [pose.translation.x, pose.translation.y, pose.translation.z],
            rotation: openface_euler(&pose),
            gaze: [right, left],
        }));
    }
    Ok(out)
}

/// `track` as an OpenFace 2 CSV (header and one line per frame), the eyes from `eyeballs` (see
/// [`openface_poses`]).
pub fn openface_csv(track: &Track, eyeballs: &FapSequence) -> Result<String> {
    use std::fmt::Write;
    let poses = openface_poses(track, eyeballs)?;
    let mut s = openface_header();
    s.push('\n');
    for (f, pose) in track.frames.iter().zip(&poses) {
        let face = f.landmarks.as_ref().filter(|l| l.len() == 68);
        let success = face.is_some() && pose.is_some();
        let confidence = if success { f.confidence.clamp(0.0, 1.0) as f64 } else { 0.0 };
        // OpenFace: frame and face_id as integers, timestamp to 3 decimals, confidence to 2, success 0/1.
        let _ = write!(s, "{}, 0, {:.3}, {:.2}, {}", f.index + 1, f.time, confidence, success as u8);
        match (face, pose) {
            (Some(lm), Some(p)) => {
                for g in &p.gaze {
                    let _ = write!(s, ", {:.6}, {:.6}, {:.6}", g[0], g[1], g[2]);
                }
                let [ax, ay] = p.gaze_angles();
                let _ = write!(s, ", {ax:.3}, {ay:.3}");
                let [tx, ty, tz] = p.translation;
                let [rx, ry, rz] = p.rotation;
                let _ = write!(s, ", {tx:.1}, {ty:.1}, {tz:.1}, {rx:.3}, {ry:.3}, {rz:.3}");
                for q in lm {
                    let _ = write!(s, ", {:.1}", q[0]);
                }
                for q in lm {
                    let _ = write!(s, ", {:.1}", q[1]);
                }
            }
            _ => {
                for _ in 0..(8 + 6 + 136) {
                    s.push_str(", 0");
                }
            }
        }
        s.push('\n');
    }
    Ok(s)
}

/// The eyeball FAPs [`openface_csv`] takes, computed from `track`'s irises as `run` does
/// ([`crate::add_eyeballs`] against the neutral frame recon chooses); an empty sequence when the
/// track has no irises or no neutral frame.
pub fn openface_eyeballs(track: &Track) -> FapSequence {
    let mut seq = FapSequence::new("eyeballs", track.fps as f32);
    seq.frames = vec![FapFrame::default(); track.frames.len()];
    let t2 = recon::pipeline::Track2d::from_track(track);
    if let Ok(n0) = t2.neutral_frame(None) {
        let _ = crate::add_eyeballs(track, &mut seq, n0);
    }
    seq
}

#[cfg(test)]
mod tests {
    use super::*;
    use recon::pnp::HeadAngles;
    use track::TrackFrame;

    /// A track of the built-in 3-D face seen by the nominal camera of a 640×480 frame at `poses`.
    fn synthetic(poses: &[HeadPose]) -> Track {
        let camera = recon::single_view::nominal_camera(640, 480).unwrap();
        let model = FaceModel3d::default_face();
        let frames = poses
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                let lm = model
                    .points
                    .iter()
                    .map(|p| {
                        let q = camera.project(&pose.apply(p)).unwrap();
                        [q.x as f32, q.y as f32]
                    })
                    .collect();
                TrackFrame { landmarks: Some(lm), confidence: 1.0, ..TrackFrame::empty(i, i as f64 / 25.0) }
            })
            .collect();
        Track { fps: 25.0, width: 640, height: 480, method: "synthetic".into(), model: String::new(), frames }
    }

    fn pose(pitch: f64, yaw: f64, roll: f64) -> HeadPose {
        HeadPose::from_angles(&HeadAngles { pitch, yaw, roll }, Vector3::new(20.0, -10.0, 600.0))
    }

    fn none() -> FapSequence {
        FapSequence::new("none", 25.0)
    }

    /// Known head poses come back in OpenFace's terms: the translation in mm, and R = Rx·Ry·Rz of
    /// the rotation from a frontal face, in the camera frame (a turn to the subject's left is a
    /// negative rotation about the camera's downward y axis; a nod down a positive one about x).
    #[test]
    fn known_poses_come_back_in_openface_terms() {
        let poses = [pose(0.0, 0.0, 0.0), pose(0.0, 0.3, 0.0), pose(0.2, 0.0, 0.0), pose(0.0, 0.0, 0.25)];
        let out = openface_poses(&synthetic(&poses), &none()).unwrap();
        let expect = [[0.0, 0.0, 0.0], [0.0, -0.3, 0.0], [0.2, 0.0, 0.0], [0.0, 0.0, -0.25]];
        for (got, want) in out.iter().zip(expect) {
            let got = got.unwrap();
            for k in 0..3 {
                assert!((got.rotation[k] - want[k]).abs() < 1e-4, "{:?} vs {want:?}", got.rotation);
                let t = [20.0, -10.0, 600.0][k];
                assert!((got.translation[k] - t).abs() < 0.05, "{:?}", got.translation);
            }
        }
        // Eyes centred in the head look where the face points: into the camera when frontal, and
        // to the image's right (positive gaze_angle_x) when the subject turns to their left.
        let frontal = out[0].unwrap();
        for g in frontal.gaze {
            assert!((g[2] + 1.0).abs() < 1e-6 && g[0].abs() < 1e-6, "{g:?}");
        }
        let [ax, ay] = out[1].unwrap().gaze_angles();
        assert!((ax - 0.3).abs() < 1e-4 && ay.abs() < 1e-4, "{ax} {ay}");
    }

    /// The eyeball FAPs turn each eye on its own: the subject's right eye is `gaze_0`.
    #[test]
    fn eyeball_faps_turn_the_named_eye() {
        let track = synthetic(&[pose(0.0, 0.0, 0.0)]);
        let mut eyes = none();
        let mut f = FapFrame::default();
        f.set(24, 20_000.0); // yaw_r_eyeball, 0.2 rad
        f.set(25, 10_000.0); // pitch_l_eyeball, 0.1 rad
        eyes.frames.push(f);
        let p = openface_poses(&track, &eyes).unwrap()[0].unwrap();
        let [r, l] = p.gaze;
        assert!((r[0] - 0.2f64.sin()).abs() < 1e-3 && r[1].abs() < 1e-3, "{r:?}");
        assert!(l[0].abs() < 1e-3 && (l[1].abs() - 0.1f64.sin()).abs() < 1e-3, "{l:?}");
    }

    /// The CSV: OpenFace's header, one line per frame with as many fields, a frame without a face
    /// as a failed frame, frames 1-based, landmarks to 0.1 px.
    #[test]
    fn the_csv_has_openface_columns_and_failed_frames() {
        let mut track = synthetic(&[pose(0.0, 0.1, 0.0), pose(0.0, 0.0, 0.0)]);
        track.frames[1] = TrackFrame::empty(1, 0.04);
        let csv = openface_csv(&track, &none()).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        let header: Vec<&str> = lines[0].split(", ").collect();
        assert_eq!(header.len(), 5 + 8 + 6 + 136);
        assert_eq!(&header[..6], ["frame", "face_id", "timestamp", "confidence", "success", "gaze_0_x"]);
        assert_eq!(header[13], "pose_Tx");
        assert_eq!(header[19], "x_0");
        assert_eq!(header[87], "y_0");
        assert_eq!(*header.last().unwrap(), "y_67");
        let row: Vec<&str> = lines[1].split(", ").collect();
        assert_eq!(row.len(), header.len());
        assert_eq!(&row[..5], ["1", "0", "0.000", "1.00", "1"]);
        let x0: f32 = row[19].parse().unwrap();
        assert!((x0 - track.frames[0].landmarks.as_ref().unwrap()[0][0]).abs() <= 0.05);
        let failed: Vec<&str> = lines[2].split(", ").collect();
        assert_eq!(failed.len(), header.len());
        assert_eq!(&failed[..5], ["2", "0", "0.040", "0.00", "0"]);
        assert!(failed[5..].iter().all(|v| *v == "0"));
    }
}
