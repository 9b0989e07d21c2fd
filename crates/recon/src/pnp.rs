//! Head pose from one calibrated view: perspective-n-point of the 68 tracked landmarks against a 3-D
//! landmark model ([`crate::model::FaceModel3d`]). A DLT (linear, ≥ 6 non-coplanar points) gives the
//! first pose; Levenberg–Marquardt on the weighted reprojection error (6 parameters: a rotation vector
//! applied on the left and the translation, analytic Jacobian, Huber-robust reweighting) refines it.
//! The weights favour the rigid landmarks (eye corners, nose) over the mouth and jaw, which move with
//! expression ([`rigid_weights`]).
//!
//! The pose maps the model (MPEG-4 face frame: x to the subject's left, y up, z towards the viewer)
//! into the camera frame (x right, y down, z forward). [`HeadPose::angles`] expresses it as the
//! MPEG-4 head rotation FAPs 48–50 relative to a face looking straight into the camera:
//! R = C · R_y(yaw) · R_x(pitch) · R_z(roll) with C = diag(1, −1, −1); all three are right-hand
//! rotations about the face frame's axes, so positive pitch = head down (nod), positive yaw = turn
//! to the subject's left, positive roll = tilt to the subject's right, as in ISO/IEC 14496-2.

use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector2, Vector3};

use crate::camera::Camera;
use crate::error::{ReconError, Result};

/// The default PnP weight of each iBUG landmark: 1 for the rigid eye corners and nose, ½ for the
/// eyelids, brows and the upper face contour, 0.2 for the lower jaw contour and 0.1 for the mouth.
pub fn rigid_weights() -> [f64; 68] {
    let mut w = [0.0; 68];
    for (i, wi) in w.iter_mut().enumerate() {
        *wi = match i {
            0..=3 | 13..=16 => 0.5,
            4..=12 => 0.2,
            17..=26 => 0.5,
            27..=35 => 1.0,
            36 | 39 | 42 | 45 => 1.0,
            36..=47 => 0.5,
            _ => 0.1,
        };
    }
    w
}

/// A head pose: model → camera rotation and translation (model units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadPose {
    pub rotation: Rotation3<f64>,
    pub translation: Vector3<f64>,
    /// Weighted RMS reprojection error in pixels (approximate: normalised error × fx).
    pub rms_px: f64,
}

/// Head rotation relative to a frontal view, in radians (signs as FAPs 48–50).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadAngles {
    pub pitch: f64,
    pub yaw: f64,
    pub roll: f64,
}

impl HeadAngles {
    /// FAP 48, 49, 50 values in angle units (1e-5 rad).
    pub fn to_au(&self) -> [f64; 3] {
        [self.pitch / 1e-5, self.yaw / 1e-5, self.roll / 1e-5]
    }

    /// The face-frame head rotation R_y(yaw) R_x(pitch) R_z(roll).
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), self.yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.pitch)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), self.roll)
    }

    /// Decompose a face-frame head rotation (inverse of [`HeadAngles::rotation`]).
    pub fn from_rotation(r: &Rotation3<f64>) -> HeadAngles {
        let m = r.matrix();
        let pitch = (-m[(1, 2)]).clamp(-1.0, 1.0).asin();
        HeadAngles { pitch, yaw: m[(0, 2)].atan2(m[(2, 2)]), roll: m[(1, 0)].atan2(m[(1, 1)]) }
    }
}

/// The rotation taking the face frame to the camera frame of a face looking into the camera.
pub fn frontal() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0))
}

impl HeadPose {
    /// The head rotation as FAP 48–50 angles (see the module docs).
    pub fn angles(&self) -> HeadAngles {
        HeadAngles::from_rotation(&(frontal().inverse() * self.rotation))
    }

    /// The pose of a head at `angles` with the model origin at `translation` (camera frame).
    pub fn from_angles(angles: &HeadAngles, translation: Vector3<f64>) -> HeadPose {
        HeadPose { rotation: frontal() * angles.rotation(), translation, rms_px: 0.0 }
    }

