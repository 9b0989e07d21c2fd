//! `avatar.json`: what the animated face does, frame by frame, in the terms of the source's track —
//! the model's 68 landmark points ([`landmarks`]) deformed by the frame's FAPs (held as an MPEG-4
//! decoder holds them) and projected by the camera that renders the avatar half of
//! `side_by_side.mp4` ([`project`]), and each eye's lid aperture. With `track.json` it is the input
//! of the transfer score ([`mod@crate::transfer`]).
//!
//! ```json
//! { "fps": 25.0, "width": 512, "height": 512, "model": "mediapipe-canonical",
//!   "landmarks": "MediaPipe mesh vertices (track::mesh::ibug)",
//!   "camera": { "eye": [x, y, z], "target": [x, y, z], "up": [x, y, z], "fov_y_deg": 25.0 },
//!   "frames": [ { "index": 0, "landmarks": [[x, y], … 68], "lids": [left, right] },
//!               { "index": 1, "landmarks": null, "lids": null } ] }
//! ```
//!
//! - `landmarks`: pixels of the `width × height` avatar image (origin at the top-left pixel's centre),
//!   in iBUG order; in `side_by_side.mp4` the avatar image is the right half, starting at the source
//!   half's width.
//! - `lids`: `[subject's left, subject's right]`, the distance between the eyelid feature points
//!   (FDP 3.1–3.3 and 3.2–3.4, which eyelid FAPs 19–22 move), projected, over the projected distance
//!   of the outer eye corners (landmarks 36, 45): the units of the source's eye opening.
//! - Frames whose source frame has no face (`"landmarks": null` in `track.json`) have `null`
//!   landmarks and lids here: the avatar shows the neutral face there ([`crate::unmeasured`]),
//!   which is not a measurement.

pub mod landmarks;
pub mod project;

use std::path::Path;

use animate::{Camera, FaceModel, FapEngine};
use fba::{fp, FapSequence};
use serde::{Deserialize, Serialize};
use track::landmarks::Point2;
use track::tracker::Track;

use crate::error::{Error, Result};
pub use landmarks::{landmark_binding, LandmarkBinding};
pub use project::Projection;

/// The render camera, as written in `avatar.json`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct CameraJson {
    /// Centre of projection (model frame).
    pub eye: [f32; 3],
    /// The point looked at.
    pub target: [f32; 3],
    /// The up direction.
    pub up: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// One frame of `avatar.json`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct AvatarFrame {
    /// The frame's number (0-based), as in the track.
    pub index: usize,
    /// The 68 projected landmark points; `null` where the source frame has no face (the key itself
    /// is required).
    #[serde(deserialize_with = "Option::deserialize")]
    pub landmarks: Option<Vec<Point2>>,
    /// Lid apertures `[left, right]` in units of the outer eye-corner distance; `null` with the
    /// landmarks.
    #[serde(default)]
    pub lids: Option<[f32; 2]>,
}

/// `avatar.json`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct AvatarTrack {
    /// Frame rate, the track's.
    pub fps: f64,
    /// Width of the avatar image, pixels.
    pub width: u32,
    /// Height of the avatar image, pixels.
    pub height: u32,
    /// The face model's name.
    pub model: String,
    /// Where the model's 68 landmark points come from.
    pub landmarks: String,
    /// The render camera.
    pub camera: CameraJson,
    /// One per track frame.
    pub frames: Vec<AvatarFrame>,
}

fn dist(a: Point2, b: Point2) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The avatar of `faps` on `model`, rendered `size × size` by the camera `side_by_side.mp4` uses
/// ([`animate::player::face_camera`]), for the frames of `track`.
pub fn avatar_track(
    model: &FaceModel,
    engine: &FapEngine,
    faps: &FapSequence,
    track: &Track,
    binding: &LandmarkBinding,
    size: u32,
) -> Result<AvatarTrack> {
    let camera: Camera = animate::player::face_camera(model, 1.0);
    let proj = Projection::new(&camera, size, size);
    let held = animate::player::held_frames(faps);
    let lid_points = [[fp(3, 1), fp(3, 3)], [fp(3, 2), fp(3, 4)]];
    let lid_bound = lid_points
        .iter()
        .map(|pair| {
            pair.iter()
                .map(|f| {
                    model.binding.points.get(f).cloned().ok_or_else(|| {
                        Error::Input(format!(
                            "model {:?}: its FDP binding lacks eyelid point {f}",
                            model.mesh.name
                        ))
                    })
                })
                .collect::<Result<Vec<_>>>()
        })
        .collect::<Result<Vec<_>>>()?;
    let mut pos = Vec::new();
    let mut frames = Vec::with_capacity(track.frames.len());
    for (k, tf) in track.frames.iter().enumerate() {
        if tf.landmarks.is_none() {
            frames.push(AvatarFrame { index: tf.index, landmarks: None, lids: None });
            continue;
        }
        let fap = held.get(k).cloned().unwrap_or_default();
        engine.deform(&fap, &mut pos);
        let at = |b: &animate::BoundPoint| -> Result<Point2> {
            proj.project(b.position(&model.mesh, &pos)).ok_or_else(|| {
                Error::Internal(format!("frame {k}: a landmark of the avatar is behind the camera"))
            })
        };
        let lms = binding.points.iter().map(at).collect::<Result<Vec<Point2>>>()?;
        let iod = dist(lms[36], lms[45]);
        let mut lids = [0.0f32; 2];
        for (e, pair) in lid_bound.iter().enumerate() {
            let (u, l) = (at(&pair[0])?, at(&pair[1])?);
            lids[e] = if iod > 0.0 { dist(u, l) / iod } else { 0.0 };
        }
        frames.push(AvatarFrame { index: tf.index, landmarks: Some(lms), lids: Some(lids) });
    }
    Ok(AvatarTrack {
        fps: track.fps,
        width: size,
        height: size,
        model: model.mesh.name.clone(),
        landmarks: binding.source.clone(),
        camera: CameraJson {
            eye: camera.eye,
            target: camera.target,
            up: camera.up,
            fov_y_deg: camera.fov_y_deg,
        },
        frames,
    })
}

