//! Per-frame time of the FAP fit (`pipeline::fit`, target ≤ 200 µs a frame on one core) beside the
//! learned mapper's per-frame stream (`learn::MapperStream`, the default path's live form) on the
//! same landmarks, in the same run: a 10-s track (250 frames, 25 fps) of the canonical face deformed
//! by the FAP engine with smoothly varying FAPs and head motion, projected by a 640 × 480 pinhole.
//!
//! Run: `cargo bench -p pipeline --bench fit`. Rows (throughput in frames):
//! - `fit/track`: `FapFit::fit_track` on the whole track (the neutral frame's subject fit once, then
//!   every frame warm-started from the previous one);
//! - `mapper/stream`: the built-in mapper, `MapperStream::set_neutral` then `push` per frame.

// `criterion_group!` defines an undocumented public function.
#![allow(missing_docs)]

use std::path::PathBuf;

use animate::{FaceModel, FapEngine};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use fba::FAP_COUNT;
use pipeline::avatar::landmark_binding;
use pipeline::fit::{FapFit, Pinhole, FIT_FAPS};
use track::tracker::{Track, TrackFrame};

fn data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

fn synthetic_track(model: &FaceModel, engine: &FapEngine, frames: usize) -> Track {
    let binding = landmark_binding(model, &data()).expect("canonical landmarks");
    let cam = Pinhole::nominal(640, 480);
    let lm0: Vec<[f32; 3]> =
        binding.points.iter().map(|b| b.position(&model.mesh, &engine.neutral)).collect();
    let c: [f32; 3] = [0, 1, 2].map(|k| lm0.iter().map(|p| p[k]).sum::<f32>() / 68.0);
    let iod = ((lm0[36][0] - lm0[45][0]).powi(2) + (lm0[36][1] - lm0[45][1]).powi(2)).sqrt();
    let mut pos = Vec::new();
    let frames = (0..frames)
        .map(|k| {
            let mut v = [0.0f32; FAP_COUNT + 1];
            if k > 0 {
                for (j, &f) in FIT_FAPS.iter().enumerate() {
                    let a = if f == 3 { 250.0 } else { 120.0 };
                    v[f as usize] = a * (0.5 + 0.5 * (k as f32 * 0.07 * (1.0 + j as f32 * 0.13)).sin());
                }
                v[49] = 0.12 * (k as f32 * 0.05).sin() * 1e5;
            }
            engine.deform_values(&v, &mut pos);
            let lms = binding
                .points
                .iter()
                .map(|b| {
                    let p = b.position(&model.mesh, &pos);
                    let x = [p[0] - c[0], -(p[1] - c[1]), 8.0 * iod - (p[2] - c[2])];
                    [
                        (cam.cx + cam.fx * (x[0] / x[2]) as f64) as f32,
                        (cam.cy + cam.fy * (x[1] / x[2]) as f64) as f32,
                    ]
                })
                .collect();
            TrackFrame {
                index: k,
                time: k as f64 / 25.0,
                landmarks: Some(lms),
                irises: None,
                iris_radii: None,
                face_box: None,
                confidence: 1.0,
                mesh: None,
            }
        })
        .collect();
    Track {
        fps: 25.0,
        width: 640,
        height: 480,
        method: "synthetic".into(),
        model: "canonical".into(),
        frames,
    }
}

fn bench(c: &mut Criterion) {
    let Ok(model) = FaceModel::canonical(&data()) else {
        eprintln!("skipped: the canonical face is missing from {}", data().display());
        return;
    };
    let engine = FapEngine::new(&model);
    let fit = FapFit::new(&model, &engine, &data()).expect("the fit loads");
    let track = synthetic_track(&model, &engine, 250);
    let mapper = learn::TrackMapper::builtin().expect("the built-in mapper");
    let mut g = c.benchmark_group("per-frame");
    g.throughput(Throughput::Elements(track.frames.len() as u64));
    g.bench_function("fit/track", |b| b.iter(|| fit.fit_track(&track, Some(0)).expect("fits")));
    g.bench_function("mapper/stream", |b| {
        b.iter_batched(
            || learn::MapperStream::new(mapper.clone(), 25.0),
            |mut s| {
                let l0 = track.frames[0].landmarks.as_ref().expect("a face");
                s.set_neutral(l0).expect("neutral");
                for f in &track.frames {
                    s.push(f.landmarks.as_ref().expect("a face")).expect("maps");
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
