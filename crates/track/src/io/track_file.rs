//! The track file (paper §III output; §IV–§VI input): [`Track`], one [`TrackFrame`] per video
//! frame, and its one validating reader [`read_track`] and writer [`write_track`].
//!
//! Three forms read as a [`Track`]:
//! - the JSON [`write_track`] writes: `{fps, width, height, method, model, frames: [{index, time,
//!   landmarks, irises, iris_radii, iris_confidence, box, confidence, mesh}]}`, `landmarks` and
//!   `irises` `null` in a frame without a face (`iris_radii`, `iris_confidence` and `mesh` absent
//!   there; `mesh`, 478 `[x, y, z]` points, only from the mesh landmarker);
//! - the same JSON made by hand or by another tool, with only `frames` required:
//!   `{ "fps": 25, "frames": [ { "landmarks": [[x, y], … 68], "irises": { "left": [x, y], "right": [x, y] } }, null ] }`
//!   (`null` = no face in that frame; `irises` `[left, right]` or named; `fps` 25 when absent, `index`
//!   the frame's position, `time` index / fps, `confidence` 1 with a face);
//! - the landmark-sequence CSV [`super::points::format_sequence_csv`] writes (`index,time_s,x0,y0,…`), 68
//!   points per row, or 70 with the subject's left and right iris last; the frame rate from the
//!   first two rows' times.
//!
//! Points are 0-based pixels, origin at the top-left pixel's centre, subject's left iris first.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::points::{parse_sequence_csv, write_atomic, SequenceRow};
use crate::error::{Error, TrackFileError};
use crate::landmarks::{FaceBox, Point2};

/// One frame of a [`Track`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackFrame {
    /// The frame's number in the video (0-based).
    pub index: usize,
    /// Presentation time in seconds.
    pub time: f64,
    /// The 68 iBUG landmarks (0-based pixels), `null` when no face is tracked in this frame.
    pub landmarks: Option<Vec<Point2>>,
    /// Two iris centres `[left, right]` (subject's left first, [`crate::iris`]); `null` without a face,
    /// or when either eye is closed or shows no iris.
    pub irises: Option<[Point2; 2]>,
    /// The two irises' radii and confidences, beside `irises` (JSON keys `iris_radii` and
    /// `iris_confidence`; both absent when `irises` is `null`). The field is named after its first member.
    #[serde(flatten)]
    pub iris_radii: Option<IrisDetail>,
    /// The dlib-convention box the ERT ran in.
    #[serde(rename = "box")]
    pub face_box: Option<FaceBox>,
    /// 1 for a typical face shape and a well-predicted measurement, falling to 0 at the loss gates.
    pub confidence: f32,
    /// The face mesh of the mesh landmarker ([`crate::mesh`]) in this frame, [`MESH_TRACK_POINTS`]
    /// `[x, y, z]` points: the 468 mesh points (pixels; z is depth relative to the face centre in
    /// pixels of the frame width, smaller nearer the camera), then the subject's right iris and left
    /// iris, 5 points each (centre, then four on the iris edge). Absent (no JSON key) with the other
    /// landmarkers and in frames without a face.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<Vec<[f32; 3]>>,
}

impl TrackFrame {
    /// Frame `index` at `time` seconds with no face found (yet).
    pub fn empty(index: usize, time: f64) -> Self {
        TrackFrame {
            index,
            time,
            landmarks: None,
            irises: None,
            iris_radii: None,
            face_box: None,
            confidence: 0.0,
            mesh: None,
        }
    }
}

/// Points of a frame's `mesh`: 468 mesh points and 2 x 5 iris points.
pub const MESH_TRACK_POINTS: usize = 478;

/// Per-iris details of a [`TrackFrame`], `[left, right]` like its `irises`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IrisDetail {
    /// Radii in pixels.
    #[serde(rename = "iris_radii")]
    pub radii: [f32; 2],
    /// 0–1, how clearly each iris was seen ([`crate::iris::Iris::confidence`]): a consumer that needs
    /// one robust iris position (e.g. the neutral pupil) can take a confidence-weighted median over
    /// several frames. 0 when the file has no `iris_confidence`.
    #[serde(rename = "iris_confidence", default)]
    pub confidence: [f32; 2],
}

