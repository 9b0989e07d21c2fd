//! The Kalman-PCA tracker on real clips in ../shared/data/video.

use std::path::PathBuf;

use track::tracker::{jitter, Track, TrackFrame, Tracker, TrackerConfig};
use track::video::VideoReader;

fn video(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/video")).join(name)
}

fn track(name: &str, config: TrackerConfig) -> (Track, Tracker) {
    let mut t = Tracker::with_default_models(config).unwrap();
    let mut r = VideoReader::open(video(name)).unwrap();
    let out = t.track_video(&mut r, |_, _| Ok(())).unwrap();
    (out, t)
}

#[test]
fn holds_the_face_on_carphone_and_is_steadier_than_per_frame() {
    let (k, tk) = track("carphone.mp4", TrackerConfig::default());
    assert_eq!(k.frames.len(), 120);
    assert_eq!(k.width, 176);
    assert_eq!(k.tracked_frames(), k.frames.len(), "{:?}", tk.stats);
    assert_eq!(tk.stats.losses, 0, "{:?}", tk.stats);
    assert_eq!(tk.stats.detections, 1, "detection only to start: {:?}", tk.stats);
    let (p, tp) = track("carphone.mp4", TrackerConfig::per_frame());
    let (jk, jp) = (jitter(&k.frames).unwrap(), jitter(&p.frames).unwrap());
    eprintln!("carphone: kalman {jk:?} {:?}\n          per-frame {jp:?} {:?}", tk.stats, tp.stats);
    assert!(jk.mean_pct < jp.mean_pct, "{jk:?} vs {jp:?}");
    // Tracking does not drift from what per-frame ERT finds: mean distance below 5% of the eye distance.
    let mut d = 0.0;
    let mut n = 0;
    for (a, b) in k.frames.iter().zip(&p.frames) {
        if let (Some(a), Some(b)) = (&a.landmarks, &b.landmarks) {
            let iod = (b[36][0] - b[45][0]).hypot(b[36][1] - b[45][1]);
            d += a.iter().zip(b).map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1])).sum::<f32>() / 68.0 / iod;
            n += 1;
        }
    }
    let d = 100.0 * d / n as f32;
    eprintln!("mean kalman - per-frame distance {d:.2}% IOD over {n} frames");
    assert!(n > 100 && d < 5.0, "{d}");
    // Output JSON round-trips.
    let json = serde_json::to_string(&k).unwrap();
    let back: Track = serde_json::from_str(&json).unwrap();
    assert_eq!(back, k);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    for key in ["fps", "width", "height", "method", "model", "frames"] {
        assert!(v.get(key).is_some(), "{key}");
    }
    let f0 = &v["frames"][0];
    for key in ["index", "time", "landmarks", "irises", "box", "confidence"] {
        assert!(f0.get(key).is_some(), "{key}");
    }
    assert_eq!(f0["landmarks"].as_array().unwrap().len(), 68);
    // Carphone's eyes are about 7 px wide, under the iris locator's 8-px minimum in most frames; where
    // irises are given, each lies inside its eye's landmark bounding box.
    for f in &k.frames {
        if let (Some(ir), Some(l)) = (&f.irises, &f.landmarks) {
            for (c, idx) in ir.iter().zip([42..48, 36..42]) {
                let xs: Vec<f32> = idx.clone().map(|i| l[i][0]).collect();
                let ys: Vec<f32> = idx.map(|i| l[i][1]).collect();
                let inside = |v: f32, s: &[f32]| {
                    v >= s.iter().copied().fold(f32::MAX, f32::min) - 1.0
                        && v <= s.iter().copied().fold(f32::MIN, f32::max) + 1.0
                };
                assert!(inside(c[0], &xs) && inside(c[1], &ys), "frame {}: iris {c:?}", f.index);
            }
        }
    }
}

#[test]
fn no_face_gives_null_frames() {
    let mut t = Tracker::with_default_models(TrackerConfig::default()).unwrap();
    let r = VideoReader::open(video("py-feat/no_face.mp4")).unwrap();
    let frames: Vec<TrackFrame> =
        r.take(30).map(|f| f.unwrap()).map(|f| t.process(&f.image, f.index, f.time_s)).collect();
    assert_eq!(frames.len(), 30);
    assert!(frames.iter().all(|f| f.landmarks.is_none() && f.face_box.is_none() && f.confidence == 0.0));
    assert_eq!(t.stats.detections, 30);
    assert!(jitter(&frames).is_none());
}

/// Per-frame mean distance between two tracks in % of the eye distance, over frames both have.
fn distance_pct(a: &[TrackFrame], b: &[TrackFrame]) -> (f32, usize) {
    let mut d = 0.0;
    let mut n = 0;
    for (a, b) in a.iter().zip(b) {
        if let (Some(a), Some(b)) = (&a.landmarks, &b.landmarks) {
            let iod = (b[36][0] - b[45][0]).hypot(b[36][1] - b[45][1]);
            d += a.iter().zip(b).map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1])).sum::<f32>() / 68.0 / iod;
            n += 1;
        }
    }
    (100.0 * d / n.max(1) as f32, n)
}

#[test]
#[ignore = "parameter sweep; run with --ignored --nocapture"]
fn sweep_noise_levels() {
    let clips = ["carphone.mp4", "liveportrait/d0.mp4", "liveportrait/d10.mp4"];
    for clip in clips {
        let frames: Vec<_> = VideoReader::open(video(clip)).unwrap().map(|f| f.unwrap()).collect();
        let run = |c: TrackerConfig| {
            let mut t = Tracker::with_default_models(c).unwrap();
            let out: Vec<TrackFrame> =
                frames.iter().map(|f| t.process(&f.image, f.index, f.time_s)).collect();
            (out, t.stats)
        };
        let (base, _) = run(TrackerConfig::per_frame());
        eprintln!("{clip}: per-frame jitter {:?}", jitter(&base));
        for rm in [1.0, 2.0, 4.0] {
            for qm in [0.5, 1.0, 2.0] {
                for gate in [12.0, 40.0] {
                    let d = TrackerConfig::default();
                    let c = TrackerConfig {
                        r_pos: d.r_pos * rm,
                        r_scale: d.r_scale * rm,
                        r_angle: d.r_angle * rm,
                        r_shape: d.r_shape * rm,
                        q_pos: d.q_pos * qm,
                        q_scale: d.q_scale * qm,
                        q_angle: d.q_angle * qm,
                        q_shape: d.q_shape * qm,
                        nis_gate: gate,
                        ..d
                    };
                    let (k, s) = run(c);
                    let j = jitter(&k).map_or(f64::NAN, |j| j.mean_pct);
                    let (dist, _) = distance_pct(&k, &base);
                    eprintln!(
                        "  r×{rm} q×{qm} gate {gate}: jitter {j:.3}  dist {dist:.2}%  tracked {}/{}  losses {} reinits {}",
                        k.iter().filter(|f| f.landmarks.is_some()).count(),
                        k.len(),
                        s.losses,
                        s.reinits
                    );
                }
            }
        }
    }
}
