//! The tracker with the mesh landmarker ([`track::tracker::Landmarker::Mesh`]) on whole shared clips:
//! a frame with a face carries the 478-point mesh, the 68 points and the irises; a frame without one
//! (the py-feat clip's cartoon title, looked at frame by frame) carries none; the track file keeps the
//! mesh through `write_track` / `read_track`.

use std::path::PathBuf;

use track::io::{read_track, write_track, MESH_TRACK_POINTS};
use track::mesh::ibug;
use track::tracker::{Landmarker, Track, TrackFrame, Tracker, TrackerConfig};
use track::video::VideoReader;

fn video(name: &str) -> PathBuf {
    std::env::var_os("MPEG4FACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")))
        .join("video")
        .join(name)
}

fn mesh_config() -> TrackerConfig {
    TrackerConfig { landmarker: Landmarker::Mesh, ..TrackerConfig::default() }
}

fn track(name: &str, config: TrackerConfig) -> (Track, Tracker) {
    let mut t = Tracker::with_default_models(config).unwrap();
    let mut r = VideoReader::open(video(name)).unwrap();
    let out = t.track_video(&mut r, |_, _| Ok::<(), std::convert::Infallible>(())).unwrap();
    (out, t)
}

fn inter_ocular(p: &[[f32; 2]]) -> f32 {
    (p[36][0] - p[45][0]).hypot(p[36][1] - p[45][1])
}

/// A frame with a face: 478 finite mesh points inside the frame (the iris points too), 68 filtered
/// landmarks within 10 % of the eye distance of the 68 points the mesh gives, and any irises inside the
/// eye openings of the mesh. Returns the filtered points' mean distance from the mesh's, over the
/// eye distance.
fn check_face_frame(f: &TrackFrame, (w, h): (u32, u32)) -> f32 {
    let mesh = f.mesh.as_ref().unwrap_or_else(|| panic!("frame {}: no mesh", f.index));
    assert_eq!(mesh.len(), MESH_TRACK_POINTS, "frame {}", f.index);
    for p in mesh {
        assert!(p.iter().all(|v| v.is_finite()), "frame {}: {p:?}", f.index);
        assert!(
            p[0] > -1.0 && p[0] < w as f32 && p[1] > -1.0 && p[1] < h as f32,
            "frame {}: mesh point {p:?} outside the {w}x{h} frame",
            f.index
        );
    }
    let lm = f.landmarks.as_ref().unwrap_or_else(|| panic!("frame {}: no landmarks", f.index));
    assert_eq!(lm.len(), 68);
    let raw = ibug::ibug68(mesh).points;
    let iod = inter_ocular(&raw);
    let mean = lm.iter().zip(&raw).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).sum::<f32>() / 68.0;
    assert!(mean < 0.10 * iod, "frame {}: filtered 68 points {mean} px from the mesh's (IOD {iod})", f.index);
    if let Some(irises) = &f.irises {
        // Track irises are [left, right]; the mesh's left eye runs 362..263, the right 33..133
        // (corners) with lids 159 / 145 and 386 / 374.
        for (c, (a, b, up, lo)) in irises.iter().zip([(362, 263, 386, 374), (33, 133, 159, 145)]) {
            let (x0, x1) = (mesh[a][0].min(mesh[b][0]), mesh[a][0].max(mesh[b][0]));
            let (y0, y1) = (mesh[up][1].min(mesh[lo][1]), mesh[up][1].max(mesh[lo][1]));
            let slack = 0.05 * iod;
            assert!(
                c[0] > x0 - slack && c[0] < x1 + slack && c[1] > y0 - slack && c[1] < y1 + slack,
                "frame {}: iris {c:?} outside its eye [{x0}, {x1}] x [{y0}, {y1}]",
                f.index
            );
        }
        assert!(f.iris_radii.is_some(), "frame {}", f.index);
    }
    mean / iod
}

/// The mean over a clip's face frames of [`check_face_frame`]'s distance, which must stay under 3 %
/// of the eye distance: the filter smooths the mesh's points, it does not leave them.
fn check_face_frames(frames: &[TrackFrame], dims: (u32, u32), name: &str) {
    let d: Vec<f32> = frames.iter().map(|f| check_face_frame(f, dims)).collect();
    let mean = 100.0 * d.iter().sum::<f32>() / d.len() as f32;
    let worst = 100.0 * d.iter().copied().fold(0.0, f32::max);
    eprintln!("{name}: filtered 68 points from the mesh's: mean {mean:.2}% IOD, largest {worst:.2}%");
    assert!(mean < 3.0, "{name}: {mean}% IOD");
}

fn check_no_face(f: &TrackFrame) {
    assert!(
        f.mesh.is_none() && f.landmarks.is_none() && f.irises.is_none() && f.face_box.is_none(),
        "frame {} has no face but carries one: {:?}",
        f.index,
        f.face_box
    );
}

