use super::*;
use crate::camera::{Camera, Intrinsics};
use crate::model::{is_subject_left, FaceModel3d, IBUG_MIRROR};
use crate::pnp::{self, HeadPose, PnpOptions};
use crate::synthetic::{self, Rng};

fn default_neutral() -> NeutralFace {
    let model = FaceModel3d::default_face().points;
    let pts = feature_points(&model, eye_centres(&model)).unwrap();
    NeutralFace::from_face_frame(pts).unwrap()
}

/// Random values for the 44 observable FAPs, within a plausible range (about a quarter of the
/// standard's default range); unidirectional ones positive.
fn random_faps(rng: &mut Rng) -> FapFrame {
    let mut f = FapFrame::default();
    for def in fba::fap::paper_faps() {
        let n = def.number;
        if UNOBSERVABLE_FAPS.contains(&n) || (48..=50).contains(&n) {
            continue;
        }
        let m = def.max_abs().unwrap_or(600.0) as f64 * 0.25;
        let v = if def.bidirectional == Some(false) { rng.uniform(0.0, m) } else { rng.uniform(-m, m) };
        f.set(n, v as f32);
    }
    f
}

fn group_of(n: u8) -> u8 {
    fba::fap_def(n).map_or(0, |d| d.group)
}

#[test]
fn mapping_sides_agree_with_the_standard() {
    for (point, source) in IBUG_TO_FDP.iter() {
        let info = point.info().unwrap_or_else(|| panic!("{point} is not an FDP point"));
        if let FdpSource::Landmarks(ix) = source {
            for &i in ix.iter() {
                match info.side {
                    fba::Side::Left => assert!(is_subject_left(i), "{point} ← {i}"),
                    fba::Side::Right => assert!(is_subject_left(IBUG_MIRROR[i]), "{point} ← {i}"),
                    fba::Side::Middle => assert_eq!(IBUG_MIRROR[i], i, "{point} ← {i}"),
                }
            }
        }
    }
    // Mirror partners map to mirrored landmarks.
    for (point, source) in IBUG_TO_FDP.iter() {
        if let (Some(partner), FdpSource::Landmarks(ix)) = (point.partner(), source) {
            let Some((_, FdpSource::Landmarks(px))) = IBUG_TO_FDP.iter().find(|(p, _)| *p == partner) else {
                continue;
            };
            // 8.9/8.10 pair with each other; their landmarks mirror.
            let mirrored: Vec<usize> = ix.iter().map(|&i| IBUG_MIRROR[i]).collect();
            let mut a = mirrored.clone();
            let mut b = px.to_vec();
            a.sort();
            b.sort();
            assert_eq!(a, b, "{point} ↔ {partner}");
        }
    }
    let observable = fba::fap::paper_faps().filter(|d| !UNOBSERVABLE_FAPS.contains(&d.number)).count();
    assert_eq!(fba::fap::paper_faps().count(), 51);
    assert_eq!(observable, 44);
}

#[test]
fn default_neutral_has_plausible_fapus() {
    let n = default_neutral();
    let es0 = n.fapu.es * 1024.0;
    let mw0 = n.fapu.mw * 1024.0;
    assert!((55.0..80.0).contains(&es0), "ES0 = {es0}");
    assert!((40.0..65.0).contains(&mw0), "MW0 = {mw0}");
    assert!(n.fapu.mns > 0.0 && n.fapu.ens > 0.0 && n.fapu.irisd > 0.0);
}

#[test]
fn known_faps_under_known_poses_are_recovered_exactly() {
    let neutral = default_neutral();
    let mut rng = Rng::seeded(42);
    for _ in 0..50 {
        let faps = random_faps(&mut rng);
        let angles = pnp::HeadAngles {
            pitch: rng.uniform(-0.4, 0.4),
            yaw: rng.uniform(-0.5, 0.5),
            roll: rng.uniform(-0.3, 0.3),
        };
        let pose = HeadPose::from_angles(&angles, Vector3::new(rng.uniform(-50.0, 50.0), 20.0, 700.0));
        let moved = synthesize(&neutral, &faps);
        let observed = pose_points(&moved, &pose.rotation, &pose.translation);
        let got = extract_faps(&neutral, &observed).unwrap();
        for (n, v) in faps.present() {
            let g = got.get(n).unwrap_or_else(|| panic!("FAP {n} not extracted"));
            assert!((g - v).abs() <= 1e-6 * v.abs().max(1.0) + 1e-3, "FAP {n}: {g} vs {v}");
        }
        let au = angles.to_au();
        for (k, n) in [48u8, 49, 50].into_iter().enumerate() {
            assert!(
                (got.get(n).unwrap() as f64 - au[k]).abs() < 1e-6 * au[k].abs().max(1.0) + 1e-2,
                "FAP {n}"
            );
        }
        for n in UNOBSERVABLE_FAPS {
            assert_eq!(got.get(n), None);
        }
    }
}

