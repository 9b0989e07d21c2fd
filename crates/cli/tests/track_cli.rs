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