/// A whole tracked video.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Frames per second of the video.
    pub fps: f64,
    /// Frame width in pixels (0 when the file does not say).
    pub width: u32,
    /// Frame height in pixels (0 when the file does not say).
    pub height: u32,
    /// e.g. `"ert+kalman-pca"` (forward filter), `"ert+kalman-pca+rts"` (smoothed) or `"ert-per-frame"`.
    pub method: String,
    /// The landmark and shape models used.
    pub model: String,
    /// One entry per video frame, in order.
    pub frames: Vec<TrackFrame>,
}

impl Track {
    /// Frames with a face.
    pub fn tracked_frames(&self) -> usize {
        self.frames.iter().filter(|f| f.landmarks.is_some()).count()
    }

    /// Per-frame rows for [`super::points::format_sequence_csv`].
    pub fn csv_rows(&self) -> Vec<SequenceRow> {
        self.frames
            .iter()
            .map(|f| SequenceRow { index: f.index, time_s: f.time, points: f.landmarks.clone() })
            .collect()
    }

    /// The track as JSON, the form [`read_track`] reads back unchanged: `"format":
    /// "mpeg4face-track"` and `"version":` [`TRACK_FORMAT_VERSION`] first, then the fields of
    /// [`Track`] (described by the JSON Schema `docs/track.schema.json`).
    pub fn to_json(&self) -> String {
        #[derive(Serialize)]
        struct Versioned<'a> {
            format: &'static str,
            version: u32,
            #[serde(flatten)]
            track: &'a Track,
        }
        let v = Versioned { format: TRACK_FORMAT, version: TRACK_FORMAT_VERSION, track: self };
        // A struct of numbers, strings and options always serialises.
        serde_json::to_string(&v).unwrap_or_default()
    }
}

/// The `"format"` a track JSON file names itself by.
pub const TRACK_FORMAT: &str = "mpeg4face-track";

/// The version of the track JSON layout [`Track::to_json`] writes and [`read_track`] reads (files
/// without `"version"`, such as hand-made ones, are read as this version). A reader refuses a newer
/// version rather than misreading it.
pub const TRACK_FORMAT_VERSION: u32 = 1;

/// The frame rate a track file without `fps` is read at.
pub const DEFAULT_FPS: f64 = 25.0;

/// Reads and checks a track file: the JSON that [`write_track`] (and `mpeg4face track`) writes, the
/// hand-made JSON form, or the landmark-sequence CSV (see the module doc). Every frame with a face has
/// 68 finite landmarks and, if it has irises, two finite iris centres; anything else is an error that
/// names the file, the frame and the field and says what was expected.
pub fn read_track(path: &Path) -> Result<Track, Error> {
    let bytes =
        std::fs::read(path).map_err(|source| TrackFileError::Io { path: path.to_path_buf(), source })?;
    parse_track(&bytes, path).map_err(Error::from)
}

/// [`read_track`] on bytes already read; `path` names them in errors and chooses CSV by its
/// extension (`.csv`; a text starting with the CSV header reads as CSV as well).
pub fn parse_track(bytes: &[u8], path: &Path) -> Result<Track, TrackFileError> {
    let format = |reason: String| TrackFileError::Format { path: path.to_path_buf(), reason };
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(format(format!("empty file; expected {EXPECTED}")));
    }
    let text = std::str::from_utf8(bytes)
        .ok()
        .filter(|t| !t.contains('\0'))
        .ok_or_else(|| format(format!("a binary file, not a track; expected {EXPECTED}")))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let is_csv = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        || text.trim_start().starts_with("index,");
    if is_csv {
        from_csv(text, path)
    } else {
        from_json(text, path)
    }
}

/// Writes `track` as JSON (the form [`read_track`] reads back unchanged), atomically.
pub fn write_track(path: &Path, track: &Track) -> Result<(), Error> {
    write_atomic(path, track.to_json().as_bytes()).map_err(Error::from)
}

const EXPECTED: &str = "the track JSON that `mpeg4face track` writes or a landmark-sequence CSV";

