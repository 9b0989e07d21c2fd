//! The subject's proportions from the neutral frame, the personaliser's global and local fit
//! reduced to the 68 landmark points: the head pose with the model's neutral shape, a scale of the
//! model per axis (face width and height) about the landmarks' centre, then each landmark moved
//! across the line of sight onto its tracked position. The per-frame fit measures every FAP from
//! this shape, in FAP units of this face.

// Small fixed-size linear algebra reads clearest with indices.
#![allow(clippy::needless_range_loop)]

use super::basis::{LandmarkBasis, P3};
use super::solve::{transpose, FrameProblem, Pinhole, Pose, Workspace, IDENTITY};
use super::FitOptions;

/// A subject's neutral face.
#[derive(Clone, Debug)]
pub struct Subject {
    /// The landmark model at the subject's proportions.
    pub basis: LandmarkBasis,
    /// The subject's neutral 68 points, model frame.
    pub shape: Vec<P3>,
    /// The scale of the model per axis the global fit found.
    pub scale: P3,
    /// The neutral frame's head pose.
    pub pose: Pose,
    /// The neutral frame's outer eye-corner distance, pixels (the residuals' unit).
    pub scale_px: f64,
    /// The model's outer eye-corner distance, model units.
    pub model_iod: f64,
    /// RMS landmark error of the model at the global fit (pose and scale), eye-corner distances.
    pub rms_global: f64,
    /// RMS landmark error of the subject's shape at the neutral frame.
    pub rms: f64,
}

fn centroid(p: &[P3]) -> P3 {
    let n = p.len() as f64;
    let mut c = [0.0; 3];
    for q in p {
        for k in 0..3 {
            c[k] += q[k] / n;
        }
    }
    c
}

/// A frontal pose that puts the shape's centre on the landmarks' centre at the depth where the
/// eye-corner distances agree.
pub fn initial_pose(shape: &[P3], camera: &Pinhole, observed: &[[f64; 2]]) -> Pose {
    let iod_m = LandmarkBasis::eye_corner_distance(shape).max(1e-9);
    let (a, b) = (observed[36], observed[45]);
    let iod_px = (a[0] - b[0]).hypot(a[1] - b[1]).max(1e-9);
    let z = camera.fx * iod_m / iod_px;
    let n = observed.len() as f64;
    let u = observed.iter().map(|p| p[0]).sum::<f64>() / n;
    let v = observed.iter().map(|p| p[1]).sum::<f64>() / n;
    let c = centroid(shape);
    // the camera point of the centre is (c.x, −c.y, −c.z) + t
    let want = [(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z];
    Pose { r: IDENTITY, t: [want[0] - c[0], want[1] + c[1], want[2] + c[2]] }
}

/// Per landmark: the model-frame move, across the line of sight, that puts it on its tracked
/// position at its present depth.
fn back_projected_offsets(shape: &[P3], pose: &Pose, camera: &Pinhole, observed: &[[f64; 2]]) -> Vec<P3> {
    let rt = transpose(&pose.r);
    shape
        .iter()
        .zip(observed)
        .map(|(m, o)| {
            let x = pose.apply(*m);
            let z = x[2].max(1e-9);
            let want = [(o[0] - camera.cx) * z / camera.fx, (o[1] - camera.cy) * z / camera.fy];
            // camera → model frame: undo C₀ = diag(1, −1, −1), then Rᵀ
            let dc = [want[0] - x[0], -(want[1] - x[1]), 0.0];
            [
                rt[0][0] * dc[0] + rt[0][1] * dc[1],
                rt[1][0] * dc[0] + rt[1][1] * dc[1],
                rt[2][0] * dc[0] + rt[2][1] * dc[1],
            ]
        })
        .collect()
}

/// Fit the subject's neutral face to the neutral frame's `observed` landmarks.
pub fn fit_subject(
    model: &LandmarkBasis,
    camera: &Pinhole,
    observed: &[[f64; 2]],
    opts: &FitOptions,
) -> Subject {
    let (a, b) = (observed[36], observed[45]);
    let scale_px = (a[0] - b[0]).hypot(a[1] - b[1]).max(1e-9);
    let model_iod = LandmarkBasis::eye_corner_distance(&model.neutral).max(1e-12);
    let mut ws = Workspace::default();
    let zero = vec![0.0; model.faps.len()];
    let c0 = centroid(&model.neutral);
    let mut scale = [1.0f64; 3];
    let mut shape = model.neutral.clone();
    let mut pose = initial_pose(&shape, camera, observed);
    let pose_fit = |shape: &[P3], pose: Pose, ws: &mut Workspace| {
        let p = FrameProblem {
            basis: model,
            shape,
            camera,
            observed,
            scale_px,
            model_iod,
            previous: None,
            with_faps: false,
        };
        p.solve(pose, &zero, &FitOptions { max_iterations: 30, ..*opts }, ws)
    };
    // global: pose and a scale per axis
    let mut fit = pose_fit(&shape, pose, &mut ws);
    for _ in 0..4 {
        pose = fit.pose;
        let off = back_projected_offsets(&shape, &pose, camera, observed);
        for axis in 0..2 {
            let (mut num, mut den) = (0.0, 0.0);
            for (s, d) in shape.iter().zip(&off) {
                let x = s[axis] - c0[axis];
                num += x * d[axis];
                den += x * x;
            }
            if den > 0.0 {
                let f = (1.0 + num / den).clamp(0.7, 1.4);
                scale[axis] = (scale[axis] * f).clamp(0.5, 2.0);
            }
        }
        scale[2] = 0.5 * (scale[0] + scale[1]);
        shape = model.neutral.iter().map(|p| [0, 1, 2].map(|k| c0[k] + scale[k] * (p[k] - c0[k]))).collect();
        fit = pose_fit(&shape, pose, &mut ws);
    }
    let rms_global = fit.rms;
    // local: every landmark onto its tracked position
    for _ in 0..2 {
        pose = fit.pose;
        let off = back_projected_offsets(&shape, &pose, camera, observed);
        for (s, d) in shape.iter_mut().zip(&off) {
            for k in 0..3 {
                s[k] += d[k];
            }
        }
        fit = pose_fit(&shape, pose, &mut ws);
    }
    Subject {
        basis: model.scaled(scale),
        shape,
        scale,
        pose: fit.pose,
        scale_px,
        model_iod,
        rms_global,
        rms: fit.rms,
    }
}
