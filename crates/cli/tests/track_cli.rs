//! `mpeg4face track --jitter-report --peer-track` (jitter against another pipeline's track
//! of the same frames, e.g. dlib's own per-frame loop from `bench/dlib_video_pipeline.py`).

mod common;
use common::{data, mpeg4face, stderr};

/// With our own per-frame track as the peer, the peer's jitter is our per-frame jitter to the digit
/// and our per-frame landmarks are 0% from it; the smoothed track's ratio is the report's own
/// smoothed / per-frame ratio. A peer track of other frames is refused, naming the file.
#[test]
fn a_peer_track_is_scored_beside_ours() {
    if !common::have_dlib_model() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let video = data().join("video/carphone.mp4");
    let (v, peer) = (video.to_str().unwrap(), dir.path().join("peer.json"));
    let o = mpeg4face(&["track", v, "--no-kalman", "--no-irises", "-o", peer.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = mpeg4face(&[
        "track",
        v,
        "--no-irises",
        "--jitter-report",
        "--json",
        "--peer-track",
        peer.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &r["peer"];
    let pj = p["jitter"]["mean_pct"].as_f64().unwrap();
    let ours = r["per_frame"]["jitter"]["mean_pct"].as_f64().unwrap();
    assert!((pj - ours).abs() < 1e-9, "peer {pj} vs our per-frame {ours}");
    assert!((p["per_frame_over_peer"].as_f64().unwrap() - 1.0).abs() < 1e-9, "{p}");
    assert!(p["per_frame_distance_pct"].as_f64().unwrap() < 1e-9, "{p}");
    let (k, kr) = (p["kalman_over_peer"].as_f64().unwrap(), r["jitter_ratio"].as_f64().unwrap());
    assert!((k - kr).abs() < 1e-9 && k < 0.6, "{k} vs {kr}");
    assert_eq!(p["tracked"], 120);

    // A track of other frames (the first 60 only) is refused.
    let mut t: serde_json::Value = serde_json::from_slice(&std::fs::read(&peer).unwrap()).unwrap();
    t["frames"].as_array_mut().unwrap().truncate(60);
    let short = dir.path().join("short.json");
    std::fs::write(&short, serde_json::to_vec(&t).unwrap()).unwrap();
    let o =
        mpeg4face(&["track", v, "--no-irises", "--jitter-report", "--peer-track", short.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("short.json") && e.contains("60 frames"), "{e}");
    // --peer-track only means something with --jitter-report.
    let o = mpeg4face(&[
        "track",
        v,
        "-o",
        dir.path().join("x.json").to_str().unwrap(),
        "--peer-track",
        short.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(!dir.path().join("x.json").exists());
}

/// `track --csv openface` on a real clip: one row per frame in OpenFace 2's columns, the landmarks
/// those of track.json, and the file reads as OpenFace output is read in Python (the csv module with
/// OpenFace's ", " separators, the way py-feat's `read_openface` strips the column names).
#[test]
fn an_openface_csv_matches_the_track_and_reads_as_openface_output() {
    if !common::have_dlib_model() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let video = data().join("video/carphone.mp4");
    let out = dir.path().join("t.json");
    let o = mpeg4face(&["track", video.to_str().unwrap(), "-o", out.to_str().unwrap(), "--csv", "openface"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let track: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let frames = track["frames"].as_array().unwrap();
    let csv = std::fs::read_to_string(dir.path().join("t.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(", ").collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(", ").map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), frames.len());
    for (row, f) in rows.iter().zip(frames) {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[col("frame")] as usize, f["index"].as_u64().unwrap() as usize + 1);
        let tracked = !f["landmarks"].is_null();
        assert_eq!(row[col("success")] == 1.0, tracked);
        if tracked {
            let lm = f["landmarks"].as_array().unwrap();
            for k in [0, 30, 67] {
                let x = lm[k][0].as_f64().unwrap();
                assert!((row[col(&format!("x_{k}"))] - x).abs() <= 0.051, "frame {}: x_{k}", f["index"]);
            }
            // a face 176 px wide seen by the nominal camera lies in front of it, at a head's distance
            let tz = row[col("pose_Tz")];
            assert!((100.0..2000.0).contains(&tz), "pose_Tz {tz}");
            let g = [row[col("gaze_0_x")], row[col("gaze_0_y")], row[col("gaze_0_z")]];
            let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
            assert!((norm - 1.0).abs() < 1e-3 && g[2] < 0.0, "gaze_0 {g:?}");
        }
    }
    let check = r#"
import csv, sys
with open(sys.argv[1], newline="") as f:
    rows = list(csv.DictReader(f, skipinitialspace=True))
cols = [c.strip() for c in rows[0].keys()]
need = ["frame", "face_id", "timestamp", "confidence", "success", "pose_Tx", "pose_Rz", "gaze_angle_x", "x_0", "y_67"]
missing = [c for c in need if c not in cols]
assert not missing, missing
assert all(float(r["success"]) in (0.0, 1.0) for r in rows)
print(len(rows))
"#;
    match std::process::Command::new("python3").arg("-c").arg(check).arg(dir.path().join("t.csv")).output() {
        Ok(p) => {
            assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
            assert_eq!(String::from_utf8_lossy(&p.stdout).trim(), frames.len().to_string());
        }
        Err(e) => eprintln!("python3 not run ({e}): the Python reading is not checked"),
    }
}

/// The track files `track` writes (ERT and mesh landmarkers) are valid against the published
/// schema `docs/track.schema.json`, checked by Ajv (npm, installed by scripts/install-deps.sh); a
/// frame with 67 landmarks is not.
#[test]
fn track_files_follow_their_json_schema() {
    if !common::have_dlib_model() {
        return;
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let node_modules = root.join(".tools/node/node_modules");
    if !node_modules.join("ajv").exists() {
        assert!(
            std::env::var_os("MPEG4FACE_REQUIRE_VIEWERS").is_none(),
            "ajv is missing: run scripts/install-deps.sh"
        );
        eprintln!("skipped: ajv is not installed (scripts/install-deps.sh installs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let video = data().join("video/carphone.mp4");
    let mut files = Vec::new();
    for landmarker in ["ert", "mesh"] {
        let out = dir.path().join(format!("{landmarker}.json"));
        let o = mpeg4face(&[
            "track",
            video.to_str().unwrap(),
            "--landmarker",
            landmarker,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{landmarker}: {}", stderr(&o));
        files.push(out);
    }
    // the same file with one landmark dropped from the first frame with a face
    let mut broken: serde_json::Value = serde_json::from_slice(&std::fs::read(&files[0]).unwrap()).unwrap();
    let frame =
        broken["frames"].as_array_mut().unwrap().iter_mut().find(|f| !f["landmarks"].is_null()).unwrap();
    frame["landmarks"].as_array_mut().unwrap().pop();
    let broken_path = dir.path().join("broken.json");
    std::fs::write(&broken_path, serde_json::to_vec(&broken).unwrap()).unwrap();
    let script = r#"
const fs = require("fs");
const Ajv = require("ajv/dist/2020");
const validate = new Ajv({ allErrors: true }).compile(JSON.parse(fs.readFileSync(process.argv[1])));
const verdicts = process.argv.slice(2).map((f) => {
  const ok = validate(JSON.parse(fs.readFileSync(f)));
  if (!ok) console.error(f, JSON.stringify(validate.errors.slice(0, 3)));
  return ok ? "valid" : "invalid";
});
console.log(verdicts.join(" "));
"#;
    let schema = root.join("docs/track.schema.json");
    let o = std::process::Command::new("node")
        .arg("-e")
        .arg(script)
        .arg(&schema)
        .args(&files)
        .arg(&broken_path)
        .env("NODE_PATH", &node_modules)
        .output()
        .expect("running node");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "valid valid invalid", "{}", stderr(&o));
}

/// `track --landmarker mesh -o t.json` on LivePortrait's d0 (a face in all 78 frames): every frame
/// carries the 478-point mesh, 68 points and a box; the eyes are open in all but the blink (frames
/// 64-68, looked at), so irises are given in at least 70 frames and never at the shut eyes of 65 and
/// 66; the file reads back through the track reader.
#[test]
fn the_mesh_landmarker_writes_mesh_points_and_irises() {
    if !common::have_dlib_model() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let video = data().join("video/liveportrait/d0.mp4");
    let out = dir.path().join("t.json");
    let o =
        mpeg4face(&["track", video.to_str().unwrap(), "--landmarker", "mesh", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert!(v["method"].as_str().unwrap().starts_with("mesh+"), "{}", v["method"]);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 78);
    for f in frames {
        let mesh = f["mesh"].as_array().unwrap_or_else(|| panic!("frame {}: no mesh", f["index"]));
        assert_eq!(mesh.len(), 478, "frame {}", f["index"]);
        assert!(mesh.iter().all(|p| p.as_array().unwrap().len() == 3));
        assert_eq!(f["landmarks"].as_array().unwrap().len(), 68, "frame {}", f["index"]);
        assert!(f["box"].is_object(), "frame {}", f["index"]);
    }
    let with_irises = frames.iter().filter(|f| f["irises"].is_array()).count();
    assert!(with_irises >= 70, "irises in {with_irises} of 78 frames");
    for k in [65, 66] {
        assert!(frames[k]["irises"].is_null(), "frame {k}: irises at a shut eye");
    }
    let t = track::read_track(&out).unwrap();
    assert_eq!(t.tracked_frames(), 78);
    assert!(t.frames.iter().all(|f| f.mesh.as_ref().is_some_and(|m| m.len() == 478)));
}

/// A folder of frames with a broken image among them: `track` reads every frame, the broken one
/// keeps its place as a frame without a face, and the warning names its file.
#[test]
fn a_broken_image_in_a_folder_is_listed_and_skipped() {
    if !common::have_dlib_model() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let o = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(data().join("video/carphone.mp4"))
        .args(["-frames:v", "4"])
        .arg(frames.join("f%d.png"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(frames.join("f3.png"), b"random bytes, not a picture").unwrap();
    let out = dir.path().join("t.json");
    let o = mpeg4face(&["track", frames.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("f3.png") && stderr(&o).contains("warning"), "{}", stderr(&o));
    let t = track::read_track(&out).unwrap();
    assert_eq!(t.frames.len(), 4);
    let faces: Vec<bool> = t.frames.iter().map(|f| f.landmarks.is_some()).collect();
    assert_eq!(faces, [true, true, false, true]);
}
