use super::*;
use crate::camera::Distortion;
use crate::model::FaceModel3d;
use crate::synthetic::{self, Rng};
use crate::two_view::rotation_angle;

type Scene = (Camera, Vec<Vector3<f64>>, HeadPose, Vec<Option<Vector2<f64>>>);

fn scene(seed: u64, sigma_px: f64, max_angle: f64) -> Scene {
    let mut rng = Rng::seeded(seed);
    let cam = synthetic::random_camera(&mut rng)
        .with_distortion(Distortion { k1: rng.uniform(-0.2, 0.1), k2: rng.uniform(-0.02, 0.02) });
    let model = FaceModel3d::default_face().points;
    let angles = HeadAngles {
        pitch: rng.uniform(-max_angle, max_angle),
        yaw: rng.uniform(-max_angle, max_angle),
        roll: rng.uniform(-max_angle, max_angle),
    };
    let t = Vector3::new(
        rng.uniform(-40.0, 40.0),
        rng.uniform(-40.0, 40.0),
        cam.intrinsics.fx * rng.uniform(0.4, 0.9),
    );
    let truth = HeadPose::from_angles(&angles, t);
    let world: Vec<Vector3<f64>> = model.iter().map(|p| truth.apply(p)).collect();
    let px = synthetic::observe(&cam, &world, sigma_px, &mut rng)
        .expect("in front")
        .into_iter()
        .map(Some)
        .collect();
    (cam, model, truth, px)
}

#[test]
fn angles_round_trip_and_signs_follow_mpeg4() {
    let a = HeadAngles { pitch: 0.3, yaw: -0.5, roll: 0.2 };
    let b = HeadAngles::from_rotation(&a.rotation());
    assert!(
        (a.pitch - b.pitch).abs() < 1e-12 && (a.yaw - b.yaw).abs() < 1e-12 && (a.roll - b.roll).abs() < 1e-12
    );
    let model = FaceModel3d::default_face().points;
    let nose = model[30];
    // Positive pitch: head down, so the nose tip (in front of the eyes) moves down (−y).
    let down = HeadAngles { pitch: 0.2, yaw: 0.0, roll: 0.0 }.rotation() * nose;
    assert!(down.y < nose.y);
    // Positive yaw: the face turns to the subject's left (+x).
    let left = HeadAngles { pitch: 0.0, yaw: 0.2, roll: 0.0 }.rotation() * nose;
    assert!(left.x > nose.x + 1.0);
    // Positive roll: the top of the head tilts to the subject's right (−x).
    let brow = model[27] + Vector3::new(0.0, 80.0, 0.0);
    let tilt = HeadAngles { pitch: 0.0, yaw: 0.0, roll: 0.2 }.rotation() * brow;
    assert!(tilt.x < brow.x - 1.0);
    // Frontal pose: the subject's left eye (45) is on the image right, the chin below the eyes.
    let cam = Camera::new(crate::camera::Intrinsics::new(800.0, 800.0, 320.0, 240.0));
    let pose =
        HeadPose::from_angles(&HeadAngles { pitch: 0.0, yaw: 0.0, roll: 0.0 }, Vector3::new(0.0, 0.0, 600.0));
    let l = cam.project(&pose.apply(&model[45])).unwrap();
    let r = cam.project(&pose.apply(&model[36])).unwrap();
    let chin = cam.project(&pose.apply(&model[8])).unwrap();
    assert!(l.x > r.x && chin.y > l.y);
}

#[test]
fn noise_free_pose_is_exact() {
    for seed in 0..30 {
        let (cam, model, truth, px) = scene(seed, 0.0, 0.6);
        let pose = solve_pnp(&cam, &model, &px, &PnpOptions::default()).unwrap();
        let rot = rotation_angle(&pose.rotation, &truth.rotation);
        let dt = (pose.translation - truth.translation).norm() / truth.translation.norm();
        assert!(rot < 1e-8 && dt < 1e-8, "seed {seed}: {rot:.2e} rad, {dt:.2e}");
        let (a, b) = (pose.angles(), truth.angles());
        assert!(
            (a.pitch - b.pitch).abs() < 1e-8
                && (a.yaw - b.yaw).abs() < 1e-8
                && (a.roll - b.roll).abs() < 1e-8
        );
    }
}