#[test]
fn neutral_from_camera_frame_is_pose_free() {
    let neutral = default_neutral();
    let pose = HeadPose::from_angles(
        &pnp::HeadAngles { pitch: 0.2, yaw: -0.3, roll: 0.1 },
        Vector3::new(5.0, -10.0, 650.0),
    );
    let observed = pose_points(&neutral.points, &pose.rotation, &pose.translation);
    let back = NeutralFace::from_camera_frame(&observed, &neutral.points).unwrap();
    for (k, v) in &neutral.points {
        assert!((back.points[k] - v).norm() < 1e-9, "{k}");
    }
    let f = extract_faps(&back, &observed).unwrap();
    assert!(
        f.present().filter(|(n, _)| !(48..=50).contains(n)).all(|(_, v)| v.abs() < 1e-2),
        "neutral frame gives zero FAPs"
    );
    assert!((f.get(49).unwrap() + 30000.0).abs() < 1.0, "yaw −0.3 rad = −30000 AU: {:?}", f.get(49));
}

/// Mean absolute FAP error per FAP group (in FAP units; AU for groups 3's eyeballs and 7) for noisy
/// stereo views (`cargo test -p recon fap_error -- --nocapture` prints the table in the crate docs).
fn fap_errors(sigma_px: f64, trials: u64, mono: bool) -> BTreeMap<u8, f64> {
    let neutral_model = FaceModel3d::default_face().points;
    let neutral = default_neutral();
    let neutral_lm = NeutralFace::from_face_landmarks(&neutral_model, None).unwrap();
    let mut rng = Rng::seeded(7);
    let mut sums: BTreeMap<u8, (f64, usize)> = BTreeMap::new();
    for _ in 0..trials {
        let left = Camera::new(Intrinsics::new(1000.0, 1000.0, 320.0, 240.0));
        let right = Camera::new(Intrinsics::new(1000.0, 1000.0, 320.0, 240.0))
            .with_pose(Rotation3::from_axis_angle(&Vector3::y_axis(), -0.15), Vector3::new(-120.0, 0.0, 0.0));
        let faps = random_faps(&mut rng);
        let angles = pnp::HeadAngles {
            pitch: rng.uniform(-0.3, 0.3),
            yaw: rng.uniform(-0.3, 0.3),
            roll: rng.uniform(-0.2, 0.2),
        };
        let pose = HeadPose::from_angles(&angles, Vector3::new(rng.uniform(-20.0, 20.0), 0.0, 600.0));
        // Ground-truth landmarks: feature points moved by the FAPs, other landmarks neutral.
        let moved = synthesize(&neutral, &faps);
        let mut landmarks = neutral_model.clone();
        let (mut li, mut ri) = eye_centres(&neutral_model).unwrap();
        for (point, source) in IBUG_TO_FDP.iter() {
            let delta = moved[point] - neutral.points[point];
            match source {
                FdpSource::Landmarks(ix) => {
                    for &i in ix.iter() {
                        landmarks[i] = neutral_model[i] + delta;
                    }
                }
                FdpSource::LeftIris => li += delta,
                FdpSource::RightIris => ri += delta,
            }
        }
        landmarks.push(li);
        landmarks.push(ri);
        let world: Vec<Vector3<f64>> = landmarks.iter().map(|p| pose.apply(p)).collect();
        let pl = synthetic::observe(&left, &world, sigma_px, &mut rng).unwrap();
        let pr = synthetic::observe(&right, &world, sigma_px, &mut rng).unwrap();
        let pts: Vec<Vector3<f64>> = if mono {
            // One view: PnP against the neutral landmarks, then each ray lifted to the neutral depth.
            let px: Vec<Option<nalgebra::Vector2<f64>>> = pl.iter().map(|p| Some(*p)).collect();
            let mut model = neutral_model.clone();
            let (l0, r0) = eye_centres(&neutral_model).unwrap();
            model.push(l0);
            model.push(r0);
            let mut w = pnp::rigid_weights().to_vec();
            w.extend([0.0, 0.0]);
            let est =
                pnp::solve_pnp(&left, &model, &px, &PnpOptions { weights: Some(w), ..PnpOptions::default() })
                    .unwrap();
            pnp::lift_single_view(&left, &est, &model, &px).into_iter().map(|p| p.unwrap()).collect()
        } else {
            let pts = crate::two_view::triangulate_pixels(&left, &right, &pl, &pr, 3).unwrap();
            pts.into_iter().map(|p| p.unwrap()).collect()
        };
        let got = extract_faps_from_landmarks(&neutral_lm, &pts[..68], Some((pts[68], pts[69]))).unwrap();
        let au = angles.to_au();
        for (n, g) in got.present() {
            let truth =
                if (48..=50).contains(&n) { au[(n - 48) as usize] as f32 } else { faps.get(n).unwrap() };
            let key = match n {
                23..=26 => 33,
                14 | 16 | 17 => 22,
                _ => group_of(n),
            };
            let e = sums.entry(key).or_default();
            e.0 += (g - truth).abs() as f64;
            e.1 += 1;
        }
    }
    sums.into_iter().map(|(g, (s, c))| (g, s / c as f64)).collect()
}

