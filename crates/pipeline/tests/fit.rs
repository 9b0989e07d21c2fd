//! The FAP fit against ground truth: a synthetic projection of the canonical face, deformed by the
//! FAP engine with known FAPs, placed by a known head pose and filmed by a known pinhole camera,
//! with the subject's face wider and shorter than the model's, must give back those FAPs and that
//! head rotation; a model without landmark points is refused by name.

use std::path::PathBuf;

use animate::{FaceModel, FapEngine};
use fba::{FapFrame, FAP_COUNT};
use pipeline::avatar::landmark_binding;
use pipeline::fit::{FapFit, Pinhole, FIT_FAPS};
use track::tracker::{Track, TrackFrame};

fn data() -> PathBuf {
    std::env::var_os("MPEG4FACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")))
}

/// A small deterministic generator (no test may depend on a random seed it cannot reproduce).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
    }
}

/// The range a synthetic face uses for FAP `n`: a natural expression, not the standard's extremes.
fn truth_range(n: u8) -> (f32, f32) {
    match n {
        3 => (0.0, 500.0),
        19..=22 => (-100.0, 700.0),
        15 => (-100.0, 100.0),
        31..=36 => (-150.0, 250.0),
        37 | 38 => (-80.0, 120.0),
        _ => (-150.0, 150.0),
    }
}

struct Scene {
    track: Track,
    truth: Vec<Option<FapFrame>>,
}

