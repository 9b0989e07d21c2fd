//! Speed of the FAP engine and the rasteriser (issue 5 targets: deformation ≤ 20 µs per frame for the
//! 468-vertex face, ≤ 200 µs for the 6393-vertex scan; a 512×512 frame of the canonical face ≥ 200 fps).
//! `cargo bench -p animate`
use animate::{player, FaceModel, FapEngine, RenderOptions, Renderer};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;

fn data() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

fn joy_peak() -> fba::FapFrame {
    let (seq, _) =
        fba::fapfile::read(&data().join("fap/xface/joy.fap"), fba::ReadOptions { lenient: true }).unwrap();
    player::held_frames(&seq)[35].clone()
}

fn bench(c: &mut Criterion) {
    let frame = joy_peak();
    for (name, model) in
        [("canonical", FaceModel::canonical(data()).unwrap()), ("james", FaceModel::james(data()).unwrap())]
    {
        c.bench_function(&format!("basis_build_{name}"), |b| b.iter(|| black_box(FapEngine::new(&model))));
        let engine = FapEngine::new(&model);
        let mut out = vec![];
        c.bench_function(&format!("deform_joy_{name}"), |b| {
            b.iter(|| black_box(engine.deform(&frame, &mut out)))
        });
        engine.deform(&frame, &mut out);
        let cam = player::face_camera(&model, 1.0);
        for ss in [1u32, 2] {
            let mut r = Renderer::new(RenderOptions { supersample: ss, ..Default::default() });
            c.bench_function(&format!("render_512_ss{ss}_{name}"), |b| {
                b.iter(|| black_box(r.render(&model.mesh, &out, &cam)))
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