#[test]
fn fap_error_of_noisy_stereo_stays_within_measured_bounds() {
    // (group, bound at 0.5 px, bound at 1 px), about 2× the measured errors. Group 2 without its
    // depth FAPs, which are "22" (thrust_jaw, push_b_lip, push_t_lip); "33" = eyeball rotations (AU);
    // 7 = head rotation (AU). Other groups in FAPU.
    let bounds: [(u8, f64, f64); 7] = [
        (2, 52.0, 104.0),
        (22, 200.0, 370.0),
        (3, 86.0, 172.0),
        (33, 5600.0, 11200.0),
        (4, 13.0, 26.0),
        (7, 750.0, 1500.0),
        (8, 80.0, 128.0),
    ];
    for (k, sigma) in [0.5, 1.0].into_iter().enumerate() {
        let errs = fap_errors(sigma, 30, false);
        let row: Vec<String> = errs.iter().map(|(g, e)| format!("group {g}: {e:.1}")).collect();
        println!("stereo FAP mean abs error, σ = {sigma} px: {}", row.join(", "));
        for (g, e) in &errs {
            let (_, b05, b1) = bounds.iter().find(|b| b.0 == *g).copied().unwrap_or((0, 0.0, 0.0));
            let bound = if k == 0 { b05 } else { b1 };
            assert!(*e < bound, "group {g} at σ {sigma}: {e} ≥ {bound}");
        }
    }
}

#[test]
fn fap_error_of_noisy_single_view_stays_within_measured_bounds() {
    // As above for one calibrated view (PnP + neutral depth). Depth FAPs (group "22") are not
    // observable from one view: their error is their own size.
    let bounds: [(u8, f64, f64); 7] = [
        (2, 50.0, 70.0),
        (22, 250.0, 250.0),
        (3, 64.0, 124.0),
        (33, 4700.0, 8900.0),
        (4, 16.0, 22.0),
        (7, 240.0, 470.0),
        (8, 74.0, 91.0),
    ];
    for (k, sigma) in [0.5, 1.0].into_iter().enumerate() {
        let errs = fap_errors(sigma, 30, true);
        let row: Vec<String> = errs.iter().map(|(g, e)| format!("group {g}: {e:.1}")).collect();
        println!("single-view FAP mean abs error, σ = {sigma} px: {}", row.join(", "));
        for (g, e) in &errs {
            let (_, b05, b1) = bounds.iter().find(|b| b.0 == *g).copied().unwrap_or((0, 0.0, 0.0));
            let bound = if k == 0 { b05 } else { b1 };
            assert!(*e < bound, "group {g} at σ {sigma}: {e} ≥ {bound}");
        }
    }
}
