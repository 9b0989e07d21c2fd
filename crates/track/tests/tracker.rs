//! The Kalman-PCA tracker on real clips in ../shared/data/video.

use std::path::PathBuf;

use track::tracker::{jitter, Track, TrackFrame, Tracker, TrackerConfig, TrackerStats};
use track::video::VideoReader;

fn video(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/video")).join(name)
}

fn track(name: &str, config: TrackerConfig) -> (Track, Tracker) {
    let mut t = Tracker::with_default_models(config).unwrap();
    let mut r = VideoReader::open(video(name)).unwrap();
    let out = t.track_video(&mut r, |_, _| Ok::<(), std::convert::Infallible>(())).unwrap();
    (out, t)
}

#[test]
fn holds_the_face_on_carphone_and_is_steadier_than_per_frame() {
    let (k, tk) = track("carphone.mp4", TrackerConfig::default());
    assert_eq!(k.frames.len(), 120);
    assert_eq!(k.width, 176);
    assert_eq!(k.tracked_frames(), k.frames.len(), "{:?}", tk.stats);
    assert_eq!(tk.stats.losses, 0, "{:?}", tk.stats);
    // Detection only to start, and for the check of a drifted face scale (TrackerConfig::scale_check).
    assert_eq!(tk.stats.detections, 1 + tk.stats.scale_checks, "{:?}", tk.stats);
    assert!(tk.stats.scale_checks <= 2, "{:?}", tk.stats);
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

/// The offline pass re-filters the recorded measurements: with the forward filter's own model (process
/// noise × 1, its adaptive gate, no offsets) it must end where the forward filter ended (the RTS
/// smoother's last frame is the filter's), and over the one segment its output is steadier.
#[test]
fn offline_pass_with_the_forward_model_ends_on_the_forward_filter() {
    let d = TrackerConfig::default();
    let config = TrackerConfig {
        irises: false,
        smooth_q: 1.0,
        smooth_q_shape: 1.0,
        smooth_adapt_nis: d.adapt_nis,
        smooth_offsets: false,
        ..TrackerConfig::offline()
    };
    let mut t = Tracker::with_default_models(config).unwrap();
    let frames: Vec<_> = VideoReader::open(video("carphone.mp4")).unwrap().map(|f| f.unwrap()).collect();
    let fwd: Vec<_> = frames.iter().map(|f| t.process(&f.image, f.index, f.time_s)).collect();
    assert_eq!(t.stats.losses + t.stats.reinits, 0, "{:?}", t.stats);
    let sm = t.smooth(&fwd);
    let (a, b) =
        (fwd.last().unwrap().landmarks.as_ref().unwrap(), sm.last().unwrap().landmarks.as_ref().unwrap());
    for (p, q) in a.iter().zip(b) {
        assert!((p[0] - q[0]).abs() < 1e-3 && (p[1] - q[1]).abs() < 1e-3, "{p:?} vs {q:?}");
    }
    let (jf, js) = (jitter(&fwd).unwrap().mean_pct, jitter(&sm).unwrap().mean_pct);
    assert!(js < 0.8 * jf, "smoothed {js} vs forward {jf}");
    // Without the history (a tracker that did not record) nothing changes.
    let plain = Tracker::with_default_models(TrackerConfig { irises: false, ..d }).unwrap();
    assert_eq!(plain.smooth(&fwd), fwd);
}

/// d12 (fast head shaking): without the scale gates the ERT, started from boxes that lag the motion,
/// returned ever larger faces and the track's box grew with them (frames 37–41: the eye distance
/// ran from 131 to 194 px while per-frame ERT's stayed at 119–125), and the adaptive update followed:
/// 7.8% IOD from per-frame ERT on average over the clip. With the jump gate and the detector check of
/// a drifted scale the runaway is cut (over the clip 2.97% forward, 2.75% smoothed:
/// `smoother_jitter_table`). Here on frames 30–69, where it ran away twice: measured 3.1% with the
/// gates, 9.4% without.
#[test]
fn scale_gates_stop_the_box_running_away_on_a_fast_head_shake() {
    let frames: Vec<_> = VideoReader::open(video("liveportrait/d12.mp4"))
        .unwrap()
        .skip(30)
        .take(40)
        .map(|f| f.unwrap())
        .collect();
    let (base, _) = track_frames(&frames, TrackerConfig { irises: false, ..TrackerConfig::per_frame() });
    let run = |scale_gate: f64, scale_check: f64| {
        let config = TrackerConfig { irises: false, scale_gate, scale_check, ..TrackerConfig::default() };
        let (k, s) = track_frames(&frames, config);
        let (d, n) = distance_pct(&k, &base);
        eprintln!("d12 30–69, scale gate {scale_gate} check {scale_check}: {d:.2}% IOD from per-frame ({n} frames); {s:?}");
        assert_eq!(n, frames.len());
        d
    };
    let d = TrackerConfig::default();
    let (gated, ungated) = (run(d.scale_gate, d.scale_check), run(0.0, 0.0));
    assert!(gated < 4.0 && ungated > 8.0, "gated {gated}% ungated {ungated}%");
}

#[test]
fn no_face_gives_null_frames() {
    let mut t = Tracker::with_default_models(TrackerConfig::default()).unwrap();
    let r = VideoReader::open(video("py-feat/no_face.mp4")).unwrap();
    let frames: Vec<TrackFrame> =
        r.take(30).map(|f| f.unwrap()).map(|f| t.process(&f.image, f.index, f.time_s)).collect();
    assert_eq!(frames.len(), 30);
    assert!(frames.iter().all(|f| f.landmarks.is_none() && f.face_box.is_none() && f.confidence == 0.0));
    // three full searches, then one in four frames (6, 10, …, 26): the cost of looking for a face
    // that is not there is bounded
    assert_eq!((t.stats.detections, t.stats.searches_skipped), (9, 21));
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

/// Every frame through a tracker with `config`: its output and statistics.
fn track_frames(frames: &[track::video::Frame], config: TrackerConfig) -> (Vec<TrackFrame>, TrackerStats) {
    let mut t = Tracker::with_default_models(config).unwrap();
    let out = frames.iter().map(|f| t.process(&f.image, f.index, f.time_s)).collect();
    (out, t.stats)
}

#[test]
#[ignore = "parameter sweep; run with --ignored --nocapture"]
fn sweep_noise_levels() {
    let clips = ["carphone.mp4", "liveportrait/d0.mp4", "liveportrait/d10.mp4"];
    for clip in clips {
        let frames: Vec<_> = VideoReader::open(video(clip)).unwrap().map(|f| f.unwrap()).collect();
        let run = |c: TrackerConfig| track_frames(&frames, c);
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

/// A "video" with known landmarks: an LFPW train face cropped (3× its landmark box, scaled so the box
/// is `face_px` wide) and moved by sub-pixel translations — still for 15 frames, then a fast
/// two-axis oscillation (up to ≈ 10% of the face width per frame), then a hard stop and still again.
fn moving_face(
    image: &image::RgbImage,
    points: &[[f32; 2]],
    face_px: f32,
) -> Vec<(image::RgbImage, Vec<[f32; 2]>)> {
    let b = track::detect::adapter::points_bbox(points).unwrap();
    let k = face_px / b.width;
    let side = (3.0 * face_px).round() as u32;
    let [cx, cy] = b.centre();
    let (w, h) = (image.width() as i64, image.height() as i64);
    let sample = |x: f32, y: f32| -> image::Rgb<u8> {
        let (fx, fy) = (x.floor(), y.floor());
        let (ax, ay) = (x - fx, y - fy);
        let px = |i: i64, j: i64| image.get_pixel(i.clamp(0, w - 1) as u32, j.clamp(0, h - 1) as u32).0;
        let (x0, y0) = (fx as i64, fy as i64);
        image::Rgb(std::array::from_fn(|c| {
            let v = (1.0 - ay) * ((1.0 - ax) * px(x0, y0)[c] as f32 + ax * px(x0 + 1, y0)[c] as f32)
                + ay * ((1.0 - ax) * px(x0, y0 + 1)[c] as f32 + ax * px(x0 + 1, y0 + 1)[c] as f32);
            v.round().clamp(0.0, 255.0) as u8
        }))
    };
    let half = side as f32 / 2.0;
    (0..75)
        .map(|t| {
            let s = (t.clamp(15, 60) - 15) as f32;
            let amp = 0.25 * face_px;
            let (dx, dy) = (
                amp * (s * std::f32::consts::TAU / 16.0).sin(),
                0.4 * amp * (s * std::f32::consts::TAU / 23.0).sin(),
            );
            // crop pixel (u, v) shows image point ((u − half − dx)/k + cx, (v − half − dy)/k + cy).
            let img = image::RgbImage::from_fn(side, side, |u, v| {
                sample((u as f32 - half - dx) / k + cx, (v as f32 - half - dy) / k + cy)
            });
            let truth =
                points.iter().map(|p| [(p[0] - cx) * k + half + dx, (p[1] - cy) * k + half + dy]).collect();
            (img, truth)
        })
        .collect()
}

/// The default config, or `MOVING_CONFIG=adapt:qmul:rmul` (adaptive gate, process and measurement noise
/// multipliers) for exploration.
fn config_from_env() -> TrackerConfig {
    let d = TrackerConfig::default();
    let Ok(spec) = std::env::var("MOVING_CONFIG") else {
        return d;
    };
    scaled_config(&spec)
}

/// `adapt:qmul:rmul[:refine_shift[:smooth_q[:smooth_adapt_nis[:smooth_offsets (0/1)[:smooth_q_shape]]]]]`: the default config with that adaptive gate, process
/// and measurement noise multipliers (and refinement shift, offline smoother's process-noise multiplier).
fn scaled_config(spec: &str) -> TrackerConfig {
    let v: Vec<f64> = spec.split(':').map(|x| x.parse().unwrap()).collect();
    let d = TrackerConfig::default();
    TrackerConfig {
        adapt_nis: v[0],
        q_pos: d.q_pos * v[1],
        q_scale: d.q_scale * v[1],
        q_angle: d.q_angle * v[1],
        q_shape: d.q_shape * v[1],
        r_pos: d.r_pos * v[2],
        r_scale: d.r_scale * v[2],
        r_angle: d.r_angle * v[2],
        r_shape: d.r_shape * v[2],
        refine_shift: v.get(3).copied().unwrap_or(d.refine_shift),
        smooth_q: v.get(4).copied().unwrap_or(d.smooth_q),
        smooth_q_shape: v.get(7).or(v.get(4)).copied().unwrap_or(d.smooth_q_shape),
        smooth_adapt_nis: v.get(5).copied().unwrap_or(d.smooth_adapt_nis),
        smooth_offsets: v.get(6).is_none_or(|&x| x != 0.0),
        ..d
    }
}

/// Mean NME68 (% of the true outer-eye-corner distance) of a track against the truth, and frames scored.
fn nme_pct(frames: &[TrackFrame], truth: &[Vec<[f32; 2]>]) -> (f64, usize) {
    let mut s = 0.0;
    let mut n = 0;
    for (f, t) in frames.iter().zip(truth) {
        if let Some(l) = &f.landmarks {
            let iod = (t[36][0] - t[45][0]).hypot(t[36][1] - t[45][1]) as f64;
            s +=
                l.iter().zip(t).map(|(p, q)| ((p[0] - q[0]) as f64).hypot((p[1] - q[1]) as f64)).sum::<f64>()
                    / 68.0
                    / iod;
            n += 1;
        }
    }
    (100.0 * s / n.max(1) as f64, n)
}

/// Accuracy and jitter of the Kalman tracker against per-frame detection + ERT on LFPW faces moved
/// frame to frame with known landmarks: the filter must not lose accuracy (lag) on the fast motion
/// and its error must be no less steady. `MOVING_FACES=N` scores N images (default 1, ≈ 10 s; the
/// figures below are from `MOVING_FACES=4 cargo test -p track --release --test tracker moving -- --nocapture`).
#[test]
fn moving_lfpw_faces_no_lag_and_steadier() {
    let n: usize = std::env::var("MOVING_FACES").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let dir =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/landmarks/lfpw-train"));
    let items = track::detect::eval::annotated_images(&dir, Some(n)).unwrap();
    let (mut nk, mut np, mut jk, mut jp, mut count) = (0.0, 0.0, 0.0, 0.0, 0);
    let (mut ns, mut js) = (0.0, 0.0);
    for item in &items {
        let img = image::open(&item.image).unwrap().to_rgb8();
        let video = moving_face(&img, &item.points, 90.0);
        let truth: Vec<_> = video.iter().map(|(_, t)| t.clone()).collect();
        // The forward filter's output and the offline RTS smoothing of the same run.
        let run = |c: TrackerConfig| {
            let mut t = Tracker::with_default_models(TrackerConfig { smooth: true, ..c }).unwrap();
            let fwd = video
                .iter()
                .enumerate()
                .map(|(i, (f, _))| t.process(f, i, i as f64 / 25.0))
                .collect::<Vec<_>>();
            let smoothed = t.smooth(&fwd);
            (fwd, smoothed)
        };
        let ((k, sm), (p, _)) = (run(config_from_env()), run(TrackerConfig::per_frame()));
        let ((ek, fk), (ep, fp)) = (nme_pct(&k, &truth), nme_pct(&p, &truth));
        let (es, _) = nme_pct(&sm, &truth);
        // The per-frame landmarks through the shape model (what the filter's state can represent).
        let pca = track::tracker::ShapePca::default_model().unwrap();
        let in_model: Vec<TrackFrame> = p
            .iter()
            .map(|f| TrackFrame {
                landmarks: f
                    .landmarks
                    .as_ref()
                    .and_then(|l| pca.project(l))
                    .map(|q| pca.reconstruct(&q.pose, &q.b)),
                ..f.clone()
            })
            .collect();
        eprintln!("  per-frame in the shape model: NME {:.2}%", nme_pct(&in_model, &truth).0);
        if std::env::var_os("MOVING_DEBUG").is_some() {
            for i in 0..video.len() {
                let e = |f: &[TrackFrame]| nme_pct(&f[i..=i], &truth[i..=i]).0;
                let c = |f: &[TrackFrame]| f[i].landmarks.as_ref().map_or([f32::NAN; 2], |l| l[30]);
                eprintln!(
                    "  {i:2} truth nose {:?} kalman {:?} {:.1}% conf {:.2} | per-frame {:?} {:.1}%",
                    truth[i][30],
                    c(&k),
                    e(&k),
                    k[i].confidence,
                    c(&p),
                    e(&p)
                );
            }
        }
        let (Some(a), Some(b)) = (jitter(&k), jitter(&p)) else {
            eprintln!("{}: not tracked ({fk}/{fp} frames)", item.image.display());
            continue;
        };
        // The true motion's own second difference, and the jitter of the error (track − truth, on the
        // first frame's true shape), which separates the tracker's noise from the motion.
        let as_frames = |shapes: Vec<Vec<[f32; 2]>>| -> Vec<TrackFrame> {
            shapes
                .into_iter()
                .enumerate()
                .map(|(i, l)| TrackFrame {
                    index: i,
                    time: 0.0,
                    landmarks: Some(l),
                    irises: None,
                    iris_radii: None,
                    face_box: None,
                    confidence: 1.0,
                    mesh: None,
                })
                .collect()
        };
        let error_frames = |track: &[TrackFrame]| {
            as_frames(
                track
                    .iter()
                    .zip(&truth)
                    .map(|(f, t)| {
                        let l = f.landmarks.as_ref().unwrap();
                        l.iter()
                            .zip(t)
                            .zip(&truth[0])
                            .map(|((p, q), r)| [p[0] - q[0] + r[0], p[1] - q[1] + r[1]])
                            .collect()
                    })
                    .collect(),
            )
        };
        let true_frames = as_frames(truth.clone());
        if fk < video.len() || fp < video.len() {
            eprintln!("{}: not every frame tracked ({fk}/{fp})", item.image.display());
            continue;
        }
        let (ejk, ejp) =
            (jitter(&error_frames(&k)).unwrap().mean_pct, jitter(&error_frames(&p)).unwrap().mean_pct);
        let ejs = jitter(&error_frames(&sm)).unwrap().mean_pct;
        let jt = jitter(&true_frames).unwrap().mean_pct;
        let jsm = jitter(&sm).unwrap().mean_pct;
        eprintln!(
            "{}: NME kalman {ek:.2}% smoothed {es:.2}% ({fk} frames) per-frame {ep:.2}% ({fp}); jitter kalman {:.3} smoothed {jsm:.3} per-frame {:.3} truth {jt:.3} (ratio {:.2}, smoothed {:.2}); error jitter kalman {ejk:.3} smoothed {ejs:.3} per-frame {ejp:.3}",
            item.image.file_name().unwrap().to_string_lossy(),
            a.mean_pct,
            b.mean_pct,
            a.mean_pct / b.mean_pct,
            jsm / b.mean_pct
        );
        assert_eq!(fk, video.len(), "the Kalman track holds every frame");
        nk += ek;
        np += ep;
        jk += ejk;
        jp += ejp;
        ns += es;
        js += ejs;
        count += 1;
    }
    let c = count as f64;
    eprintln!(
        "{count} faces: NME kalman {:.2}% smoothed {:.2}% per-frame {:.2}%; error jitter kalman {:.3} smoothed {:.3} per-frame {:.3} (ratio {:.2}, smoothed {:.2})",
        nk / c,
        ns / c,
        np / c,
        jk / c,
        js / c,
        jp / c,
        jk / jp,
        js / jp
    );
    // The offline smoother sees the future frames too and keeps the out-of-model detail: on this known
    // motion it must be as accurate as per-frame ERT (measured, 4 faces: NME 1.87% vs 1.88%, forward
    // filter 2.30%) and its error steadier (error jitter 0.53 vs 0.81).
    assert!(ns <= nk + 0.02 * c, "smoothed NME {:.2}% vs forward {:.2}%", ns / c, nk / c);
    assert!(ns <= np + 0.1 * c, "smoothed NME {:.2}% vs per-frame {:.2}%", ns / c, np / c);
    assert!(js < jp, "smoothed error jitter {js} vs per-frame {jp}");
    assert!(count >= 1 && count + 1 >= n, "{count} of {n} faces tracked");
    // Measured (4 faces): NME 2.30% vs 1.88% — the lag on this fast motion costs 0.4% of the IOD.
    assert!(nk / c <= np / c + 0.75, "Kalman NME {:.2}% vs per-frame {:.2}%", nk / c, np / c);
    assert!(jk < 1.5 * jp, "error jitter {jk} vs {jp}");
}

/// Jitter ratio (Kalman / per-frame) against the adaptive-update gate and the noise scale, on the
/// clips `SWEEP_CLIPS` (comma-separated, under `video/`; default the two fastest LivePortrait clips and
/// carphone). `SWEEP_CONFIGS` = `adapt:qmul:rmul;...`.
#[test]
#[ignore = "parameter sweep, minutes; run with --ignored --nocapture"]
fn sweep_adaptive_gate() {
    let clips = std::env::var("SWEEP_CLIPS")
        .unwrap_or_else(|_| "liveportrait/d11.mp4,liveportrait/d12.mp4,carphone.mp4".to_string());
    let configs = std::env::var("SWEEP_CONFIGS")
        .unwrap_or_else(|_| "0:1:1:0;0:1:1:0.1;4:1:1:0.1;4:1:1:0.05".to_string());
    for clip in clips.split(',') {
        let frames: Vec<_> = VideoReader::open(video(clip)).unwrap().map(|f| f.unwrap()).collect();
        let run = |c: TrackerConfig| track_frames(&frames, c);
        let (base, _) = run(TrackerConfig::per_frame());
        let jb = jitter(&base).unwrap().mean_pct;
        eprintln!("{clip}: per-frame jitter {jb:.3}");
        for cfg in configs.split(';') {
            let c = scaled_config(cfg);
            let (k, s) = run(c);
            let j = jitter(&k).map_or(f64::NAN, |j| j.mean_pct);
            let (dist, _) = distance_pct(&k, &base);
            eprintln!(
                "  {cfg}: jitter {j:.3} ratio {:.3}  dist {dist:.2}%  tracked {}/{} losses {} reinits {} refines {}",
                j / jb,
                k.iter().filter(|f| f.landmarks.is_some()).count(),
                k.len(),
                s.losses,
                s.reinits,
                s.refines
            );
        }
    }
}

/// Iris jitter against eye-corner jitter on the real clips (no iris annotation exists, so the
/// reference is the head motion the irises ride on: the four eye corners on the same frame triples).
#[test]
#[ignore = "all clips, minutes; run with --release --ignored --nocapture"]
fn iris_jitter_on_real_clips() {
    use track::tracker::{iris_jitter, landmark_subset_jitter};
    let mut clips = vec!["carphone.mp4".to_string()];
    for d in ["d0", "d3", "d6", "d9", "d10", "d11", "d12", "d13", "d14", "d18", "d19", "d20"] {
        clips.push(format!("liveportrait/{d}.mp4"));
    }
    println!("| clip | frames with irises | iris jitter % IOD | eye-corner jitter % IOD | ratio |");
    println!("|---|---|---|---|---|");
    let mut failures = Vec::new();
    for clip in &clips {
        let (t, _) = track(clip, TrackerConfig::default());
        let with = t.frames.iter().filter(|f| f.irises.is_some()).count();
        let published = PUBLISHED_IRIS_JITTER.iter().find(|p| clip_name(clip) == p.0);
        match (iris_jitter(&t.frames), landmark_subset_jitter(&t.frames, &[36, 39, 42, 45], true)) {
            (Some(i), Some(c)) => {
                println!(
                    "| {clip} | {with}/{} | {:.3} | {:.3} | {:.2} |",
                    t.frames.len(),
                    i.mean_pct,
                    c.mean_pct,
                    i.mean_pct / c.mean_pct
                );
                if let Some(&(name, jitter_pct, frames)) = published {
                    let what = format!("iris jitter {name}, % IOD");
                    check_within(&what, i.mean_pct, jitter_pct, 1.5, &mut failures);
                    let what = format!("frames with irises {name}");
                    check_within(&what, with as f64, frames as f64, 1.5, &mut failures);
                }
            }
            _ => {
                println!("| {clip} | {with}/{} | – | – | – |", t.frames.len());
                if published.is_some() {
                    failures.push(format!("{clip}: no iris jitter measured"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "figures out of their bounds:\n{}", failures.join("\n"));
}

/// The iris figures docs/BENCHMARKS.md publishes: clip, iris jitter (% IOD), frames with both irises.
const PUBLISHED_IRIS_JITTER: [(&str, f64, usize); 13] = [
    ("carphone", 4.82, 28),
    ("d0", 1.38, 71),
    ("d3", 0.81, 254),
    ("d6", 1.28, 388),
    ("d9", 1.16, 568),
    ("d10", 1.89, 226),
    ("d11", 2.33, 154),
    ("d12", 11.95, 130),
    ("d13", 0.58, 346),
    ("d14", 3.19, 367),
    ("d18", 0.96, 146),
    ("d19", 0.73, 247),
    ("d20", 0.78, 175),
];

/// The smoother figures docs/BENCHMARKS.md publishes: clip, jitter ratio to per-frame detection + ERT
/// of the causal filter and of the offline smoother.
const PUBLISHED_SMOOTHER_RATIOS: [(&str, f64, f64); 13] = [
    ("carphone", 0.42, 0.28),
    ("d0", 0.39, 0.24),
    ("d3", 0.37, 0.23),
    ("d6", 0.58, 0.38),
    ("d9", 0.51, 0.35),
    ("d10", 0.60, 0.36),
    ("d11", 0.87, 0.76),
    ("d12", 0.96, 0.84),
    ("d13", 0.52, 0.29),
    ("d14", 0.59, 0.36),
    ("d18", 0.35, 0.19),
    ("d19", 0.44, 0.24),
    ("d20", 0.56, 0.38),
];

/// `liveportrait/d0.mp4` → `d0`.
fn clip_name(clip: &str) -> &str {
    let file = clip.rsplit('/').next().unwrap_or(clip);
    file.strip_suffix(".mp4").unwrap_or(file)
}

/// Compares a measured figure with its published value: it must lie within `factor` of it either
/// way. Prints a `FIGURE` line (what, measured, published, bounds, verdict) for `scripts/measure.sh`
/// and records a failure message when the figure is out of bounds.
fn check_within(what: &str, measured: f64, published: f64, factor: f64, failures: &mut Vec<String>) {
    let (lo, hi) = (published / factor, published * factor);
    let ok = (lo..=hi).contains(&measured);
    println!(
        "FIGURE\t{what}\t{measured:.3}\t{published}\t{lo:.3} to {hi:.3}\t{}",
        if ok { "ok" } else { "OUT" }
    );
    if !ok {
        failures.push(format!(
            "{what}: measured {measured:.3}, published {published}, bounds {lo:.3} to {hi:.3}"
        ));
    }
}

/// Records a failure unless `lower` < `higher` (an ordering the published figures show), with a
/// `FIGURE` line like [`check_within`]'s.
fn check_below(what: &str, lower: f64, higher: f64, failures: &mut Vec<String>) {
    let ok = lower < higher;
    println!("FIGURE\t{what}\t{lower:.3}\t< {higher:.3}\t-\t{}", if ok { "ok" } else { "OUT" });
    if !ok {
        failures.push(format!("{what}: {lower:.3} is not below {higher:.3}"));
    }
}

/// One real frame, its tracked landmarks moved by up to ±1 px: the located irises stay within
/// 0.75 px on five of the six eyes (the closed-loop render's frames 0 and 1, the same image, once gave
/// irises 12 px apart). The sixth, d19's left eye, has two discs that score alike — the pupil alone
/// and the whole iris, 3.9 px apart — and the choice between them still flips.
#[test]
fn irises_are_stable_under_one_pixel_landmark_noise_on_real_frames() {
    use track::ert::grey_like_dlib;
    use track::iris::synthetic::Rng;
    use track::iris::{locate_irises, IrisParams};
    let mut rng = Rng::new(5);
    let mut worst = Vec::new();
    for clip in ["liveportrait/d0.mp4", "liveportrait/d11.mp4", "liveportrait/d19.mp4"] {
        let mut t = Tracker::with_default_models(TrackerConfig::default()).unwrap();
        let f = VideoReader::open(video(clip)).unwrap().next().unwrap().unwrap();
        let lm = t.process(&f.image, 0, 0.0).landmarks.expect("a face in frame 0");
        let grey = grey_like_dlib(&f.image);
        let base = locate_irises(&grey, &lm, &IrisParams::default());
        assert!(base.iter().all(Option::is_some), "{clip}: {base:?}");
        let mut w = [0.0f32; 2];
        for _ in 0..8 {
            let mut l = lm.clone();
            for q in &mut l[36..48] {
                q[0] += rng.uniform(-1.0, 1.0);
                q[1] += rng.uniform(-1.0, 1.0);
            }
            let got = locate_irises(&grey, &l, &IrisParams::default());
            for k in 0..2 {
                let (a, b) = (base[k].unwrap(), got[k].expect("still found"));
                w[k] = w[k].max((a.centre[0] - b.centre[0]).hypot(a.centre[1] - b.centre[1]));
            }
        }
        eprintln!("{clip}: largest centre moves {:.2} / {:.2} px", w[0], w[1]);
        worst.extend(w);
    }
    let steady = worst.iter().filter(|&&m| m < 0.75).count();
    assert!(steady >= 5, "eyes under 0.75 px: {steady} of 6 ({worst:?})");
    assert!(worst.iter().all(|&m| m < 5.0), "{worst:?}");
}

/// The jitter table on every clip: per-frame detection + ERT, the forward Kalman filter
/// and the offline RTS smoother (`SMOOTH_Q` = comma-separated `q[/gate[/q_shape]]`: the offline pass's
/// pose process-noise multiplier, adaptive gate and shape multiplier; default the configured ones;
/// `SCALE_GATE`, `SCALE_CHECK` override [`TrackerConfig::scale_gate`], [`TrackerConfig::scale_check`]), each with its distance from per-frame ERT, and the split of each track's jitter
/// into its rigid part (the similarity pose moving the track's mean shape) and its non-rigid part (the
/// shape coefficients at a fixed pose). Irises off (they do not feed back into the landmarks).
#[test]
#[ignore = "all clips, minutes; run with --release --ignored --nocapture"]
fn smoother_jitter_table() {
    let mut clips = vec!["carphone.mp4".to_string()];
    let names =
        std::env::var("SMOOTH_CLIPS").unwrap_or_else(|_| "d0,d3,d10,d11,d12,d13,d14,d18,d19,d20".into());
    for d in names.split(',').filter(|d| !d.is_empty() && *d != "carphone") {
        clips.push(format!("liveportrait/{d}.mp4"));
    }
    if std::env::var("SMOOTH_CLIPS").is_ok_and(|v| !v.contains("carphone")) {
        clips.remove(0);
    }
    let d = TrackerConfig::default();
    let qs: Vec<(f64, f64, f64)> = std::env::var("SMOOTH_Q")
        .unwrap_or_else(|_| format!("{}/{}/{}", d.smooth_q, d.smooth_adapt_nis, d.smooth_q_shape))
        .split(',')
        .map(|q| {
            let v: Vec<f64> = q.split('/').map(|x| x.parse().unwrap()).collect();
            (v[0], v.get(1).copied().unwrap_or(d.smooth_adapt_nis), v.get(2).copied().unwrap_or(v[0]))
        })
        .collect();
    let overridden = ["SMOOTH_Q", "SCALE_GATE", "SCALE_CHECK"].iter().any(|v| std::env::var_os(v).is_some());
    let mut failures = Vec::new();
    println!("| clip | per-frame jitter (rigid / shape) | forward ratio | dist | smoothed (q×) ratio | dist | rigid / shape jitter of smoothed |");
    println!("|---|---|---|---|---|---|---|");
    for clip in &clips {
        let frames: Vec<_> = VideoReader::open(video(clip)).unwrap().map(|f| f.unwrap()).collect();
        let (base, _) = track_frames(&frames, TrackerConfig { irises: false, ..TrackerConfig::per_frame() });
        let mut config = TrackerConfig { irises: false, ..TrackerConfig::offline() };
        if let Some(g) = std::env::var("SCALE_GATE").ok().and_then(|g| g.parse().ok()) {
            config.scale_gate = g;
        }
        if let Some(g) = std::env::var("SCALE_CHECK").ok().and_then(|g| g.parse().ok()) {
            config.scale_check = g;
        }
        let mut t = Tracker::with_default_models(config).unwrap();
        let fwd: Vec<_> = frames.iter().map(|f| t.process(&f.image, f.index, f.time_s)).collect();
        let jb = jitter(&base).unwrap().mean_pct;
        let (br, bs) = rigid_and_shape_jitter(t.pca(), &base);
        let jf = jitter(&fwd).unwrap().mean_pct;
        let (df, _) = distance_pct(&fwd, &base);
        let mut cells = Vec::new();
        let (fr, fs) = rigid_and_shape_jitter(t.pca(), &fwd);
        let smoothed_ratio = jitter(&t.smooth(&fwd)).unwrap().mean_pct / jb;
        for across in [false, true] {
            for &(q, gate, q_shape) in &qs {
                t.config.smooth_q = q;
                t.config.smooth_adapt_nis = gate;
                t.config.smooth_q_shape = q_shape;
                t.config.smooth_across_restarts = across;
                let sm = t.smooth(&fwd);
                let js = jitter(&sm).unwrap().mean_pct;
                let (ds, _) = distance_pct(&sm, &base);
                let (sr, ss) = rigid_and_shape_jitter(t.pca(), &sm);
                let x = if across { "x" } else { "" };
                let (de, dm) =
                    (subset_distance_pct(&sm, &base, 36..48), subset_distance_pct(&sm, &base, 48..68));
                cells.push(format!(
                    "{q}/{gate}/{q_shape}{x}: {:.3} | {ds:.2}% (eyes {de:.2}%, mouth {dm:.2}%) | {sr:.3} / {ss:.3}",
                    js / jb
                ));
            }
        }
        println!(
            "| {clip} | {jb:.3} ({br:.3} / {bs:.3}) | {:.3} ({fr:.3} / {fs:.3}) | {df:.2}% | {} | losses {} reinits {} scale checks {} |",
            jf / jb,
            cells.join(" ; "),
            t.stats.losses,
            t.stats.reinits,
            t.stats.scale_checks
        );
        // The published figures are for the configured tracker; overridden settings are a sweep.
        let published = PUBLISHED_SMOOTHER_RATIOS.iter().find(|p| clip_name(clip) == p.0);
        if let (Some(&(name, forward, smoothed)), false) = (published, overridden) {
            let r = smoothed_ratio;
            check_within(&format!("forward jitter ratio {name}"), jf / jb, forward, 1.5, &mut failures);
            check_within(&format!("smoothed jitter ratio {name}"), r, smoothed, 1.5, &mut failures);
            check_below(&format!("smoothed below forward jitter ratio {name}"), r, jf / jb, &mut failures);
        }
    }
    assert!(failures.is_empty(), "figures out of their bounds:\n{}", failures.join("\n"));
}

/// Mean distance of the landmarks `range` of `a` from `b`'s after removing each frame's mean offset
/// of those points (the shape of the eyes or mouth, not their position), in % of `b`'s eye distance.
fn subset_distance_pct(a: &[TrackFrame], b: &[TrackFrame], range: std::ops::Range<usize>) -> f64 {
    let mut d = 0.0;
    let mut n = 0;
    for (a, b) in a.iter().zip(b) {
        if let (Some(a), Some(b)) = (&a.landmarks, &b.landmarks) {
            let iod = (b[36][0] - b[45][0]).hypot(b[36][1] - b[45][1]) as f64;
            let k = range.len() as f64;
            let mean = |l: &[[f32; 2]], c: usize| range.clone().map(|i| l[i][c] as f64).sum::<f64>() / k;
            let (ox, oy) = (mean(a, 0) - mean(b, 0), mean(a, 1) - mean(b, 1));
            d += range
                .clone()
                .map(|i| (a[i][0] as f64 - ox - b[i][0] as f64).hypot(a[i][1] as f64 - oy - b[i][1] as f64))
                .sum::<f64>()
                / k
                / iod;
            n += 1;
        }
    }
    100.0 * d / n.max(1) as f64
}

/// Jitter of the rigid and of the non-rigid part of a track: each frame's landmarks projected on the
/// shape model (pose `T_t`, coefficients `b_t`); rigid = `T_t` applied to the mean of the `b_t`,
/// non-rigid = the `b_t` at one fixed pose (the median scale, no rotation).
fn rigid_and_shape_jitter(pca: &track::tracker::ShapePca, frames: &[TrackFrame]) -> (f64, f64) {
    let proj: Vec<_> = frames.iter().map(|f| f.landmarks.as_ref().and_then(|l| pca.project(l))).collect();
    let got: Vec<_> = proj.iter().flatten().collect();
    let m = pca.n_modes();
    let mut b_mean = vec![0.0; m];
    for p in &got {
        for (a, b) in b_mean.iter_mut().zip(&p.b) {
            *a += b / got.len() as f64;
        }
    }
    let mut scales: Vec<f64> = got.iter().map(|p| p.pose.scale()).collect();
    scales.sort_by(f64::total_cmp);
    let s = scales[scales.len() / 2];
    let fixed = track::shape::Similarity2 { a: s, b: 0.0, tx: 0.0, ty: 0.0 };
    let with = |f: &TrackFrame, l: Option<Vec<[f32; 2]>>| TrackFrame { landmarks: l, ..f.clone() };
    let rigid: Vec<_> = frames
        .iter()
        .zip(&proj)
        .map(|(f, p)| with(f, p.as_ref().map(|p| pca.reconstruct(&p.pose, &b_mean))))
        .collect();
    let shape: Vec<_> = frames
        .iter()
        .zip(&proj)
        .map(|(f, p)| with(f, p.as_ref().map(|p| pca.reconstruct(&fixed, &p.b))))
        .collect();
    (jitter(&rigid).map_or(f64::NAN, |j| j.mean_pct), jitter(&shape).map_or(f64::NAN, |j| j.mean_pct))
}

/// `(I + λ DᵀD)⁻¹` for the `order`-th difference matrix `D` on `n` samples: the hat matrix of the
/// Whittaker–Henderson smoother (penalised least squares; order 2 is the discrete cubic smoothing
/// spline, the constant-velocity model's fixed-interval smoother, order 3 the constant-acceleration one).
fn whittaker_hat(n: usize, lambda: f64, order: usize) -> Vec<Vec<f64>> {
    let coef: &[f64] = match order {
        2 => &[1.0, -2.0, 1.0],
        3 => &[-1.0, 3.0, -3.0, 1.0],
        _ => panic!("order {order}"),
    };
    let mut a = vec![vec![0.0; n]; n];
    for (i, row) in a.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for r in 0..n.saturating_sub(order) {
        for (i, ci) in coef.iter().enumerate() {
            for (j, cj) in coef.iter().enumerate() {
                a[r + i][r + j] += lambda * ci * cj;
            }
        }
    }
    // Gauss–Jordan on [A | I] (A is symmetric positive definite: no pivoting needed).
    let mut inv: Vec<Vec<f64>> =
        (0..n).map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
    for k in 0..n {
        let p = a[k][k];
        for j in 0..n {
            a[k][j] /= p;
            inv[k][j] /= p;
        }
        for i in 0..n {
            if i != k && a[i][k] != 0.0 {
                let f = a[i][k];
                for j in 0..n {
                    a[i][j] -= f * a[k][j];
                    inv[i][j] -= f * inv[k][j];
                }
            }
        }
    }
    inv
}

/// Landmark frames with consecutive indices (for [`jitter`] on any list of shapes).
fn shapes_as_frames(shapes: &[Vec<[f32; 2]>]) -> Vec<TrackFrame> {
    shapes
        .iter()
        .enumerate()
        .map(|(i, l)| TrackFrame {
            index: i,
            time: i as f64 / 25.0,
            landmarks: Some(l.clone()),
            irises: None,
            iris_radii: None,
            face_box: None,
            confidence: 1.0,
            mesh: None,
        })
        .collect()
}

/// The best smoothing of a landmark trajectory that does not lose accuracy, and the jitter it leaves.
struct Floor {
    lambda: f64,
    /// The GCV score (estimated mean squared prediction error, px²): the lower, the better the model
    /// of the motion (order 2 = constant velocity, 3 = constant acceleration).
    gcv: f64,
    /// Per-coordinate white-noise standard deviation of the measurements (pixels).
    sigma: f64,
    /// Mean lag-1 / lag-2 autocorrelation of the residuals (≈ 0 for white noise).
    acf: (f64, f64),
    /// The fitted (noise-free) trajectory.
    fit: Vec<Vec<[f32; 2]>>,
}

/// Whittaker–Henderson smoothing of all 136 coordinate series of `shapes` with one λ chosen by
/// generalised cross-validation (GCV: the λ with the least estimated prediction error; the residual of
/// such a fit is the white measurement noise the data can tell from motion).
fn gcv_floor(shapes: &[Vec<[f32; 2]>], order: usize) -> Floor {
    let n = shapes.len();
    let series: Vec<Vec<f64>> =
        (0..136).map(|c| shapes.iter().map(|s| s[c / 2][c % 2] as f64).collect()).collect();
    let apply = |h: &[Vec<f64>], z: &[f64]| -> Vec<f64> {
        h.iter().map(|row| row.iter().zip(z).map(|(a, b)| a * b).sum()).collect()
    };
    let mut best: Option<(f64, f64, f64, Vec<Vec<f64>>)> = None;
    for e in 0..=50 {
        let lambda = 10f64.powf(-3.0 + e as f64 * 0.15);
        let h = whittaker_hat(n, lambda, order);
        let tr: f64 = (0..n).map(|i| h[i][i]).sum();
        let fits: Vec<Vec<f64>> = series.iter().map(|z| apply(&h, z)).collect();
        let rss: f64 = fits
            .iter()
            .zip(&series)
            .map(|(f, z)| f.iter().zip(z).map(|(a, b)| (a - b).powi(2)).sum::<f64>())
            .sum();
        let gcv = n as f64 * rss / (n as f64 - tr).powi(2);
        if best.as_ref().is_none_or(|b| gcv < b.0) {
            let sigma = (rss / (136.0 * (n as f64 - tr))).sqrt();
            best = Some((gcv, lambda, sigma, fits));
        }
    }
    let (gcv, lambda, sigma, fits) = best.unwrap();
    let acf_at = |lag: usize| {
        let mut s = 0.0;
        for (f, z) in fits.iter().zip(&series) {
            let r: Vec<f64> = f.iter().zip(z).map(|(a, b)| b - a).collect();
            let v: f64 = r.iter().map(|x| x * x).sum();
            s += r.windows(lag + 1).map(|w| w[0] * w[lag]).sum::<f64>() / v.max(1e-12);
        }
        s / 136.0
    };
    let fit = (0..n)
        .map(|t| (0..68).map(|p| [fits[2 * p][t] as f32, fits[2 * p + 1][t] as f32]).collect())
        .collect();
    Floor { lambda, gcv: gcv / 136.0, sigma, acf: (acf_at(1), acf_at(2)), fit }
}

/// A bound on how much of a trajectory's second difference can be white measurement noise, from its
/// spectrum: each of the 136 coordinate series (linear trend removed, Hann window) gives a periodogram,
/// and white noise of variance σ² adds σ² at every frequency, so σ² is at most the observed power in
/// the band nearest the Nyquist frequency (`ω > 0.8π`; any motion there only lowers the true σ²).
/// Returns (σ² upper bound per coordinate in px², mean-squared second difference per point of the
/// data in px², the band powers relative to that σ² for `ω/π` in 0–0.2, …, 0.8–1).
fn spectral_noise_bound(shapes: &[Vec<[f32; 2]>]) -> (f64, f64, [f64; 5]) {
    let n = shapes.len();
    let w: Vec<f64> =
        (0..n).map(|t| 0.5 - 0.5 * (std::f64::consts::TAU * t as f64 / (n - 1) as f64).cos()).collect();
    let w2: f64 = w.iter().map(|x| x * x).sum();
    let mut bands = [0.0f64; 5];
    let mut counts = [0usize; 5];
    for c in 0..136 {
        let z: Vec<f64> = shapes.iter().map(|s| s[c / 2][c % 2] as f64).collect();
        let (mt, mz) = ((n as f64 - 1.0) / 2.0, z.iter().sum::<f64>() / n as f64);
        let slope = z.iter().enumerate().map(|(t, v)| (t as f64 - mt) * (v - mz)).sum::<f64>()
            / (0..n).map(|t| (t as f64 - mt).powi(2)).sum::<f64>();
        let y: Vec<f64> =
            z.iter().enumerate().map(|(t, v)| (v - mz - slope * (t as f64 - mt)) * w[t]).collect();
        for k in 1..=n / 2 {
            let om = std::f64::consts::TAU * k as f64 / n as f64;
            let (re, im) = y.iter().enumerate().fold((0.0, 0.0), |(a, b), (t, v)| {
                (a + v * (om * t as f64).cos(), b - v * (om * t as f64).sin())
            });
            let band = ((om / std::f64::consts::PI) * 5.0).floor().min(4.0) as usize;
            bands[band] += (re * re + im * im) / w2;
            counts[band] += 1;
        }
    }
    for (b, c) in bands.iter_mut().zip(counts) {
        *b /= c.max(1) as f64;
    }
    let s2 = bands[4];
    let ms: f64 = shapes
        .windows(3)
        .map(|w| {
            (0..68)
                .map(|p| {
                    (0..2)
                        .map(|d| (w[2][p][d] - 2.0 * w[1][p][d] + w[0][p][d]) as f64)
                        .map(|x| x * x)
                        .sum::<f64>()
                })
                .sum::<f64>()
                / 68.0
        })
        .sum::<f64>()
        / (n - 2) as f64;
    (s2, ms, bands.map(|b| b / s2))
}

/// Root-mean-square second difference per point of `shapes`, % of the mean IOD.
fn rms_jitter_pct(shapes: &[Vec<[f32; 2]>], iod: f64) -> f64 {
    let (_, ms, _) = spectral_noise_bound(shapes);
    100.0 * ms.sqrt() / iod
}

/// Mean absolute difference of two frames' RGB bytes (0 = byte-identical).
fn frame_difference(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| (*x as i32 - *y as i32).unsigned_abs() as f64).sum::<f64>()
        / a.as_raw().len().max(1) as f64
}

/// The Whittaker–Henderson smoothing of all coordinate series of `shapes` with `lambda`, and its
/// estimated RMS error per coordinate against the true motion (Stein's unbiased risk estimate with
/// the noise variance `s2`: `RSS/n − σ² + 2σ² tr H / n`).
fn whittaker_fit(shapes: &[Vec<[f32; 2]>], lambda: f64, order: usize, s2: f64) -> (Vec<Vec<[f32; 2]>>, f64) {
    let n = shapes.len();
    let h = whittaker_hat(n, lambda, order);
    let tr: f64 = (0..n).map(|i| h[i][i]).sum();
    let mut fit = vec![vec![[0.0f32; 2]; 68]; n];
    let mut rss = 0.0;
    for c in 0..136 {
        let z: Vec<f64> = shapes.iter().map(|s| s[c / 2][c % 2] as f64).collect();
        for (t, row) in h.iter().enumerate() {
            let v: f64 = row.iter().zip(&z).map(|(a, b)| a * b).sum();
            rss += (v - z[t]).powi(2);
            fit[t][c / 2][c % 2] = v as f32;
        }
    }
    let risk = rss / (136.0 * n as f64) - s2 + 2.0 * s2 * tr / n as f64;
    (fit, risk.max(0.0).sqrt())
}

/// How much of the per-frame pipeline's jitter on a clip is head motion and how much is noise, and so
/// the lowest jitter ratio a tracker can reach there without losing accuracy (the target:
/// under half of per-frame's). Three estimates of the true motion from the per-frame landmark
/// trajectories (per-frame detection + ERT, the baseline of [`jitter`]):
/// - spectral: white noise adds the same power at every frequency, so its variance is at most the
///   power in the band next to Nyquist ([`spectral_noise_bound`]); what is left of the mean squared
///   second difference is motion — a floor on the RMS jitter ratio;
/// - the GCV-optimal Whittaker smoother of order 2 (constant-velocity motion, what the RTS smoother
///   models) and 3 (constant acceleration): its fit is the best estimate of the motion, and that
///   fit's jitter the floor in the jitter metric (checked: the fit plus simulated white noise of the
///   estimated σ reproduces the per-frame jitter);
/// - the trade-off: the least smoothing (λ × 2^k over GCV's) whose jitter ratio is under 0.5, and its
///   estimated RMS error against the motion next to per-frame's own (σ).
///
/// Each is computed on every frame and, where the clip repeats frames (byte-level near-duplicates:
/// mean |Δ| below 0.5 of 255 — frame-rate conversion), on the distinct frames only, the video's real
/// motion. Clips `FLOOR_CLIPS` (default d11, d12, and d0 and carphone for comparison). On d11 and
/// d12 it asserts the analysis' conclusion: on the distinct frames every floor is above 0.5 and a
/// ratio under 0.5 costs at least a quarter more error than per-frame's own, so the target cannot be met there
/// without losing accuracy, and on d11 the offline smoother is already at the spectral floor.
#[test]
#[ignore = "analysis, about a minute; run with --release --ignored --nocapture"]
fn jitter_floor_analysis() {
    let names = std::env::var("FLOOR_CLIPS").unwrap_or_else(|_| "d11,d12,d0,carphone".into());
    for name in names.split(',') {
        let clip =
            if name == "carphone" { "carphone.mp4".to_string() } else { format!("liveportrait/{name}.mp4") };
        let frames: Vec<_> = VideoReader::open(video(&clip)).unwrap().map(|f| f.unwrap()).collect();
        let diffs: Vec<f64> = frames.windows(2).map(|w| frame_difference(&w[0].image, &w[1].image)).collect();
        let identical = diffs.iter().filter(|&&d| d == 0.0).count();
        let near = diffs.iter().filter(|&&d| d < 0.5).count();
        println!("{clip}: {} frames, {near} repeat the previous one (mean |Δ byte| < 0.5; {identical} byte-identical)", frames.len());
        let (base, _) = track_frames(&frames, TrackerConfig { irises: false, ..TrackerConfig::per_frame() });
        let mut t = Tracker::with_default_models(TrackerConfig { irises: false, ..TrackerConfig::offline() })
            .unwrap();
        let fwd: Vec<_> = frames.iter().map(|f| t.process(&f.image, f.index, f.time_s)).collect();
        let sm = t.smooth(&fwd);
        if base.iter().chain(&sm).any(|f| f.landmarks.is_none()) {
            println!("  not every frame tracked; skipped");
            continue;
        }
        let mut distinct = vec![true];
        distinct.extend(diffs.iter().map(|&d| d >= 0.5));
        for (label, keep) in [("all frames", vec![true; frames.len()]), ("distinct frames", distinct)] {
            let pick = |fr: &[TrackFrame]| -> Vec<Vec<[f32; 2]>> {
                fr.iter().zip(&keep).filter(|(_, k)| **k).map(|(f, _)| f.landmarks.clone().unwrap()).collect()
            };
            let (pf, fw, sms) = (pick(&base), pick(&fwd), pick(&sm));
            let n = pf.len();
            if label != "all frames" && n == frames.len() {
                continue;
            }
            let iod = pf.iter().map(|s| (s[36][0] - s[45][0]).hypot(s[36][1] - s[45][1]) as f64).sum::<f64>()
                / n as f64;
            let j = |s: &[Vec<[f32; 2]>]| jitter(&shapes_as_frames(s)).unwrap().mean_pct;
            let dist = |a: &[Vec<[f32; 2]>], b: &[Vec<[f32; 2]>]| {
                distance_pct(&shapes_as_frames(a), &shapes_as_frames(b)).0
            };
            let split = |s: &[Vec<[f32; 2]>]| rigid_and_shape_jitter(t.pca(), &shapes_as_frames(s));
            let jp = j(&pf);
            let (pr, ps) = split(&pf);
            let (sr, ss) = split(&sms);
            println!(
                "  {label} ({n}, IOD {iod:.0} px): jitter % IOD (rigid / shape): per-frame {jp:.3} ({pr:.2} / {ps:.2}), \
                 causal {:.3} (ratio {:.2}), smoothed {:.3} ({sr:.2} / {ss:.2}; ratio {:.2})",
                j(&fw),
                j(&fw) / jp,
                j(&sms),
                j(&sms) / jp
            );
            let (s2, ms, bands) = spectral_noise_bound(&pf);
            let rms = |x: f64| 100.0 * x.sqrt() / iod;
            let spectral_floor = ((ms - 12.0 * s2).max(0.0) / ms).sqrt();
            let rms_sm = rms_jitter_pct(&sms, iod);
            println!(
                "    spectral: power per band ω/π 0–.2 … .8–1 = {:.1} {:.1} {:.1} {:.1} {:.1} × the top band; noise σ ≤ {:.2}% IOD \
                 per coordinate; RMS second difference per point: per-frame {:.3}% IOD = noise ≤ {:.3} + motion ≥ {:.3}: \
                 floor ratio ≥ {spectral_floor:.2} (smoothed {rms_sm:.3}, ratio {:.2}; causal {:.3})",
                bands[0],
                bands[1],
                bands[2],
                bands[3],
                bands[4],
                100.0 * s2.sqrt() / iod,
                rms(ms),
                rms(12.0 * s2),
                rms((ms - 12.0 * s2).max(0.0)),
                rms_sm / rms(ms),
                rms_jitter_pct(&fw, iod),
            );
            let mut floors = vec![spectral_floor];
            for order in [2, 3] {
                let fl = gcv_floor(&pf, order);
                let jf = j(&fl.fit);
                let (fr, fs) = split(&fl.fit);
                let mut rng = track::iris::synthetic::Rng::new(11);
                let sd = fl.sigma as f32;
                let noisy: Vec<Vec<[f32; 2]>> = fl
                    .fit
                    .iter()
                    .map(|s| s.iter().map(|p| [p[0] + sd * rng.normal(), p[1] + sd * rng.normal()]).collect())
                    .collect();
                let jn = j(&noisy);
                // The least extra smoothing that halves the jitter, and what it costs.
                let s2 = fl.sigma * fl.sigma;
                let half = (1..=14)
                    .map(|k| (k, whittaker_fit(&pf, fl.lambda * 2f64.powi(k), order, s2)))
                    .find(|(_, (f, _))| j(f) < 0.5 * jp);
                let half_text = half.as_ref().map_or("never".to_string(), |(k, (_, e))| {
                    format!("at λ × {}: RMS error {:.2}% IOD", 1u32 << k, 100.0 * e / iod)
                });
                println!(
                    "    GCV order {order}: λ {:.3}, score {:.2} px², noise σ {:.2}% IOD (residual autocorrelation lag 1 {:+.2}, lag 2 {:+.2}); \
                     motion jitter {jf:.3} ({fr:.2} / {fs:.2}): floor ratio {:.2}; fit + white noise {jn:.3} vs per-frame {jp:.3}; \
                     distance from the fit: per-frame {:.2}%, smoothed {:.2}%, causal {:.2}%; ratio 0.5 {half_text} (per-frame's {:.2}%)",
                    fl.lambda,
                    fl.gcv,
                    100.0 * fl.sigma / iod,
                    fl.acf.0,
                    fl.acf.1,
                    jf / jp,
                    dist(&pf, &fl.fit),
                    dist(&sms, &fl.fit),
                    dist(&fw, &fl.fit),
                    100.0 * fl.sigma / iod,
                );
                floors.push(jf / jp);
                let conclusive = ["d11", "d12"].contains(&name) && (label == "distinct frames" || near == 0);
                if conclusive {
                    assert!(
                        (jn / jp - 1.0).abs() < 0.15,
                        "{clip} order {order}: fit + noise {jn} vs per-frame {jp}"
                    );
                    if let Some((_, (_, e))) = half {
                        assert!(
                            e > 1.25 * fl.sigma,
                            "{clip} order {order}: halving costs only {e} px (σ {})",
                            fl.sigma
                        );
                    }
                }
            }
            let conclusive = ["d11", "d12"].contains(&name) && (label == "distinct frames" || near == 0);
            if conclusive {
                assert!(floors.iter().all(|&f| f > 0.5), "{clip} {label}: floors {floors:?}");
                if name == "d11" {
                    assert!(
                        (rms_sm / rms(ms) - spectral_floor).abs() < 0.1,
                        "{clip}: smoothed {rms_sm} vs floor {spectral_floor}"
                    );
                }
            }
        }
    }
}