/// py-feat's face_noface.mov: a face in frames 0-71, then a black frame and a cartoon title (72-168).
#[test]
fn the_mesh_is_given_where_the_face_is_and_nowhere_else() {
    let (t, tr) = track("py-feat/face_noface.mov", mesh_config());
    eprintln!("face_noface: {:?}", tr.stats);
    assert_eq!(t.frames.len(), 169);
    assert!(t.method.starts_with("mesh+kalman-pca"), "{}", t.method);
    let dims = (t.width, t.height);
    check_face_frames(&t.frames[..72], dims, "face_noface");
    for f in &t.frames[72..] {
        check_no_face(f);
    }
    let with_irises = t.frames[..72].iter().filter(|f| f.irises.is_some()).count();
    assert!(with_irises >= 65, "irises in {with_irises} of 72 face frames");
    // The detector runs once to start and on every frame without a face, never while tracking.
    assert_eq!(tr.stats.detections, 1 + 97, "{:?}", tr.stats);
    assert_eq!(tr.stats.landmark_errors, 0, "{:?}", tr.stats);

    // The track file keeps the mesh, and what it holds reads back equal.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.json");
    write_track(&path, &t).unwrap();
    let back = read_track(&path).unwrap();
    assert_eq!(back, t);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(v["frames"][10]["mesh"].as_array().unwrap().len(), MESH_TRACK_POINTS);
    assert_eq!(v["frames"][10]["mesh"][0].as_array().unwrap().len(), 3);
    assert!(v["frames"][100].get("mesh").is_none());
}

/// LivePortrait's d0 (a face throughout, with a blink): every frame tracked from one detection; the
/// mesh's 68 points lie near dlib's ERT on the same frames.
#[test]
fn a_whole_clip_is_tracked_from_one_detection() {
    for (name, frames, near_ert_pct) in [("liveportrait/d0.mp4", 78, 6.0)] {
        let (t, tr) = track(name, mesh_config());
        eprintln!("{name}: {:?}", tr.stats);
        assert_eq!(t.frames.len(), frames, "{name}");
        check_face_frames(&t.frames, (t.width, t.height), name);
        assert_eq!(tr.stats.detections, 1, "{name}: {:?}", tr.stats);
        assert_eq!(tr.stats.losses, 0, "{name}: {:?}", tr.stats);
        let (e, _) = track(name, TrackerConfig::default());
        let mut d = 0.0;
        for (a, b) in t.frames.iter().zip(&e.frames) {
            let (a, b) = (a.landmarks.as_ref().unwrap(), b.landmarks.as_ref().unwrap());
            d += a.iter().zip(b).map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1])).sum::<f32>()
                / 68.0
                / inter_ocular(b);
        }
        let d = 100.0 * d / frames as f32;
        eprintln!("{name}: mesh 68 points {d:.2}% IOD from ERT's");
        assert!(d < near_ert_pct, "{name}: {d}% IOD from ERT");
    }
}

/// The jitter figures docs/BENCHMARKS.md publishes for the mesh landmarker: clip, jitter of the 68
/// points per frame (no filter) and with the Kalman-PCA tracker, % IOD.
const PUBLISHED_MESH_JITTER: [(&str, f64, f64); 4] = [
    ("carphone.mp4", 2.76, 1.80),
    ("liveportrait/d0.mp4", 0.635, 0.175),
    ("liveportrait/d3.mp4", 0.795, 0.339),
    ("liveportrait/d9.mp4", 0.949, 0.560),
];

/// Jitter of the 68 points of the mesh landmarker, per frame and tracked, beside dlib's ERT tracked,
/// on shared clips; each mesh figure within 1.5x of the published one.
#[test]
#[ignore = "four clips, minutes; run with --release --ignored --nocapture"]
fn mesh_jitter_beside_ert() {
    use track::tracker::jitter;
    println!("| clip | mesh per frame % IOD | mesh + Kalman-PCA % IOD | ERT + Kalman-PCA % IOD |");
    println!("|---|---|---|---|");
    let mut failures = Vec::new();
    for (clip, raw_pub, kalman_pub) in PUBLISHED_MESH_JITTER {
        let per_frame = TrackerConfig { kalman: false, ..mesh_config() };
        let (raw, _) = track(clip, per_frame);
        let (kalman, _) = track(clip, mesh_config());
        let (ert, _) = track(clip, TrackerConfig::default());
        let j = |t: &Track| jitter(&t.frames).map_or(f64::NAN, |j| j.mean_pct);
        let (r, k, e) = (j(&raw), j(&kalman), j(&ert));
        println!("| {clip} | {r:.3} | {k:.3} | {e:.3} |");
        for (what, v, p) in [("per frame", r, raw_pub), ("Kalman-PCA", k, kalman_pub)] {
            let (lo, hi) = (p / 1.5, p * 1.5);
            let ok = (lo..=hi).contains(&v);
            let what = format!("mesh jitter {what} {clip}, % IOD");
            println!("FIGURE\t{what}\t{v:.3}\t{p}\t{lo:.3} to {hi:.3}\t{}", if ok { "ok" } else { "OUT" });
            if !ok {
                failures.push(format!("{what}: measured {v:.3}, published {p}, bounds {lo:.3} to {hi:.3}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
