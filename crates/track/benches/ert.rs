//! ERT landmark speed (issue 3 target: ≤ 0.4 ms per face on one core; dlib ≈ 0.8 ms) and model load time.
//!
//! Run: `cargo bench -p track --bench ert`. Needs dlib's model (Debian `libdlib-data`) and the LFPW
//! image of the conformance fixture; skips with a message if either is missing.

use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use track::ert::{face_box_from_dlib, grey_like_dlib, ShapePredictor};

fn data_dir() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/landmarks/lfpw-train")).to_path_buf()
}

fn bench_ert(c: &mut Criterion) {
    let model = ShapePredictor::default_path();
    if !model.exists() {
        eprintln!("skipping ERT benches: {} missing (apt-get install libdlib-data)", model.display());
        return;
    }
    let image_path = data_dir().join("image_0001.jpg");
    let Ok(img) = image::open(&image_path) else {
        eprintln!("skipping ERT benches: cannot read {}", image_path.display());
        return;
    };
    let grey = grey_like_dlib(&img.to_rgb8());
    // dlib's HOG box for this image (tests/fixtures/ert_dlib_reference.json).
    let face = face_box_from_dlib(97, 180, 283, 366);
    let sp = ShapePredictor::load(&model).expect("load dlib model");

    let mut g = c.benchmark_group("ert");
    g.bench_function("predict_one_face", |b| b.iter(|| sp.predict(std::hint::black_box(&grey), &face)));
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("load_68_model", |b| b.iter(|| ShapePredictor::load(&model).expect("load")));
    g.finish();
}

criterion_group!(benches, bench_ert);
criterion_main!(benches);