fn from_csv(text: &str, path: &Path) -> Result<Track, TrackFileError> {
    let rows = parse_sequence_csv(text).map_err(|e| TrackFileError::Format {
        path: path.to_path_buf(),
        reason: format!("not a landmark-sequence CSV: {e}").replace("<text>: ", ""),
    })?;
    let fps = if rows.len() >= 2 && rows[1].time_s > rows[0].time_s {
        1.0 / (rows[1].time_s - rows[0].time_s)
    } else {
        DEFAULT_FPS
    };
    let frame_err =
        |frame: usize, reason: String| TrackFileError::Frame { path: path.to_path_buf(), frame, reason };
    let mut frames = Vec::with_capacity(rows.len());
    for (i, r) in rows.into_iter().enumerate() {
        let (landmarks, irises) = match r.points {
            None => (None, None),
            Some(p) => {
                let irises = match p.len() {
                    68 => None,
                    70 => Some([p[68], p[69]]),
                    n => {
                        return Err(frame_err(
                            i,
                            format!("{n} points, expected 68 landmarks (or 70: the two irises last)"),
                        ))
                    }
                };
                if let Some(k) = p.iter().position(|q| !(q[0].is_finite() && q[1].is_finite())) {
                    return Err(frame_err(i, format!("point {k} is not a finite pixel position")));
                }
                (Some(p[..68].to_vec()), irises)
            }
        };
        let confidence = if landmarks.is_some() { 1.0 } else { 0.0 };
        frames.push(TrackFrame {
            index: r.index,
            time: r.time_s,
            landmarks,
            irises,
            iris_radii: None,
            face_box: None,
            confidence,
            mesh: None,
        });
    }
    Ok(Track { fps, width: 0, height: 0, method: String::new(), model: String::new(), frames })
}

