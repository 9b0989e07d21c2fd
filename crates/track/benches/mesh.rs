//! Face mesh + both irises a frame (the per-frame work of mesh tracking: crop from the previous mesh,
//! mesh model, two eye crops and iris runs), for each tract preparation: decluttered only, optimised,
//! optimised with both eyes in one batched iris run, and both again with each PReLU fused into one
//! operation (`track::mesh::prelu`). With `MEDIAPIPE_PYTHON` set to the python of
//! the peer venv (bench/requirements-mediapipe.txt), MediaPipe's own runtime on the same frame is
//! timed in the same run (`bench/mediapipe_speed.py`), on the same pinned core, and the ratio printed.
//!
//! `MEDIAPIPE_PYTHON=/tmp/mpeg4face-venv-mediapipe/bin/python cargo bench --workspace --bench mesh`
//! (data from ../shared/data or `MPEG4FACE_DATA`).
#![allow(missing_docs)] // criterion_group! makes an undocumented public function

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use image::RgbImage;
use track::mesh::{roi_from_detection, MeshLandmarker, MeshOptions, NormRect, Optimisation};

const VIDEO: &str = "video/py-feat/single_face.mp4";
const FRAME: usize = 0;
const CORE: usize = 0;

fn data() -> PathBuf {
    std::env::var_os("MPEG4FACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")))
}

fn frame() -> RgbImage {
    let path = data().join(VIDEO);
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=width,height",
            "-of",
            "csv=p=0",
        ])
        .arg(&path)
        .output()
        .expect("ffprobe");
    let dims: Vec<u32> =
        String::from_utf8_lossy(&probe.stdout).trim().split(',').map(|s| s.parse().unwrap()).collect();
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(&path)
        .args([
            "-vf",
            &format!("select=eq(n\\,{FRAME})"),
            "-frames:v",
            "1",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-",
        ])
        .output()
        .expect("ffmpeg");
    let mut raw = out.stdout;
    raw.truncate((dims[0] * dims[1] * 3) as usize);
    RgbImage::from_raw(dims[0], dims[1], raw).expect("frame")
}

fn pin_to_core() {
    #[cfg(target_os = "linux")]
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(CORE, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

fn configs() -> Vec<(&'static str, MeshOptions)> {
    vec![
        ("decluttered", MeshOptions { optimisation: Optimisation::Decluttered, batch_eyes: false }),
        ("optimized", MeshOptions { optimisation: Optimisation::Optimized, batch_eyes: false }),
        ("optimized_batched_eyes", MeshOptions { optimisation: Optimisation::Optimized, batch_eyes: true }),
        ("fused_prelu", MeshOptions { optimisation: Optimisation::FusedPrelu, batch_eyes: false }),
        (
            "fused_prelu_batched_eyes",
            MeshOptions { optimisation: Optimisation::FusedPrelu, batch_eyes: true },
        ),
    ]
}

/// One tracked frame: mesh + irises in the crop, then the crop for the next frame.
fn track_once(lm: &MeshLandmarker, img: &RgbImage, roi: &mut NormRect) {
    let m = lm.landmarks(img, roi).unwrap().expect("face");
    *roi = m.next_roi;
}

fn start(lm: &MeshLandmarker, img: &RgbImage) -> NormRect {
    roi_from_detection(&lm.detect(img).unwrap()[0])
}

fn bench_mesh(c: &mut Criterion) {
    pin_to_core();
    let img = frame();
    let mut g = c.benchmark_group("mesh_irises_frame");
    g.sample_size(20).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    for (name, opts) in configs() {
        let lm = MeshLandmarker::load(&track::mesh::default_model_dir(), opts).unwrap();
        let mut roi = start(&lm, &img);
        g.bench_function(name, |b| b.iter(|| track_once(&lm, &img, &mut roi)));
    }
    g.finish();
}

/// Median milliseconds a frame of ours over `iters` frames.
fn ours_ms(lm: &MeshLandmarker, img: &RgbImage, iters: usize) -> f64 {
    let mut roi = start(lm, img);
    for _ in 0..5 {
        track_once(lm, img, &mut roi);
    }
    let mut t: Vec<f64> = (0..iters)
        .map(|_| {
            let t0 = Instant::now();
            track_once(lm, img, &mut roi);
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[iters / 2]
}

fn peer_ms(python: &str, iters: usize) -> Option<f64> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bench/mediapipe_speed.py");
    let out = Command::new(python)
        .arg(script)
        .arg(data().join(VIDEO))
        .arg(FRAME.to_string())
        .args(["--iters", &iters.to_string(), "--core", &CORE.to_string()])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.lines().last()?).ok()?;
    println!("  peer: mesh {:.3} ms + irises {:.3} ms", v["mesh_ms"].as_f64()?, v["iris_ms"].as_f64()?);
    v["frame_ms"].as_f64()
}

/// Same-run ratio against MediaPipe: peer and ours alternate three times on the same core.
fn same_run_ratio() {
    let Ok(python) = std::env::var("MEDIAPIPE_PYTHON") else {
        println!("MEDIAPIPE_PYTHON not set: no same-run ratio against MediaPipe");
        return;
    };
    pin_to_core();
    let img = frame();
    let models: Vec<_> = configs()
        .into_iter()
        .map(|(n, o)| (n, MeshLandmarker::load(&track::mesh::default_model_dir(), o).unwrap()))
        .collect();
    let iters = 100;
    for round in 0..3 {
        let Some(peer) = peer_ms(&python, iters) else {
            println!("peer script failed");
            return;
        };
        for (name, lm) in &models {
            let ours = ours_ms(lm, &img, iters);
            println!(
                "round {round}: {name}: ours {ours:.3} ms/frame, MediaPipe {peer:.3} ms/frame, speed ratio (peer/ours) {:.3}",
                peer / ours
            );
        }
    }
}

criterion_group!(benches, bench_mesh);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    same_run_ratio();
}
