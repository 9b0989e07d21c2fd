//! Per-frame cost of the 3-D path (issue 4 targets: PnP ≤ 50 µs; triangulation + FAP extraction
//! ≤ 20 µs for 68 points). `cargo bench -p recon --bench per_frame`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{Rotation3, Vector3};
use recon::camera::{Camera, Intrinsics};
use recon::faps::{extract_faps_from_landmarks, eye_centres, NeutralFace};
use recon::pnp::{solve_pnp, HeadAngles, HeadPose, PnpOptions};
use recon::synthetic::{self, Rng};
use recon::two_view::{reconstruct, triangulate_pixels, TwoViewOptions};
use recon::FaceModel3d;

fn bench(c: &mut Criterion) {
    let mut rng = Rng::seeded(1);
    let model = FaceModel3d::default_face().points;
    let left = Camera::new(Intrinsics::new(1000.0, 1000.0, 320.0, 240.0));
    let right = left
        .clone()
        .with_pose(Rotation3::from_axis_angle(&Vector3::y_axis(), -0.15), Vector3::new(-120.0, 0.0, 0.0));
    let pose = HeadPose::from_angles(
        &HeadAngles { pitch: 0.1, yaw: -0.2, roll: 0.05 },
        Vector3::new(10.0, -5.0, 600.0),
    );
    let world: Vec<Vector3<f64>> = model.iter().map(|p| pose.apply(p)).collect();
    let pl = synthetic::observe(&left, &world, 0.5, &mut rng).unwrap();
    let pr = synthetic::observe(&right, &world, 0.5, &mut rng).unwrap();
    let px: Vec<_> = pl.iter().map(|p| Some(*p)).collect();

    c.bench_function("pnp_68_landmarks", |b| {
        b.iter(|| solve_pnp(&left, black_box(&model), black_box(&px), &PnpOptions::default()).unwrap())
    });

    let init = PnpOptions { initial: Some(pose), ..PnpOptions::default() };
    c.bench_function("pnp_68_landmarks_from_previous_pose", |b| {
        b.iter(|| solve_pnp(&left, black_box(&model), black_box(&px), &init).unwrap())
    });

    c.bench_function("triangulate_68", |b| {
        b.iter(|| triangulate_pixels(&left, &right, black_box(&pl), black_box(&pr), 3).unwrap())
    });
    let neutral = NeutralFace::from_face_landmarks(&model, None).unwrap();
    let lm: Vec<Vector3<f64>> =
        triangulate_pixels(&left, &right, &pl, &pr, 3).unwrap().into_iter().map(|p| p.unwrap()).collect();
    c.bench_function("extract_faps_68", |b| {
        b.iter(|| extract_faps_from_landmarks(&neutral, black_box(&lm), eye_centres(&lm)).unwrap())
    });
    c.bench_function("triangulate_68_and_extract_faps", |b| {
        b.iter(|| {
            let pts = triangulate_pixels(&left, &right, black_box(&pl), black_box(&pr), 3).unwrap();
            let lm: Vec<Vector3<f64>> = pts.into_iter().map(|p| p.unwrap()).collect();
            let ir = eye_centres(&lm);
            extract_faps_from_landmarks(&neutral, &lm, ir).unwrap()
        })
    });

    let scene = synthetic::head_motion_pair(&mut rng, &left, &model, 0.25, 0.4);
    let cam2 = left.clone().with_pose(scene.motion.rotation, scene.motion.translation);
    let a = synthetic::observe(&left, &scene.points, 0.5, &mut rng).unwrap();
    let b2 = synthetic::observe(&cam2, &scene.points, 0.5, &mut rng).unwrap();
    let mut opts = TwoViewOptions::default();
    opts.ransac.threshold = 1.5 / 1000.0;
    c.bench_function("two_view_reconstruct_68", |b| {
        b.iter(|| reconstruct(&left, black_box(&a), black_box(&b2), &opts).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