fn from_json(text: &str, path: &Path) -> Result<Track, TrackFileError> {
    let format = |reason: String| TrackFileError::Format { path: path.to_path_buf(), reason };
    let v: Value = serde_json::from_str(text).map_err(|e| {
        if e.is_eof() {
            format(format!("the JSON ends early ({e}): a truncated file? expected {EXPECTED}"))
        } else {
            format(format!("not JSON ({e}); expected {EXPECTED}"))
        }
    })?;
    let Value::Object(top) = v else {
        return Err(format(format!("a JSON {}, not an object; expected {EXPECTED}", kind(&v))));
    };
    match top.get("format") {
        None | Some(Value::Null) => {}
        Some(Value::String(f)) if f == TRACK_FORMAT => {}
        Some(f) => return Err(format(format!("\"format\" is {f}, expected \"{TRACK_FORMAT}\""))),
    }
    match top.get("version") {
        None | Some(Value::Null) => {}
        Some(v) => match v.as_u64() {
            Some(n) if (1..=TRACK_FORMAT_VERSION as u64).contains(&n) => {}
            Some(n) if n > TRACK_FORMAT_VERSION as u64 => {
                return Err(format(format!(
                    "track format version {n} is newer than this program reads (up to \
                     {TRACK_FORMAT_VERSION}): update mpeg4face"
                )))
            }
            _ => {
                return Err(format(format!(
                    "\"version\" is {v}, expected a track format version (1 to {TRACK_FORMAT_VERSION})"
                )))
            }
        },
    }
    let frames = match top.get("frames") {
        Some(Value::Array(f)) => f,
        Some(other) => {
            return Err(format(format!("\"frames\" is a JSON {}, expected an array", kind(other))))
        }
        None => return Err(format(format!("no \"frames\" array; expected {EXPECTED}"))),
    };
    let fps = match top.get("fps") {
        None | Some(Value::Null) => DEFAULT_FPS,
        Some(f) => f.as_f64().filter(|f| f.is_finite() && *f > 0.0).ok_or_else(|| {
            format(format!("\"fps\" is {f}, expected a positive number of frames per second"))
        })?,
    };
    let size = |key: &str| match top.get(key) {
        None | Some(Value::Null) => Ok(0),
        Some(s) => s
            .as_u64()
            .and_then(|s| u32::try_from(s).ok())
            .ok_or_else(|| format(format!("\"{key}\" is {s}, expected a size in pixels"))),
    };
    let (width, height) = (size("width")?, size("height")?);
    let text_field = |key: &str| match top.get(key) {
        None | Some(Value::Null) => Ok(String::new()),
        Some(Value::String(s)) => Ok(s.clone()),
        Some(s) => Err(format(format!("\"{key}\" is {s}, expected a string"))),
    };
    let (method, model) = (text_field("method")?, text_field("model")?);
    let frames = frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            frame_from_json(f, i, fps).map_err(|reason| TrackFileError::Frame {
                path: path.to_path_buf(),
                frame: i,
                reason,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Track { fps, width, height, method, model, frames })
}

/// One frame of either JSON form, checked field by field and then read by serde from its canonical
/// form (so a file [`write_track`] wrote reads back bit for bit).
fn frame_from_json(f: &Value, i: usize, fps: f64) -> Result<TrackFrame, String> {
    let empty = serde_json::Map::new();
    let obj = match f {
        Value::Null => &empty,
        Value::Object(o) => o,
        other => return Err(format!("a JSON {}, expected an object or null", kind(other))),
    };
    let index = match obj.get("index") {
        None | Some(Value::Null) => i,
        Some(x) => x
            .as_u64()
            .and_then(|x| usize::try_from(x).ok())
            .ok_or_else(|| format!("\"index\" is {x}, expected a frame number"))?,
    };
    let time = match obj.get("time") {
        None | Some(Value::Null) => index as f64 / fps,
        Some(x) => x
            .as_f64()
            .filter(|t| t.is_finite())
            .ok_or_else(|| format!("\"time\" is {x}, expected seconds"))?,
    };
    let landmarks = match obj.get("landmarks") {
        None | Some(Value::Null) => Value::Null,
        Some(Value::Array(pts)) => {
            if pts.len() != 68 {
                return Err(format!("\"landmarks\" has {} points, expected 68 [x, y] points", pts.len()));
            }
            for (k, p) in pts.iter().enumerate() {
                check_point(p).map_err(|e| format!("landmark {k} is {p}, expected {e}"))?;
            }
            Value::Array(pts.clone())
        }
        Some(x) => {
            return Err(format!("\"landmarks\" is {x}, expected an array of 68 [x, y] points or null"))
        }
    };
    let irises = match obj.get("irises") {
        None | Some(Value::Null) => Value::Null,
        Some(x) => {
            let (l, r) = match x {
                Value::Array(p) if p.len() == 2 => (&p[0], &p[1]),
                Value::Object(o) => match (o.get("left"), o.get("right")) {
                    (Some(l), Some(r)) => (l, r),
                    _ => {
                        return Err(format!(
                            "\"irises\" is {x}, expected {{\"left\": [x, y], \"right\": [x, y]}}"
                        ))
                    }
                },
                _ => {
                    return Err(format!("\"irises\" is {x}, expected [[x, y], [x, y]] (left, right) or null"))
                }
            };
            for (side, p) in [("left", l), ("right", r)] {
                check_point(p).map_err(|e| format!("the {side} iris is {p}, expected {e}"))?;
            }
            Value::Array(vec![l.clone(), r.clone()])
        }
    };
    if landmarks.is_null() && !irises.is_null() {
        return Err("irises without landmarks; expected \"irises\": null in a frame without a face".into());
    }
    let mesh = match obj.get("mesh") {
        None | Some(Value::Null) => Value::Null,
        Some(Value::Array(pts)) => {
            if pts.len() != MESH_TRACK_POINTS {
                return Err(format!(
                    "\"mesh\" has {} points, expected {MESH_TRACK_POINTS} [x, y, z] points",
                    pts.len()
                ));
            }
            for (k, p) in pts.iter().enumerate() {
                check_point3(p).map_err(|e| format!("mesh point {k} is {p}, expected {e}"))?;
            }
            Value::Array(pts.clone())
        }
        Some(x) => {
            return Err(format!(
                "\"mesh\" is {x}, expected an array of {MESH_TRACK_POINTS} [x, y, z] points or null"
            ))
        }
    };
    if landmarks.is_null() && !mesh.is_null() {
        return Err("a mesh without landmarks; expected no \"mesh\" in a frame without a face".into());
    }
    let confidence = match obj.get("confidence") {
        None | Some(Value::Null) => Value::from(if landmarks.is_null() { 0.0 } else { 1.0 }),
        Some(c) if c.as_f64().is_some_and(f64::is_finite) => c.clone(),
        Some(c) => return Err(format!("\"confidence\" is {c}, expected a number from 0 to 1")),
    };
    let mut canon = serde_json::Map::new();
    canon.insert("index".into(), Value::from(index));
    canon.insert("time".into(), Value::from(time));
    canon.insert("landmarks".into(), landmarks);
    canon.insert("irises".into(), irises);
    for key in ["iris_radii", "iris_confidence", "box"] {
        if let Some(x) = obj.get(key) {
            canon.insert(key.into(), x.clone());
        }
    }
    canon.insert("confidence".into(), confidence);
    if !mesh.is_null() {
        canon.insert("mesh".into(), mesh);
    }
    serde_json::from_value(Value::Object(canon)).map_err(|e| format!("{e}"))
}

/// Checks one `[x, y]` point; the error says what was expected.
fn check_point(p: &Value) -> Result<(), &'static str> {
    let ok = p.as_array().is_some_and(|c| {
        c.len() == 2 && c.iter().all(|x| x.as_f64().is_some_and(|x| (x as f32).is_finite()))
    });
    if ok {
        Ok(())
    } else {
        Err("[x, y] finite pixel coordinates (NaN is written as null)")
    }
}