    /// A model point in the camera frame.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }
}

/// PnP settings.
#[derive(Clone, Debug)]
pub struct PnpOptions {
    /// Per-point weights (≥ 0); `None` = [`rigid_weights`] for 68 points, else all 1.
    pub weights: Option<Vec<f64>>,
    /// LM iterations.
    pub iterations: usize,
    /// Huber threshold in pixels for the robust reweighting (0 = plain least squares).
    pub huber_px: f64,
    /// A starting pose (e.g. the previous frame's); `None` = DLT.
    pub initial: Option<HeadPose>,
}

impl Default for PnpOptions {
    fn default() -> Self {
        PnpOptions { weights: None, iterations: 30, huber_px: 3.0, initial: None }
    }
}

const WHAT: &str = "head pose (PnP)";

/// Pose of the model seen at `pixels` (one per model point; `None` = not observed) by `camera`.
pub fn solve_pnp(
    camera: &Camera,
    model: &[Vector3<f64>],
    pixels: &[Option<Vector2<f64>>],
    opts: &PnpOptions,
) -> Result<HeadPose> {
    if model.len() != pixels.len() {
        return Err(ReconError::LengthMismatch { what: WHAT, a: model.len(), b: pixels.len() });
    }
    let default_w;
    let weights: &[f64] = match &opts.weights {
        Some(w) => {
            if w.len() != model.len() {
                return Err(ReconError::LengthMismatch { what: WHAT, a: model.len(), b: w.len() });
            }
            w
        }
        None if model.len() == 68 => {
            default_w = rigid_weights();
            &default_w
        }
        None => {
            default_w = [1.0; 68];
            if model.len() > 68 {
                return Err(ReconError::Failed {
                    what: WHAT,
                    reason: "give weights for more than 68 points".into(),
                });
            }
            &default_w[..model.len()]
        }
    };
    let mut obj = Vec::new();
    let mut img = Vec::new();
    let mut w = Vec::new();
    for (i, (p, m)) in model.iter().zip(pixels).enumerate() {
        let Some(m) = m else { continue };
        if !(p.iter().all(|v| v.is_finite()) && m.x.is_finite() && m.y.is_finite() && weights[i].is_finite())
        {
            return Err(ReconError::NonFinite { what: WHAT, index: i });
        }
        if weights[i] <= 0.0 {
            continue;
        }
        let n = camera.normalise(*m).ok_or_else(|| ReconError::Failed {
            what: WHAT,
            reason: format!("landmark {i} cannot be undistorted"),
        })?;
        obj.push(*p);
        img.push(n);
        w.push(weights[i]);
    }
    if obj.len() < 6 {
        return Err(ReconError::TooFewPoints { what: WHAT, needed: 6, got: obj.len() });
    }
    let init = match opts.initial {
        Some(p) => p,
        None => dlt(&obj, &img).unwrap_or_else(|| fallback_frontal(&obj, &img)),
    };
    let scale = camera.intrinsics.fx;
    let pose = refine_lm(&init, &obj, &img, &w, opts.iterations, opts.huber_px / scale);
    let sse: f64 = obj
        .iter()
        .zip(&img)
        .zip(&w)
        .map(|((p, n), wi)| {
            let c = pose.apply(p);
            wi * (Vector2::new(c.x / c.z, c.y / c.z) - n).norm_squared()
        })
        .sum();
    let total: f64 = w.iter().sum();
    let in_front = obj.iter().all(|p| pose.apply(p).z > 0.0);
    if !in_front || !pose.translation.iter().all(|v| v.is_finite()) {
        return Err(ReconError::Failed {
            what: WHAT,
            reason: "no pose puts the face in front of the camera".into(),
        });
    }
    Ok(HeadPose { rms_px: (sse / total).sqrt() * scale, ..pose })
}