/// Figures for the crate docs (`cargo test -p recon pnp_noise -- --nocapture`).
#[test]
fn pnp_noise_stays_within_measured_bounds() {
    for (sigma, max_deg, max_rel_t) in [(0.5, 1.0, 0.02), (1.0, 2.0, 0.04)] {
        let trials = 100;
        let (mut rot, mut dt, mut worst) = (0.0, 0.0, 0.0f64);
        for seed in 0..trials {
            let (cam, model, truth, px) = scene(500 + seed, sigma, 0.5);
            let pose = solve_pnp(&cam, &model, &px, &PnpOptions::default()).unwrap();
            let r = rotation_angle(&pose.rotation, &truth.rotation).to_degrees();
            rot += r;
            worst = worst.max(r);
            dt += (pose.translation - truth.translation).norm() / truth.translation.norm();
        }
        let (rot, dt) = (rot / trials as f64, dt / trials as f64);
        println!(
            "PnP, σ = {sigma} px, 68 landmarks: rotation {rot:.3}° (worst {worst:.3}°), translation {:.3}%",
            dt * 100.0
        );
        assert!(rot < max_deg && dt < max_rel_t, "σ {sigma}: {rot}° {dt}");
    }
}

#[test]
fn missing_landmarks_and_outliers_are_handled() {
    let (cam, model, truth, mut px) = scene(77, 0.5, 0.4);
    for p in px.iter_mut().step_by(3) {
        *p = None;
    }
    px[30] = px[30].map(|p| p + Vector2::new(80.0, -60.0)); // a gross outlier on the nose tip
    let pose = solve_pnp(&cam, &model, &px, &PnpOptions::default()).unwrap();
    assert!(rotation_angle(&pose.rotation, &truth.rotation).to_degrees() < 3.0);
    let few: Vec<Option<Vector2<f64>>> =
        px.iter().enumerate().map(|(i, p)| if i < 44 { None } else { *p }).collect();
    let only_mouth = PnpOptions {
        weights: Some((0..68).map(|i| if i >= 48 { 0.0 } else { 1.0 }).collect()),
        ..PnpOptions::default()
    };
    let e = solve_pnp(&cam, &model, &few, &only_mouth).unwrap_err();
    assert!(matches!(e, ReconError::TooFewPoints { .. }), "{e}");
    let mut nan = px.clone();
    nan[50] = Some(Vector2::new(f64::NAN, 1.0));
    assert!(matches!(
        solve_pnp(&cam, &model, &nan, &PnpOptions::default()),
        Err(ReconError::NonFinite { index: 50, .. })
    ));
    assert!(solve_pnp(&cam, &model[..10], &px, &PnpOptions::default()).is_err());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
    #[test]
    fn random_poses_and_cameras(seed in 0u64..1_000_000) {
        let (cam, model, truth, px) = scene(seed, 0.0, 0.7);
        let pose = solve_pnp(&cam, &model, &px, &PnpOptions::default()).unwrap();
        proptest::prop_assert!(rotation_angle(&pose.rotation, &truth.rotation) < 1e-7);
    }
}

#[test]
fn head_axes_agree_with_fba_fap_table() {
    // FAPs 48, 49, 50 rotate right-handedly about the face frame's x, y, z (fba::FapDef), which is
    // what HeadAngles::rotation composes.
    for (n, axis) in [(48u8, [1.0f32, 0.0, 0.0]), (49, [0.0, 1.0, 0.0]), (50, [0.0, 0.0, 1.0])] {
        assert_eq!(fba::fap_def(n).unwrap().rotation_axis(), Some(axis), "FAP {n}");
    }
    let only = |pitch, yaw, roll| HeadAngles { pitch, yaw, roll }.rotation();
    assert!(
        rotation_angle(&only(0.3, 0.0, 0.0), &Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3)) < 1e-12
    );
    assert!(
        rotation_angle(&only(0.0, 0.3, 0.0), &Rotation3::from_axis_angle(&Vector3::y_axis(), 0.3)) < 1e-12
    );
    assert!(
        rotation_angle(&only(0.0, 0.0, 0.3), &Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3)) < 1e-12
    );
}
