//! One frame of the fit: the head pose (rotation and translation) and the FAP values that make the
//! deformed landmark points project onto the tracked landmarks, by Levenberg–Marquardt on the
//! landmark basis, with the FAPs kept in their ranges, a prior toward neutral and a pull toward
//! the previous frame's values.

// Small fixed-size linear algebra reads clearest with indices.
#![allow(clippy::needless_range_loop)]

use super::basis::{LandmarkBasis, P3};
use super::FitOptions;

/// A pinhole camera looking along −z of the model frame at the frontal pose (image x right, y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Focal length in x, pixels.
    pub fx: f64,
    /// Focal length in y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Pinhole {
    /// The nominal camera of a `width × height` video: focal length = the width, principal point at
    /// the centre.
    pub fn nominal(width: u32, height: u32) -> Pinhole {
        let w = width.max(1) as f64;
        let h = height.max(1) as f64;
        Pinhole { fx: w, fy: w, cx: (w - 1.0) / 2.0, cy: (h - 1.0) / 2.0 }
    }
}

/// A 3 × 3 rotation, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// The head pose: a model point `m` is at `C₀ (R m) + t` in the camera frame, with
/// `C₀ = diag(1, −1, −1)` turning the model frame (y up, z toward the viewer) into the camera's
/// (y down, z forward).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The head's rotation in the model frame.
    pub r: Mat3,
    /// Translation, camera frame, model units.
    pub t: P3,
}

/// The identity rotation.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// `a · b`.
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    o
}

/// `aᵀ`.
pub fn transpose(a: &Mat3) -> Mat3 {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = a[j][i];
        }
    }
    o
}

fn mat_vec(a: &Mat3, v: P3) -> P3 {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// The rotation by the vector `w` (axis × angle, Rodrigues).
pub fn exp_so3(w: P3) -> Mat3 {
    let th = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if th < 1e-12 {
        return [[1.0, -w[2], w[1]], [w[2], 1.0, -w[0]], [-w[1], w[0], 1.0]];
    }
    let k = [w[0] / th, w[1] / th, w[2] / th];
    let (s, c) = th.sin_cos();
    let v = 1.0 - c;
    [
        [c + k[0] * k[0] * v, k[0] * k[1] * v - k[2] * s, k[0] * k[2] * v + k[1] * s],
        [k[1] * k[0] * v + k[2] * s, c + k[1] * k[1] * v, k[1] * k[2] * v - k[0] * s],
        [k[2] * k[0] * v - k[1] * s, k[2] * k[1] * v + k[0] * s, c + k[2] * k[2] * v],
    ]
}

/// `(yaw, pitch, roll)` of `R = R_y(yaw) R_x(pitch) R_z(roll)`, the order of the head FAPs 48–50
/// ([`animate::deform::rotation_yxz`]).
pub fn yaw_pitch_roll(r: &Mat3) -> (f64, f64, f64) {
    let pitch = (-r[1][2]).clamp(-1.0, 1.0).asin();
    let yaw = r[0][2].atan2(r[2][2]);
    let roll = r[1][0].atan2(r[1][1]);
    (yaw, pitch, roll)
}

impl Pose {
    /// The camera-frame position of model point `m`.
    pub fn apply(&self, m: P3) -> P3 {
        let p = mat_vec(&self.r, m);
        [p[0] + self.t[0], -p[1] + self.t[1], -p[2] + self.t[2]]
    }
}

impl Pinhole {
    /// The pixel of camera-frame point `x`; `None` behind the camera.
    pub fn project(&self, x: P3) -> Option<[f64; 2]> {
        (x[2] > 1e-9).then(|| [self.cx + self.fx * x[0] / x[2], self.cy + self.fy * x[1] / x[2]])
    }
}

/// What the solver works in, allocated once.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    points: Vec<P3>,
    jtj: Vec<f64>,
    jtr: Vec<f64>,
    a: Vec<f64>,
    step: Vec<f64>,
    theta: Vec<f64>,
    rows: Vec<f64>,
    cols: Vec<usize>,
}

/// One frame's observation and its terms.
pub struct FrameProblem<'a> {
    /// The landmark model (with the subject's proportions).
    pub basis: &'a LandmarkBasis,
    /// The subject's neutral shape.
    pub shape: &'a [P3],
    /// The camera.
    pub camera: &'a Pinhole,
    /// The 68 tracked landmarks, pixels.
    pub observed: &'a [[f64; 2]],
    /// Pixels per unit of residual (the neutral frame's outer eye-corner distance).
    pub scale_px: f64,
    /// The model's outer eye-corner distance, model units, for the FAP terms.
    pub model_iod: f64,
    /// The previous frame's FAP values (the temporal term), if it had a face.
    pub previous: Option<&'a [f64]>,
    /// Fit the FAPs too (`false`: the pose alone, FAPs held).
    pub with_faps: bool,
}