/// Linear pose by the DLT on normalised coordinates: x ~ [R | t] X solved as a 12-vector, then
/// R projected onto the rotations. `None` for coplanar or otherwise degenerate points.
pub fn dlt(obj: &[Vector3<f64>], img: &[Vector2<f64>]) -> Option<HeadPose> {
    let n = obj.len();
    if n < 6 {
        return None;
    }
    let c = obj.iter().sum::<Vector3<f64>>() / n as f64;
    let mean = obj.iter().map(|p| (p - c).norm()).sum::<f64>() / n as f64;
    if mean <= 0.0 {
        return None;
    }
    let s = 3f64.sqrt() / mean;
    // Normal equations AᵀA of the 2n × 12 DLT system, accumulated without forming A.
    let mut ata = SMatrix::<f64, 12, 12>::zeros();
    for (o, m) in obj.iter().zip(img) {
        let q = (o - c) * s;
        let x = [q.x, q.y, q.z, 1.0];
        for (which, coord) in [(0usize, m.x), (1usize, m.y)] {
            let mut row = SVector::<f64, 12>::zeros();
            for k in 0..4 {
                row[which * 4 + k] = x[k];
                row[8 + k] = -coord * x[k];
            }
            ata += row * row.transpose();
        }
    }
    let eig = ata.symmetric_eigen();
    let mut order: Vec<usize> = (0..12).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
    let last = order[11];
    // Eigenvalues are squared singular values.
    if eig.eigenvalues[order[10]].max(0.0).sqrt() < 1e-9 * eig.eigenvalues[order[0]].max(0.0).sqrt() {
        return None;
    }
    let v: Vec<f64> = (0..12).map(|j| eig.eigenvectors[(j, last)]).collect();
    let p = SMatrix::<f64, 3, 4>::from_row_slice(&v);
    let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let svd3 = m.svd(true, true);
    let (u, v_t) = (svd3.u?, svd3.v_t?);
    let mut lambda = svd3.singular_values.sum() / 3.0;
    let mut r = u * v_t;
    let mut pcol: Vector3<f64> = p.column(3).into_owned();
    if r.determinant() < 0.0 {
        r = -r;
        lambda = -lambda;
    }
    pcol /= lambda;
    // Pose in normalised-point coordinates: x ~ R (s (X − c)) + pcol  ⇒  R X + (pcol − s R c) with scale s.
    let t = pcol / s - r * c;
    let mut rot = Rotation3::from_matrix_unchecked(r);
    // Depth sign: the centroid must be in front.
    if (rot * c + t).z < 0.0 {
        // The twin solution −P: flip R's sign is not a rotation; reject.
        return None;
    }
    if !t.iter().all(|v| v.is_finite()) {
        return None;
    }
    rot.renormalize();
    Some(HeadPose { rotation: rot, translation: t, rms_px: 0.0 })
}

/// A frontal pose at the depth that matches the spread of the points (used when the DLT fails).
fn fallback_frontal(obj: &[Vector3<f64>], img: &[Vector2<f64>]) -> HeadPose {
    let n = obj.len() as f64;
    let c3 = obj.iter().sum::<Vector3<f64>>() / n;
    let c2 = img.iter().sum::<Vector2<f64>>() / n;
    let spread3 = obj.iter().map(|p| ((p - c3).x.powi(2) + (p - c3).y.powi(2)).sqrt()).sum::<f64>() / n;
    let spread2 = img.iter().map(|p| (p - c2).norm()).sum::<f64>() / n;
    let z = if spread2 > 0.0 { spread3 / spread2 } else { 1000.0 };
    let rot = frontal();
    let t = Vector3::new(c2.x * z, c2.y * z, z) - rot * c3;
    HeadPose { rotation: rot, translation: t, rms_px: 0.0 }
}