/// Frame 0 neutral, then `n` frames of smoothly varying FAPs and head motion; frame 5 has no face.
fn scene(model: &FaceModel, engine: &FapEngine, n: usize, subject_scale: [f32; 3]) -> Scene {
    let binding = landmark_binding(model, &data()).unwrap();
    let (w, h) = (640u32, 480u32);
    let cam = Pinhole::nominal(w, h);
    let mut rng = Lcg(17);
    // two random key expressions blended over time: frame-to-frame motion like a real face
    let keys: Vec<[f32; FAP_COUNT + 1]> = (0..4)
        .map(|_| {
            let mut v = [0.0f32; FAP_COUNT + 1];
            for &f in FIT_FAPS {
                let (lo, hi) = truth_range(f);
                v[f as usize] = rng.uniform(lo, hi);
            }
            v
        })
        .collect();
    let iod = {
        let a = binding.points[36].position(&model.mesh, &engine.neutral);
        let b = binding.points[45].position(&model.mesh, &engine.neutral);
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    // the subject: the model scaled about its landmarks' centre, 8 eye-corner distances away
    let lm_neutral: Vec<[f32; 3]> =
        binding.points.iter().map(|b| b.position(&model.mesh, &engine.neutral)).collect();
    let c: [f32; 3] = [0, 1, 2].map(|k| lm_neutral.iter().map(|p| p[k]).sum::<f32>() / 68.0);
    let depth = 8.0 * iod;
    let au = 1e-5f32;
    let mut frames = Vec::new();
    let mut truth = Vec::new();
    let mut pos = Vec::new();
    for k in 0..=n {
        let mut v = [0.0f32; FAP_COUNT + 1];
        if k > 0 {
            let t = k as f32 / n as f32 * 3.0;
            let (i, f) = (t.floor() as usize, t.fract());
            let s = 0.5 - 0.5 * (std::f32::consts::PI * f).cos();
            for &fap in FIT_FAPS {
                v[fap as usize] = keys[i][fap as usize] * (1.0 - s) + keys[(i + 1).min(3)][fap as usize] * s;
            }
            let phase = k as f32 * 0.21;
            v[49] = 0.15 * phase.sin() / au; // yaw
            v[48] = 0.10 * (0.7 * phase).cos() / au - 0.10 / au; // pitch
            v[50] = 0.05 * (1.3 * phase).sin() / au; // roll
        }
        // the expression on the subject's proportions, then the head rotation (FAPs 48–50's order)
        let mut expr = v;
        expr[48..=50].fill(0.0);
        engine.deform_values(&expr, &mut pos);
        let rot = animate::deform::rotation_yxz(v[49] * au, v[48] * au, v[50] * au);
        let lms: Vec<[f32; 2]> = binding
            .points
            .iter()
            .map(|b| {
                let p = b.position(&model.mesh, &pos);
                let p = [0, 1, 2].map(|a| subject_scale[a] * (p[a] - c[a]));
                let p = [0, 1, 2].map(|a| c[a] + rot[a][0] * p[0] + rot[a][1] * p[1] + rot[a][2] * p[2]);
                // the camera looks along −z: camera point (x, −y, depth − z), centred
                let x = [p[0] - c[0] + 0.3 * iod, -(p[1] - c[1]) - 0.2 * iod, depth - (p[2] - c[2])];
                [
                    (cam.cx + cam.fx * x[0] as f64 / x[2] as f64) as f32,
                    (cam.cy + cam.fy * x[1] as f64 / x[2] as f64) as f32,
                ]
            })
            .collect();
        let gap = k == 5;
        frames.push(TrackFrame {
            index: k,
            time: k as f64 / 25.0,
            landmarks: (!gap).then_some(lms),
            irises: None,
            iris_radii: None,
            face_box: None,
            confidence: 1.0,
            mesh: None,
        });
        let mut f = FapFrame::default();
        for (i, x) in v.iter().enumerate().skip(3) {
            if *x != 0.0 || FIT_FAPS.contains(&(i as u8)) || (48..=50).contains(&i) {
                f.set(i as u8, *x);
            }
        }
        truth.push((!gap).then_some(f));
    }
    let track =
        Track { fps: 25.0, width: w, height: h, method: "synthetic".into(), model: "truth".into(), frames };
    Scene { track, truth }
}

#[test]
fn the_fit_recovers_known_faps_and_head_pose_of_a_synthetic_face() {
    let model = FaceModel::canonical(&data()).unwrap();
    let engine = FapEngine::new(&model);
    let fit = FapFit::new(&model, &engine, &data()).unwrap();
    let s = scene(&model, &engine, 60, [1.08, 0.94, 1.0]);
    let r = fit.fit_track(&s.track, Some(0)).unwrap();
    assert_eq!(r.neutral_frame, 0);
    assert!(
        (r.subject.scale[0] - 1.08).abs() < 0.02 && (r.subject.scale[1] - 0.94).abs() < 0.02,
        "{:?}",
        r.subject.scale
    );
    assert!(r.faps.frames[5].present().next().is_none(), "a frame without a face gets no values");
    // per FAP: RMS error over frames against the RMS of the true values
    let mut worst = (0u8, 0.0f64);
    let mut total_err = 0.0;
    let mut total_true = 0.0;
    for &n in fit.basis.faps.iter().chain(&[48u8, 49, 50]) {
        let (mut e2, mut t2, mut m) = (0.0f64, 0.0f64, 0usize);
        for (got, want) in r.faps.frames.iter().zip(&s.truth) {
            let Some(want) = want else { continue };
            let (g, t) = (got.get(n).unwrap_or(0.0) as f64, want.get(n).unwrap_or(0.0) as f64);
            e2 += (g - t).powi(2);
            t2 += t * t;
            m += 1;
        }
        let (e, t) = ((e2 / m as f64).sqrt(), (t2 / m as f64).sqrt());
        total_err += e2;
        total_true += t2;
        let rel = e / t.max(1.0);
        if rel > worst.1 {
            worst = (n, rel);
        }
    }
    let overall = (total_err / total_true).sqrt();
    let rms = r.rms.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
    eprintln!(
        "err/true overall {overall:.4}, worst FAP {} at {:.3}, landmark RMS ≤ {rms:.5} IOD",
        worst.0, worst.1
    );
    assert!(rms < 0.01, "landmark RMS {rms}");
    assert!(overall < 0.03, "err/true {overall}");
    assert!(worst.1 < 0.2, "FAP {} err/true {}", worst.0, worst.1);
}

#[test]
fn a_model_without_landmark_points_is_refused_by_name() {
    let model = FaceModel::candide(&data()).unwrap();
    let engine = FapEngine::new(&model);
    let e = FapFit::new(&model, &engine, &data()).unwrap_err().to_string();
    assert!(e.contains(&model.mesh.name) && e.contains("68") && e.contains("fit"), "{e}");
}