/// The result of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameFit {
    /// The head pose.
    pub pose: Pose,
    /// FAP values, in the order of [`LandmarkBasis::faps`].
    pub theta: Vec<f64>,
    /// RMS landmark error, in units of the neutral eye-corner distance.
    pub rms: f64,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
}

fn landmark_weight(i: usize, opts: &FitOptions) -> f64 {
    if i <= 16 && i != 8 {
        opts.contour_weight
    } else {
        1.0
    }
}

/// The FAP term's weight of fitted FAP `k`: its largest landmark displacement per unit, over the
/// model's eye-corner distance (a FAP value costs as the landmark motion it makes would).
fn fap_scale(basis: &LandmarkBasis, k: usize, model_iod: f64) -> f64 {
    basis.reach[k] / model_iod
}

impl FrameProblem<'_> {
    fn cost(&self, pose: &Pose, theta: &[f64], opts: &FitOptions, ws_points: &mut Vec<P3>) -> f64 {
        self.basis.deform(self.shape, theta, ws_points);
        let mut c = 0.0;
        for (i, m) in ws_points.iter().enumerate() {
            let w = landmark_weight(i, opts) / self.scale_px;
            match self.camera.project(pose.apply(*m)) {
                Some(p) => {
                    let (du, dv) = (p[0] - self.observed[i][0], p[1] - self.observed[i][1]);
                    c += w * w * (du * du + dv * dv);
                }
                None => return f64::INFINITY,
            }
        }
        if self.with_faps {
            for (k, &th) in theta.iter().enumerate() {
                let g = fap_scale(self.basis, k, self.model_iod);
                c += (opts.prior * g * th).powi(2);
                if let Some(prev) = self.previous {
                    c += (opts.temporal * g * (th - prev[k])).powi(2);
                }
            }
        }
        c
    }

    fn landmark_cost(&self, pose: &Pose, theta: &[f64], ws_points: &mut Vec<P3>) -> f64 {
        self.basis.deform(self.shape, theta, ws_points);
        let mut c = 0.0;
        for (i, m) in ws_points.iter().enumerate() {
            if let Some(p) = self.camera.project(pose.apply(*m)) {
                let (du, dv) = (p[0] - self.observed[i][0], p[1] - self.observed[i][1]);
                c += (du * du + dv * dv) / (self.scale_px * self.scale_px);
            }
        }
        c
    }

    /// Solve from `pose` and `theta`.
    pub fn solve(&self, pose: Pose, theta: &[f64], opts: &FitOptions, ws: &mut Workspace) -> FrameFit {
        let nf = if self.with_faps { self.basis.faps.len() } else { 0 };
        let np = 6 + nf;
        let mut pose = pose;
        let mut theta = theta.to_vec();
        ws.jtj.resize(np * np, 0.0);
        ws.jtr.resize(np, 0.0);
        ws.a.resize(np * np, 0.0);
        ws.step.resize(np, 0.0);
        let scales: Vec<f64> = (0..nf).map(|k| fap_scale(self.basis, k, self.model_iod)).collect();
        let mut cost = self.cost(&pose, &theta, opts, &mut ws.points);
        let mut lambda = 1e-3;
        let mut iterations = 0;
        for _ in 0..opts.max_iterations {
            iterations += 1;
            self.normal_equations(&pose, &theta, &scales, opts, ws, np);
            let mut accepted = false;
            for _ in 0..6 {
                ws.a.copy_from_slice(&ws.jtj);
                for d in 0..np {
                    ws.a[d * np + d] += lambda * ws.jtj[d * np + d] + 1e-12;
                }
                for (s, r) in ws.step.iter_mut().zip(&ws.jtr) {
                    *s = -r;
                }
                if !cholesky_solve(&mut ws.a, &mut ws.step, np) {
                    lambda *= 10.0;
                    continue;
                }
                let w = [ws.step[0], ws.step[1], ws.step[2]];
                let cand_pose = Pose {
                    r: mat_mul(&pose.r, &exp_so3(w)),
                    t: [pose.t[0] + ws.step[3], pose.t[1] + ws.step[4], pose.t[2] + ws.step[5]],
                };
                ws.theta.clear();
                ws.theta.extend_from_slice(&theta);
                for k in 0..nf {
                    let (lo, hi) = self.basis.bounds[k];
                    ws.theta[k] = (theta[k] + ws.step[6 + k]).clamp(lo, hi);
                }
                let c = self.cost(&cand_pose, &ws.theta, opts, &mut ws.points);
                if c < cost {
                    let gain = (cost - c) / cost.max(1e-300);
                    pose = cand_pose;
                    theta.copy_from_slice(&ws.theta);
                    cost = c;
                    lambda = (lambda / 3.0).max(1e-9);
                    accepted = true;
                    if gain < 1e-5 {
                        return self.done(pose, theta, iterations, ws);
                    }
                    break;
                }
                lambda *= 4.0;
            }
            if !accepted {
                break;
            }
        }
        self.done(pose, theta, iterations, ws)
    }

    fn done(&self, pose: Pose, theta: Vec<f64>, iterations: usize, ws: &mut Workspace) -> FrameFit {
        let rms = (self.landmark_cost(&pose, &theta, &mut ws.points) / 68.0).sqrt();
        FrameFit { pose, theta, rms, iterations }
    }

    /// `JᵀJ` and `Jᵀr` at the current state; parameters `[ω (3), t (3), θ (nf)]`, `ω` the rotation
    /// increment on the right of `R`.
    fn normal_equations(
        &self,
        pose: &Pose,
        theta: &[f64],
        scales: &[f64],
        opts: &FitOptions,
        ws: &mut Workspace,
        np: usize,
    ) {
        ws.jtj.iter_mut().for_each(|v| *v = 0.0);
        ws.jtr.iter_mut().for_each(|v| *v = 0.0);
        self.basis.deform(self.shape, theta, &mut ws.points);
        let q = |v: P3| -> P3 {
            let p = mat_vec(&pose.r, v);
            [p[0], -p[1], -p[2]]
        };
        for i in 0..68 {
            let m = ws.points[i];
            let x = pose.apply(m);
            if x[2] <= 1e-9 {
                continue;
            }
            let w = landmark_weight(i, opts) / self.scale_px;
            let iz = 1.0 / x[2];
            let (fx, fy) = (self.camera.fx, self.camera.fy);
            let a = [fx * iz, 0.0, -fx * x[0] * iz * iz];
            let b = [0.0, fy * iz, -fy * x[1] * iz * iz];
            let ru = w * (self.camera.cx + fx * x[0] * iz - self.observed[i][0]);
            let rv = w * (self.camera.cy + fy * x[1] * iz - self.observed[i][1]);
            let dot = |u: [f64; 3], v: P3| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            ws.cols.clear();
            ws.rows.clear();
            // rows: u then v, interleaved per column
            let rot_cols = [q([0.0, -m[2], m[1]]), q([m[2], 0.0, -m[0]]), q([-m[1], m[0], 0.0])];
            for (c, col) in rot_cols.iter().enumerate() {
                ws.cols.push(c);
                ws.rows.push(w * dot(a, *col));
                ws.rows.push(w * dot(b, *col));
            }
            for c in 0..3 {
                ws.cols.push(3 + c);
                ws.rows.push(w * a[c]);
                ws.rows.push(w * b[c]);
            }
            if self.with_faps {
                for &k in &self.basis.touches[i] {
                    let d = q(self.basis.displacement[k][i]);
                    ws.cols.push(6 + k);
                    ws.rows.push(w * dot(a, d));
                    ws.rows.push(w * dot(b, d));
                }
            }
            let n = ws.cols.len();
            for p in 0..n {
                let (ju, jv) = (ws.rows[2 * p], ws.rows[2 * p + 1]);
                let cp = ws.cols[p];
                ws.jtr[cp] += ju * ru + jv * rv;
                for s in 0..n {
                    let cs = ws.cols[s];
                    ws.jtj[cp * np + cs] += ju * ws.rows[2 * s] + jv * ws.rows[2 * s + 1];
                }
            }
        }
        if self.with_faps {
            for k in 0..scales.len() {
                let c = 6 + k;
                let g = scales[k];
                let wp = opts.prior * g;
                ws.jtj[c * np + c] += wp * wp;
                ws.jtr[c] += wp * wp * theta[k];
                if let Some(prev) = self.previous {
                    let wt = opts.temporal * g;
                    ws.jtj[c * np + c] += wt * wt;
                    ws.jtr[c] += wt * wt * (theta[k] - prev[k]);
                }
            }
        }
    }
}

/// Solve `A x = b` for symmetric positive-definite `A` (`n × n`, row-major, overwritten by its
/// Cholesky factor); `b` becomes `x`. `false` when `A` is not positive definite.
pub fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_pitch_roll_inverts_the_engine_order() {
        let (y, p, r) = (0.3f32, -0.2f32, 0.1f32);
        let m = animate::deform::rotation_yxz(y, p, r);
        let m: Mat3 = m.map(|row| row.map(|v| v as f64));
        let (a, b, c) = yaw_pitch_roll(&m);
        let err = [(a, y), (b, p), (c, r)].map(|(g, w)| (g - w as f64).abs());
        assert!(err.iter().all(|e| *e < 1e-6), "{a} {b} {c}");
    }

    #[test]
    fn exp_so3_is_a_rotation_about_its_axis() {
        let r = exp_so3([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let v = mat_vec(&r, [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn cholesky_solves_and_refuses_an_indefinite_matrix() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, &mut b, 2));
        assert!(
            (4.0 * b[0] + 2.0 * b[1] - 2.0).abs() < 1e-12 && (2.0 * b[0] + 3.0 * b[1] - 1.0).abs() < 1e-12
        );
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(&mut a, &mut [1.0, 1.0], 2));
    }
}
