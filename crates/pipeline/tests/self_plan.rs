//! The self-model's geometry on exact synthetic projections: a face of known 3-D shape (deeper than
//! the landmark model the poses start from) seen by the nominal camera at known head turns. Its
//! frames are chosen as they should be, its depths are triangulated back, and a clip without a
//! frontal frame is refused with a message that says so.

use nalgebra::Vector3;
use pipeline::self_model::{plan_self_model, subject_points, SelfOptions};
use recon::model::FaceModel3d;
use recon::pnp::{HeadAngles, HeadPose};

const W: u32 = 640;
const H: u32 = 480;

/// The landmark model with its depth 1.3× (about the eye line) and its nose 4 mm longer.
fn subject() -> Vec<Vector3<f64>> {
    FaceModel3d::default_face()
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let nose = if (27..36).contains(&i) { 4.0 } else { 0.0 };
            Vector3::new(p.x, p.y, 1.3 * p.z + nose)
        })
        .collect()
}

fn frame(shape: &[Vector3<f64>], yaw_deg: f64) -> Option<Vec<[f32; 2]>> {
    let cam = recon::nominal_camera(W, H).unwrap();
    let pose = HeadPose::from_angles(
        &HeadAngles { pitch: 0.0, yaw: yaw_deg.to_radians(), roll: 0.0 },
        Vector3::new(5.0, -10.0, 650.0),
    );
    Some(
        shape
            .iter()
            .map(|p| cam.project(&pose.apply(p)).map(|q| [q.x as f32, q.y as f32]).unwrap())
            .collect(),
    )
}

#[test]
fn turned_frames_are_chosen_and_give_the_depth_back() {
    let s = subject();
    let yaws = [-30.0, -14.0, -5.0, 0.0, 3.0, 18.0, 30.0, 60.0];
    let frames: Vec<Option<Vec<[f32; 2]>>> = yaws.iter().map(|&y| frame(&s, y)).collect();
    let plan = plan_self_model(&frames, W, H, None, 1).unwrap();
    assert_eq!(plan.frontal, 3, "the most frontal frame");
    // one frame per side, the nearest to 30°, never the 60° one
    let mut turned = plan.turned.clone();
    turned.sort();
    assert_eq!(turned, vec![0, 6]);
    let (pts, _) = subject_points(&plan, &frames, SelfOptions::default().rounds).unwrap();
    assert!(pts.depth_measured[17..].iter().all(|m| *m) && !pts.depth_measured[..17].iter().any(|m| *m));
    // the measured points against the true shape after a similarity
    let idx: Vec<usize> = (17..68).collect();
    let got: Vec<Vector3<f64>> = idx
        .iter()
        .map(|&i| Vector3::new(pts.ibug68[i][0] as f64, pts.ibug68[i][1] as f64, pts.ibug68[i][2] as f64))
        .collect();
    let want: Vec<Vector3<f64>> = idx.iter().map(|&i| s[i]).collect();
    let fit = recon::fit_similarity(&got, &want, None).unwrap().transform;
    let rms = (got.iter().zip(&want).map(|(g, w)| (fit.apply(g) - w).norm_squared()).sum::<f64>()
        / got.len() as f64)
        .sqrt();
    // and the depth alone, against what the frontal frame on the landmark model would say
    let depth_rms = (got.iter().zip(&want).map(|(g, w)| (fit.apply(g).z - w.z).powi(2)).sum::<f64>()
        / got.len() as f64)
        .sqrt();
    let model = FaceModel3d::default_face().points;
    let prior = (idx.iter().map(|&i| (model[i].z - s[i].z).powi(2)).sum::<f64>() / idx.len() as f64).sqrt();
    eprintln!("RMS {rms:.3} mm, depth {depth_rms:.3} mm, the landmark model's depth error {prior:.2} mm");
    assert!(rms < 0.5 && depth_rms < 0.1 * prior, "{rms} {depth_rms} {prior}");
}

#[test]
fn a_still_head_has_no_measured_depth() {
    let s = subject();
    let frames: Vec<Option<Vec<[f32; 2]>>> = [0.0, 2.0, -3.0].iter().map(|&y| frame(&s, y)).collect();
    let plan = plan_self_model(&frames, W, H, Some(1), 2).unwrap();
    assert_eq!(plan.frontal, 1, "the given neutral frame, frontal enough");
    assert!(plan.turned.is_empty());
    let (pts, _) = subject_points(&plan, &frames, SelfOptions::default().rounds).unwrap();
    assert!(!pts.depth_measured.iter().any(|m| *m));
}

#[test]
fn a_clip_without_a_frontal_frame_is_refused_by_name() {
    let s = subject();
    let frames: Vec<Option<Vec<[f32; 2]>>> = vec![None, frame(&s, 30.0), frame(&s, 40.0)];
    let e = plan_self_model(&frames, W, H, None, 2).unwrap_err().to_string();
    assert!(e.contains("no frame shows the face frontal") && e.contains("frame, 1,"), "{e}");
    assert!(plan_self_model(&[None, None], W, H, None, 2)
        .unwrap_err()
        .to_string()
        .contains("no frame has a face"));
}