/// Checks one `[x, y, z]` point of a mesh.
fn check_point3(p: &Value) -> Result<(), &'static str> {
    let ok = p.as_array().is_some_and(|c| {
        c.len() == 3 && c.iter().all(|x| x.as_f64().is_some_and(|x| (x as f32).is_finite()))
    });
    if ok {
        Ok(())
    } else {
        Err("[x, y, z] finite coordinates (NaN is written as null)")
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

/// A tracked frame for tests: landmark 45 at x = 10, the rest at the origin, all shifted by `dx`.
#[cfg(test)]
pub(crate) fn test_frame(index: usize, dx: f32) -> TrackFrame {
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
        mesh: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::test_frame as frame;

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

    fn tracked(n: usize) -> Track {
        let mut frames: Vec<TrackFrame> = (0..n).map(|i| frame(i, 0.25 * i as f32)).collect();
        frames[0].irises = Some([[1.5, 2.0], [3.0, 4.25]]);
        frames[0].iris_radii = Some(IrisDetail { radii: [2.0, 2.5], confidence: [0.75, 0.5] });
        frames[0].face_box = Some(FaceBox { left: 1.0, top: 2.0, width: 30.0, height: 31.0 });
        frames[1].landmarks = None;
        frames[1].confidence = 0.0;
        Track { fps: 30.0, width: 64, height: 48, method: "ert+kalman-pca".into(), model: "m".into(), frames }
    }

    fn err(bytes: &[u8], name: &str) -> String {
        parse_track(bytes, Path::new(name)).unwrap_err().to_string()
    }

    #[test]
    fn a_written_track_reads_back_unchanged() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.json");
        let t = tracked(3);
        write_track(&path, &t).unwrap();
        assert_eq!(read_track(&path).unwrap(), t);
    }

    /// The file names its format and version first; a newer version or another format is refused
    /// with the reason, and a file without either (made by hand) reads as the current version.
    #[test]
    fn the_track_file_carries_its_format_and_version() {
        let json = tracked(2).to_json();
        assert!(json.starts_with(r#"{"format":"mpeg4face-track","version":1,"fps":30.0"#), "{json}");
        let newer = json.replace(r#""version":1"#, r#""version":2"#);
        let e = err(newer.as_bytes(), "t.json");
        assert!(e.contains("t.json") && e.contains("version 2 is newer"), "{e}");
        let other = json.replace("mpeg4face-track", "something-else");
        assert!(err(other.as_bytes(), "t.json").contains(r#"expected "mpeg4face-track""#));
        let zero = json.replace(r#""version":1"#, r#""version":0"#);
        assert!(err(zero.as_bytes(), "t.json").contains("expected a track format version"));
        let bare = json.replace(r#""format":"mpeg4face-track","version":1,"#, "");
        assert_eq!(parse_track(bare.as_bytes(), Path::new("t.json")).unwrap(), tracked(2));
    }

    /// A track with a mesh in one frame reads back unchanged; frames without one have no `mesh` key;
    /// a mesh of the wrong size, with a non-finite point or in a frame without a face is an error that
    /// names the frame.
    #[test]
    fn tracks_with_and_without_a_mesh_read_back() {
        let mut t = tracked(3);
        let mesh: Vec<[f32; 3]> = (0..MESH_TRACK_POINTS).map(|i| [i as f32, 0.5 * i as f32, -0.25]).collect();
        t.frames[2].mesh = Some(mesh);
        let json = t.to_json();
        assert_eq!(json.matches("\"mesh\"").count(), 1, "only the frame with a mesh has the key");
        assert_eq!(parse_track(json.as_bytes(), Path::new("m.json")).unwrap(), t);
        let without = tracked(3).to_json();
        assert!(!without.contains("\"mesh\""));
        assert_eq!(parse_track(without.as_bytes(), Path::new("w.json")).unwrap(), tracked(3));
        let short = json.replacen("\"mesh\":[[0.0,0.0,-0.25],", "\"mesh\":[", 1);
        let e = err(short.as_bytes(), "s.json");
        assert!(e.starts_with("s.json: frame 2: \"mesh\" has 477 points, expected 478"), "{e}");
        let flat = json.replacen("\"mesh\":[[0.0,0.0,-0.25]", "\"mesh\":[[0.0,0.0]", 1);
        let e = err(flat.as_bytes(), "f.json");
        assert!(e.starts_with("f.json: frame 2: mesh point 0 is [0.0,0.0], expected [x, y, z]"), "{e}");
        let mut faceless = t.clone();
        faceless.frames[2].landmarks = None;
        let e = err(faceless.to_json().as_bytes(), "n.json");
        assert!(e.starts_with("n.json: frame 2: a mesh without landmarks"), "{e}");
    }

    #[test]
    fn the_hand_made_form_and_the_csv_read_as_tracks() {
        let pts: Vec<[f64; 2]> = (0..68).map(|i| [i as f64, 2.0 * i as f64]).collect();
        let json = serde_json::json!({ "frames": [
            { "landmarks": pts, "irises": { "left": [1.0, 2.0], "right": [3.0, 4.0] } }, null ] });
        let t = parse_track(json.to_string().as_bytes(), Path::new("h.json")).unwrap();
        assert_eq!(t.fps, DEFAULT_FPS);
        assert_eq!(t.frames.len(), 2);
        assert_eq!(t.frames[0].irises, Some([[1.0, 2.0], [3.0, 4.0]]));
        assert_eq!(t.frames[0].confidence, 1.0);
        assert_eq!((t.frames[1].index, t.frames[1].landmarks.as_ref()), (1, None));
        assert!((t.frames[1].time - 1.0 / DEFAULT_FPS).abs() < 1e-12);
        let rows = vec![
            SequenceRow { index: 0, time_s: 0.0, points: Some((0..70).map(|i| [i as f32, 1.0]).collect()) },
            SequenceRow { index: 1, time_s: 0.04, points: None },
        ];
        let csv = crate::io::points::format_sequence_csv(&rows, 70);
        let t = parse_track(csv.as_bytes(), Path::new("t.csv")).unwrap();
        assert!((t.fps - 25.0).abs() < 1e-9);
        assert_eq!(t.frames[0].landmarks.as_ref().map(Vec::len), Some(68));
        assert_eq!(t.frames[0].irises, Some([[68.0, 1.0], [69.0, 1.0]]));
        assert!(t.frames[1].landmarks.is_none());
    }

    #[test]
    fn bad_files_name_the_file_the_frame_and_what_was_expected() {
        let good = tracked(3).to_json();
        let e = err(b"", "e.json");
        assert!(e.starts_with("e.json: empty file"), "{e}");
        let e = err(&[0x89, b'P', b'N', b'G', 0, 0, 0xff], "b.json");
        assert!(e.starts_with("b.json: a binary file"), "{e}");
        let e = err(&good.as_bytes()[..good.len() / 2], "cut.json");
        assert!(e.starts_with("cut.json: the JSON ends early"), "{e}");
        let e = err(b"[1, 2]", "a.json");
        assert!(e.contains("a JSON array, not an object"), "{e}");
        let e = err(br#"{"fps": 25}"#, "n.json");
        assert!(e.contains("no \"frames\" array"), "{e}");
        let short = good.replacen("[[0.5,0.0],", "[", 1);
        let e = err(short.as_bytes(), "s.json");
        assert!(e.starts_with("s.json: frame 2: \"landmarks\" has 67 points, expected 68"), "{e}");
        let nan = good.replacen("[0.5,0.0]", "[null,0.0]", 1);
        let e = err(nan.as_bytes(), "nan.json");
        assert!(e.starts_with("nan.json: frame 2: landmark 0 is [null,0.0]") && e.contains("NaN"), "{e}");
        let iris = good.replacen("[[1.5,2.0],[3.0,4.25]]", "[[1.5,2.0]]", 1);
        let e = err(iris.as_bytes(), "i.json");
        assert!(e.starts_with("i.json: frame 0: \"irises\""), "{e}");
        let fps = good.replacen("\"fps\":30.0", "\"fps\":0", 1);
        assert!(err(fps.as_bytes(), "f.json").contains("\"fps\" is 0"));
        let csv = "index,time_s,x0,y0\n0,0,1,2\n";
        let e = err(csv.as_bytes(), "one.csv");
        assert!(e.starts_with("one.csv: frame 0: 1 points, expected 68"), "{e}");
        let e = err(b"index,time_s,x0,y0\n0,0,1\n", "cut.csv");
        assert!(e.starts_with("cut.csv: not a landmark-sequence CSV: line 2"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_track(&dir.path().join("missing.json")).unwrap_err().to_string();
        assert!(e.contains("missing.json"), "{e}");
    }
}