impl AvatarTrack {
    /// Write as JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let json = serde_json::to_string(self)
            .map_err(|e| Error::Internal(format!("serialising the avatar: {e}")))?;
        fba::write_atomic(path, json.as_bytes())?;
        Ok(())
    }

    /// Parse and check `avatar.json` text; `path` names it in errors. Every frame with landmarks has
    /// 68 finite points and two finite, non-negative lid apertures.
    pub fn parse(text: &str, path: &Path) -> Result<AvatarTrack> {
        let bad = |m: String| Error::Input(format!("{}: {m}", path.display()));
        let a: AvatarTrack = serde_json::from_str(text).map_err(|e| {
            bad(format!("not an avatar file (line {}, column {}): {e}", e.line(), e.column()))
        })?;
        if !(a.fps.is_finite() && a.fps > 0.0) {
            return Err(bad(format!("fps {} is not a positive number", a.fps)));
        }
        for (k, f) in a.frames.iter().enumerate() {
            match (&f.landmarks, &f.lids) {
                (Some(l), _) if l.len() != 68 => {
                    return Err(bad(format!("frame {k}: landmarks: expected 68 points, found {}", l.len())))
                }
                (Some(l), _) if l.iter().flatten().any(|c| !c.is_finite()) => {
                    return Err(bad(format!("frame {k}: landmarks: a coordinate is not a finite number")))
                }
                (Some(_), None) => return Err(bad(format!("frame {k}: landmarks without lids"))),
                (None, Some(_)) => return Err(bad(format!("frame {k}: lids without landmarks"))),
                (_, Some(l)) if l.iter().any(|v| !(v.is_finite() && *v >= 0.0)) => {
                    return Err(bad(format!("frame {k}: lids {l:?}: expected two non-negative numbers")))
                }
                _ => {}
            }
        }
        Ok(a)
    }

    /// Read and check `avatar.json` ([`AvatarTrack::parse`]).
    pub fn read(path: &Path) -> Result<AvatarTrack> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Input(format!("{}: cannot read: {e}", path.display())))?;
        Self::parse(&text, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(frames: &str) -> String {
        format!(
            r#"{{"fps": 25.0, "width": 512, "height": 512, "model": "m", "landmarks": "l",
               "camera": {{"eye": [0, 0, 1], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 25}},
               "frames": [{frames}]}}"#
        )
    }

    fn points(n: usize) -> String {
        let p: Vec<String> = (0..n).map(|i| format!("[{i}, {i}]")).collect();
        format!("[{}]", p.join(", "))
    }

    #[test]
    fn a_good_file_reads_and_bad_ones_name_the_file_frame_and_field() {
        let path = Path::new("out/avatar.json");
        let good = text(&format!(
            r#"{{"index": 0, "landmarks": {}, "lids": [0.1, 0.12]}}, {{"index": 1, "landmarks": null, "lids": null}}"#,
            points(68)
        ));
        let a = AvatarTrack::parse(&good, path).unwrap();
        assert_eq!(a.frames.len(), 2);
        assert_eq!(a.frames[0].lids, Some([0.1, 0.12]));
        assert!(a.frames[1].landmarks.is_none());
        let cases = [
            (
                text(&format!(r#"{{"index": 0, "landmarks": {}, "lids": [0.1, 0.1]}}"#, points(60))),
                "frame 0: landmarks: expected 68 points, found 60",
            ),
            (
                text(&format!(r#"{{"index": 0, "landmarks": {}, "lids": null}}"#, points(68))),
                "frame 0: landmarks without lids",
            ),
            (
                text(&format!(r#"{{"index": 0, "landmarks": {}, "lids": [-1, 0.1]}}"#, points(68))),
                "frame 0: lids",
            ),
            (text(r#"{"index": 0, "lids": null}"#), "missing field `landmarks`"),
            (good.replace("\"fps\": 25.0", "\"fps\": 0"), "fps 0 is not a positive number"),
            ("[1, 2]".to_string(), "not an avatar file"),
        ];
        for (t, want) in cases {
            let e = AvatarTrack::parse(&t, path).unwrap_err().to_string();
            assert!(e.starts_with("out/avatar.json: ") && e.contains(want), "{e}");
        }
    }
}