/// Levenberg–Marquardt on the weighted, Huber-reweighted reprojection error (normalised units).
fn refine_lm(
    init: &HeadPose,
    obj: &[Vector3<f64>],
    img: &[Vector2<f64>],
    w: &[f64],
    iterations: usize,
    huber: f64,
) -> HeadPose {
    let robust = |r2: f64| -> f64 {
        if huber <= 0.0 {
            return 1.0;
        }
        let r = r2.sqrt();
        if r <= huber {
            1.0
        } else {
            huber / r
        }
    };
    let cost = |pose: &HeadPose| -> f64 {
        let mut c = 0.0;
        for ((p, m), wi) in obj.iter().zip(img).zip(w) {
            let x = pose.apply(p);
            if x.z <= 1e-9 {
                return f64::INFINITY;
            }
            let r2 = (Vector2::new(x.x / x.z, x.y / x.z) - m).norm_squared();
            // Huber loss.
            let r = r2.sqrt();
            c += wi * if huber <= 0.0 || r <= huber { r2 } else { 2.0 * huber * r - huber * huber };
        }
        c
    };
    let mut pose = *init;
    let mut c = cost(&pose);
    let mut lambda = 1e-3;
    for _ in 0..iterations {
        let mut jtj = SMatrix::<f64, 6, 6>::zeros();
        let mut jtr = SVector::<f64, 6>::zeros();
        for ((p, m), wi) in obj.iter().zip(img).zip(w) {
            let rp = pose.rotation * p;
            let x = rp + pose.translation;
            if x.z <= 1e-9 {
                continue;
            }
            let iz = 1.0 / x.z;
            let (u, v) = (x.x * iz, x.y * iz);
            let r = Vector2::new(u - m.x, v - m.y);
            let wr = wi * robust(r.norm_squared());
            // d(u, v)/dX
            let du = Vector3::new(iz, 0.0, -u * iz);
            let dv = Vector3::new(0.0, iz, -v * iz);
            // dX/dδ = −[R p]×, dX/dt = I.
            let skew_rp = crate::two_view::skew(&rp);
            for (d, res) in [(du, r.x), (dv, r.y)] {
                let jr = -(d.transpose() * skew_rp);
                let j = SVector::<f64, 6>::new(jr[0], jr[1], jr[2], d.x, d.y, d.z);
                jtj += j * j.transpose() * wr;
                jtr += j * (res * wr);
            }
        }
        let mut accepted = false;
        for _ in 0..8 {
            let mut a = jtj;
            for k in 0..6 {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|ch| ch.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let cand = HeadPose {
                rotation: Rotation3::new(Vector3::new(-step[0], -step[1], -step[2])) * pose.rotation,
                translation: pose.translation - Vector3::new(step[3], step[4], step[5]),
                rms_px: 0.0,
            };
            let cc = cost(&cand);
            if cc < c {
                let small = c - cc <= 1e-15 * c.max(1e-300);
                pose = cand;
                c = cc;
                lambda = (lambda * 0.2).max(1e-12);
                accepted = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    pose
}

#[cfg(test)]
mod tests;

/// 3-D points for one calibrated view given the head pose: each observed pixel's ray cut by the
/// plane through the posed model point (`model`, face frame) parallel to the face's x–y plane, i.e.
/// motion is assumed to be within the face plane (true of all FAPs but the depth ones: thrust_jaw,
/// push_b_lip, push_t_lip, which one view cannot observe). Where the ray grazes that plane (the face
/// seen edge-on) the point on the ray closest to the model point is used. Camera frame; `None`
/// where a landmark is missing or cannot be undistorted.
pub fn lift_single_view(
    camera: &Camera,
    pose: &HeadPose,
    model: &[Vector3<f64>],
    pixels: &[Option<Vector2<f64>>],
) -> Vec<Option<Vector3<f64>>> {
    let normal = pose.rotation * Vector3::z();
    model
        .iter()
        .zip(pixels)
        .map(|(p, px)| {
            let n = camera.normalise((*px)?)?;
            let ray = Vector3::new(n.x, n.y, 1.0).normalize();
            let q = pose.apply(p);
            let cos = ray.dot(&normal);
            let depth = if cos.abs() > 0.2 { q.dot(&normal) / cos } else { q.dot(&ray) };
            (depth > 0.0).then_some(ray * depth)
        })
        .collect()
}
