//! Two-view geometry with a known camera, as paper §III-E, made robust.
//!
//! 1. The essential matrix E from ≥ 8 correspondences on the normalised (undistorted, A⁻¹-applied)
//!    image plane: the epipolar constraint x₂ᵀ E x₁ = 0 is linear in the 9-vector of E (paper eq. 2);
//!    it is solved by least squares (the right singular vector of the smallest singular value) after
//!    Hartley normalisation of both point sets, and E's singular values are then forced to (1, 1, 0).
//!    [`essential_ransac`] wraps this in RANSAC with the Sampson distance.
//! 2. t from min ‖Eᵀt‖ with ‖t‖ = 1 (eq. 3): the left singular vector of E's zero singular value.
//!    R from min ‖E − [t]×R‖ with RᵀR = I, det R = 1 (eq. 4): since ‖[t]×R‖ is constant this is the
//!    orthogonal Procrustes problem max tr(Rᵀ [t]×ᵀ E). The signs of t and E give four candidates; the
//!    one that puts most points in front of both cameras wins ([`recover_pose`]).
//! 3. Linear triangulation Z M = z, M = (ZᵀZ)⁻¹ Zᵀ z (eq. 5), then optional Gauss–Newton refinement
//!    of the reprojection error ([`triangulate`], [`refine_point`]).
//! 4. The unknown scale (and the frame) from ≥ 3 — the paper uses six — points of known 3-D position
//!    by a least-squares similarity fit ([`crate::similarity::fit_similarity`]).
//!
//! Convention: a point X in the first camera's frame is at X₂ = R X + t in the second's.
//! Degenerate input — fewer than 8 points, non-finite or duplicate points, a pure rotation, a planar
//! scene — is an error naming the problem ([`ReconError`], [`Degeneracy`]); no result holds NaN.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix3x4, Rotation3, Vector2, Vector3};

use crate::camera::Camera;
use crate::error::{Degeneracy, ReconError, Result};

/// Per-correspondence triangulated points (`None` where none could be made).
pub type TriangulatedPoints = Vec<Option<Vector3<f64>>>;

/// The relative pose of the second view: X₂ = R X₁ + t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelativePose {
    pub rotation: Rotation3<f64>,
    pub translation: Vector3<f64>,
}

impl RelativePose {
    /// The normalised projection matrix [R | t] of the second view.
    pub fn projection(&self) -> Matrix3x4<f64> {
        rt_matrix(&self.rotation, &self.translation)
    }

    /// The essential matrix [t]× R of this pose.
    pub fn essential(&self) -> Matrix3<f64> {
        skew(&self.translation) * self.rotation.matrix()
    }
}

pub(crate) fn rt_matrix(r: &Rotation3<f64>, t: &Vector3<f64>) -> Matrix3x4<f64> {
    let mut m = Matrix3x4::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(t);
    m
}

/// [t]×, the matrix of the cross product t × ·.
pub fn skew(t: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -t.z, t.y, t.z, 0.0, -t.x, -t.y, t.x, 0.0)
}

/// The angle between two rotations in radians, accurate near zero (atan2 form, never NaN).
pub fn rotation_angle(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&(a.inverse() * b));
    2.0 * q.imag().norm().atan2(q.scalar().abs())
}

/// Check a correspondence set: equal lengths, at least `needed` pairs, all finite, no duplicates.
pub fn check_correspondences(
    what: &'static str,
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    needed: usize,
) -> Result<()> {
    if x1.len() != x2.len() {
        return Err(ReconError::LengthMismatch { what, a: x1.len(), b: x2.len() });
    }
    if x1.len() < needed {
        return Err(ReconError::TooFewPoints { what, needed, got: x1.len() });
    }
    for (i, (a, b)) in x1.iter().zip(x2).enumerate() {
        if !(a.x.is_finite() && a.y.is_finite() && b.x.is_finite() && b.y.is_finite()) {
            return Err(ReconError::NonFinite { what, index: i });
        }
    }
    // Duplicates: sort by the first image's x and compare neighbours within a small window.
    let scale = x1.iter().chain(x2).map(|p| p.abs().max()).fold(1e-300, f64::max);
    let eps = 1e-12 * scale;
    let mut order: Vec<usize> = (0..x1.len()).collect();
    order.sort_by(|&a, &b| x1[a].x.total_cmp(&x1[b].x));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if x1[j].x - x1[i].x > eps {
                break;
            }
            if (x1[i] - x1[j]).abs().max() <= eps && (x2[i] - x2[j]).abs().max() <= eps {
                return Err(ReconError::DuplicatePoints { what, first: i.min(j), second: i.max(j) });
            }
        }
    }
    Ok(())
}

/// Hartley normalisation: the similarity that moves the centroid to 0 and the mean distance to √2.
fn hartley(points: &[Vector2<f64>]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let c = points.iter().sum::<Vector2<f64>>() / n;
    let mean = points.iter().map(|p| (p - c).norm()).sum::<f64>() / n;
    let s = if mean > 0.0 { std::f64::consts::SQRT_2 / mean } else { 1.0 };
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

fn apply_h(h: &Matrix3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
    let q = h * p.push(1.0);
    Vector2::new(q.x / q.z, q.y / q.z)
}

/// The smallest right singular vector of a (rows × 9) system, with the two smallest singular values
/// relative to the largest. Rows are padded with zeros to 9 so V is complete.
fn null_vector9(rows: &[[f64; 9]]) -> (nalgebra::SVector<f64, 9>, f64, f64) {
    let n = rows.len().max(9);
    let a = DMatrix::from_fn(n, 9, |i, j| rows.get(i).map_or(0.0, |r| r[j]));
    let svd = a.svd(false, true);
    let vt = svd.v_t.expect("requested");
    let sv = &svd.singular_values;
    let mut idx: Vec<usize> = (0..sv.len()).collect();
    idx.sort_by(|&a, &b| sv[b].total_cmp(&sv[a]));
    let largest = sv[idx[0]].max(f64::MIN_POSITIVE);
    let last = idx[idx.len() - 1];
    let second = idx[idx.len() - 2];
    let v = nalgebra::SVector::<f64, 9>::from_fn(|j, _| vt[(last, j)]);
    (v, sv[last] / largest, sv[second] / largest)
}

/// Linear 8-point essential matrix (eq. 2) from normalised correspondences, singular values (1, 1, 0),
/// Frobenius norm √2. Errors: too few, non-finite or duplicate points; a rank-deficient system
/// (pure rotation, planar scene), classified by [`classify_degeneracy`].
pub fn essential_8pt(x1: &[Vector2<f64>], x2: &[Vector2<f64>]) -> Result<Matrix3<f64>> {
    const WHAT: &str = "essential matrix";
    check_correspondences(WHAT, x1, x2, 8)?;
    essential_linear(x1, x2).ok_or_else(|| ReconError::Degenerate {
        what: WHAT,
        kind: classify_degeneracy(x1, x2, 1e-9).unwrap_or(Degeneracy::RankDeficient),
    })
}

/// The 8-point solve without input checks; `None` when the system's null space is not 1-D.
fn essential_linear(x1: &[Vector2<f64>], x2: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    let (t1, t2) = (hartley(x1), hartley(x2));
    let rows: Vec<[f64; 9]> = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| {
            let (a, b) = (apply_h(&t1, a), apply_h(&t2, b));
            [b.x * a.x, b.x * a.y, b.x, b.y * a.x, b.y * a.y, b.y, a.x, a.y, 1.0]
        })
        .collect();
    let (v, _smallest, second) = null_vector9(&rows);
    if second < 1e-10 || !second.is_finite() {
        return None;
    }
    let e_hat = Matrix3::from_row_slice(v.as_slice());
    let e = t2.transpose() * e_hat * t1;
    let e = enforce_essential(&e)?;
    e.iter().all(|v| v.is_finite()).then_some(e)
}

/// Project a 3×3 matrix onto the essential manifold: singular values (1, 1, 0), scaled to ‖E‖ = √2.
pub fn enforce_essential(e: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = e.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let k = (0..3).min_by(|&a, &b| s[a].total_cmp(&s[b]))?;
    let mut d = Matrix3::identity();
    d[(k, k)] = 0.0;
    let out = u * d * vt;
    (out.norm() > 0.5).then_some(out)
}

/// The squared Sampson distance of a correspondence to the epipolar constraint (normalised units²).
pub fn sampson_distance(e: &Matrix3<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let (a3, b3) = (a.push(1.0), b.push(1.0));
    let ea = e * a3;
    let etb = e.transpose() * b3;
    let num = b3.dot(&ea);
    let den = ea.x * ea.x + ea.y * ea.y + etb.x * etb.x + etb.y * etb.y;
    if den <= 0.0 {
        f64::INFINITY
    } else {
        num * num / den
    }
}

/// RANSAC settings. `threshold` is the inlier distance on the normalised image plane (pixels / focal
/// length: 1.5 px at f = 800 is ≈ 0.0019).
#[derive(Clone, Copy, Debug)]
pub struct RansacOptions {
    pub threshold: f64,
    pub confidence: f64,
    pub max_iterations: usize,
    pub seed: u64,
    /// Reject pure rotations and planar scenes when that model explains this fraction of the inliers.
    pub degeneracy_fraction: f64,
}

impl Default for RansacOptions {
    fn default() -> Self {
        RansacOptions {
            threshold: 2e-3,
            confidence: 0.999,
            max_iterations: 2000,
            seed: 0x5eed_f00d,
            degeneracy_fraction: 0.9,
        }
    }
}

/// A robust essential-matrix estimate.
#[derive(Clone, Debug)]
pub struct EssentialEstimate {
    pub essential: Matrix3<f64>,
    pub inliers: Vec<bool>,
    pub iterations: usize,
}

impl EssentialEstimate {
    pub fn inlier_count(&self) -> usize {
        self.inliers.iter().filter(|&&b| b).count()
    }
}

/// A small deterministic generator (SplitMix64) so RANSAC results are reproducible from a seed.
#[derive(Clone, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.unit().max(1e-300);
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// RANSAC over the 8-point essential matrix, scored by the Sampson distance, refitted on all inliers
/// at the end. Pure rotations and planar scenes are rejected with [`ReconError::Degenerate`].
pub fn essential_ransac(
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    opts: &RansacOptions,
) -> Result<EssentialEstimate> {
    const WHAT: &str = "essential matrix (RANSAC)";
    check_correspondences(WHAT, x1, x2, 8)?;
    if !(opts.threshold > 0.0 && opts.threshold.is_finite()) {
        return Err(ReconError::Failed {
            what: WHAT,
            reason: format!("threshold must be positive, got {}", opts.threshold),
        });
    }
    let n = x1.len();
    let thr2 = opts.threshold * opts.threshold;
    let mut rng = SplitMix(opts.seed);
    let mut best: Option<(usize, f64, Matrix3<f64>)> = None;
    let mut needed = opts.max_iterations.max(1);
    let mut iterations = 0;
    let mut sample = [0usize; 8];
    let mut s1 = [Vector2::zeros(); 8];
    let mut s2 = [Vector2::zeros(); 8];
    let mut rank_failures = 0;
    // The all-points linear estimate is the first hypothesis (best when there are no outliers).
    if let Some(e) = essential_linear(x1, x2) {
        let (count, cost) = score(&e, x1, x2, thr2);
        best = Some(local_optimise(e, count, cost, x1, x2, thr2));
        if let Some((c, _, _)) = best {
            let p_fail = 1.0 - (c as f64 / n as f64).powi(8);
            if p_fail <= 1e-12 {
                needed = 0;
            }
        }
    }
    while iterations < needed.min(opts.max_iterations.max(1)) {
        iterations += 1;
        // Draw 8 distinct indices.
        let mut k = 0;
        while k < 8 {
            let i = rng.below(n);
            if !sample[..k].contains(&i) {
                sample[k] = i;
                k += 1;
            }
        }
        for (k, &i) in sample.iter().enumerate() {
            s1[k] = x1[i];
            s2[k] = x2[i];
        }
        let Some(e) = essential_linear(&s1, &s2) else {
            rank_failures += 1;
            continue;
        };
        let (count, cost) = score(&e, x1, x2, thr2);
        if best.as_ref().is_none_or(|(c, s, _)| count > *c || (count == *c && cost < *s)) {
            // Local optimisation: linear refit and LM pose refinement on the hypothesis' inliers.
            let (count, cost, e) = local_optimise(e, count, cost, x1, x2, thr2);
            best = Some((count, cost, e));
            let w = count as f64 / n as f64;
            let p_fail = 1.0 - w.powi(8);
            needed = if p_fail <= 1e-12 {
                iterations
            } else if p_fail >= 1.0 - 1e-12 {
                opts.max_iterations
            } else {
                (((1.0 - opts.confidence).ln() / p_fail.ln()).ceil() as usize).max(iterations)
            };
        }
    }
    let Some((_, _, e)) = best else {
        let kind = classify_degeneracy(x1, x2, opts.threshold).unwrap_or(Degeneracy::RankDeficient);
        let _ = rank_failures;
        return Err(ReconError::Degenerate { what: WHAT, kind });
    };
    // Global polish against the rotation–translation ambiguity (see `multi_start_pose`).
    let e = {
        let keep: Vec<bool> = x1.iter().zip(x2).map(|(a, b)| sampson_distance(&e, a, b) < thr2).collect();
        let seeds: Vec<RelativePose> = decompose_essential(&e).to_vec();
        let (count0, cost0) = score(&e, x1, x2, thr2);
        match multi_start_pose(&seeds, x1, x2, &keep, thr2) {
            Some((pose, count, cost)) if count >= count0 && cost <= cost0 => {
                pose.essential() * std::f64::consts::SQRT_2 / pose.essential().norm()
            }
            _ => e,
        }
    };
    let inliers_of = |e: &Matrix3<f64>| -> Vec<bool> {
        x1.iter().zip(x2).map(|(a, b)| sampson_distance(e, a, b) < thr2).collect()
    };
    let mut inliers = inliers_of(&e);
    let mut essential = e;
    // Refit on all inliers (twice: the refit can admit a few more).
    for _ in 0..2 {
        let (a, b) = select(x1, x2, &inliers);
        if a.len() < 8 {
            break;
        }
        match essential_linear(&a, &b) {
            Some(refit) => {
                let new_inliers = inliers_of(&refit);
                let better = score(&refit, x1, x2, thr2).1 < score(&essential, x1, x2, thr2).1;
                if better
                    && new_inliers.iter().filter(|&&v| v).count() >= inliers.iter().filter(|&&v| v).count()
                {
                    essential = refit;
                    inliers = new_inliers;
                }
            }
            None => break,
        }
    }
    let count = inliers.iter().filter(|&&v| v).count();
    if count < 8 {
        return Err(ReconError::Failed {
            what: WHAT,
            reason: format!("only {count} of {n} correspondences agree with any essential matrix"),
        });
    }
    let (a, b) = select(x1, x2, &inliers);
    if let Some(kind) = degenerate_by_models(&a, &b, opts.threshold, opts.degeneracy_fraction) {
        return Err(ReconError::Degenerate { what: WHAT, kind });
    }
    Ok(EssentialEstimate { essential, inliers, iterations })
}

/// LO-RANSAC step: refit linearly on the inliers, then refine the pose (LM on the Sampson error)
/// and keep each change only while it improves the MSAC score.
fn local_optimise(
    e: Matrix3<f64>,
    count: usize,
    cost: f64,
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    thr2: f64,
) -> (usize, f64, Matrix3<f64>) {
    let (mut e, mut count, mut cost) = (e, count, cost);
    for _ in 0..4 {
        let keep: Vec<bool> = x1.iter().zip(x2).map(|(a, b)| sampson_distance(&e, a, b) < thr2).collect();
        let (a, b) = select(x1, x2, &keep);
        if a.len() < 8 {
            break;
        }
        let mut improved = false;
        if let Some(refit) = essential_linear(&a, &b) {
            let (c2, s2) = score(&refit, x1, x2, thr2);
            if c2 > count || (c2 == count && s2 < cost) {
                (e, count, cost) = (refit, c2, s2);
                improved = true;
            }
        }
        if let Ok((pose, _)) = recover_pose(&e, x1, x2, Some(&keep)) {
            let refined = refine_pose(&pose, x1, x2, &keep, 15).essential();
            let (c2, s2) = score(&refined, x1, x2, thr2);
            if c2 > count || (c2 == count && s2 < cost) {
                (e, count, cost) = (refined, c2, s2);
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    (count, cost, e)
}

/// The translation direction that best explains the correspondences for a given rotation:
/// min Σ (tᵀ (R x₁ × x₂))², ‖t‖ = 1 (the epipolar constraint is linear in t once R is fixed).
fn translation_for_rotation(
    r: &Rotation3<f64>,
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    keep: &[bool],
) -> Option<Vector3<f64>> {
    let mut m = Matrix3::zeros();
    for ((a, b), &k) in x1.iter().zip(x2).zip(keep) {
        if k {
            let c = (r * a.push(1.0)).cross(&b.push(1.0));
            m += c * c.transpose();
        }
    }
    let eig = m.symmetric_eigen();
    let k = (0..3).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
    let t: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    (t.norm() > 0.0 && t.iter().all(|v| v.is_finite())).then(|| t.normalize())
}

/// Multi-start search for the relative pose, to escape the rotation–translation ambiguity of small
/// fields of view (a face filling a fraction of the image): rotations on a grid of 13 axes × 8 angles
/// up to ±40° (plus the identity and the given candidates), each with its best translation, the most
/// promising refined by LM; the pose with the best MSAC score wins.
fn multi_start_pose(
    seeds: &[RelativePose],
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    keep: &[bool],
    thr2: f64,
) -> Option<(RelativePose, usize, f64)> {
    let mut starts: Vec<(f64, RelativePose)> = Vec::new();
    let push = |pose: RelativePose, starts: &mut Vec<(f64, RelativePose)>| {
        let (_, cost) = score(&pose.essential(), x1, x2, thr2);
        starts.push((cost, pose));
    };
    for s in seeds {
        push(*s, &mut starts);
    }
    let axes = [
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0),
        (1.0, 1.0, 0.0),
        (1.0, -1.0, 0.0),
        (1.0, 0.0, 1.0),
        (1.0, 0.0, -1.0),
        (0.0, 1.0, 1.0),
        (0.0, 1.0, -1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, -1.0),
        (1.0, -1.0, 1.0),
        (-1.0, 1.0, 1.0),
    ];
    let mut rotations = vec![Rotation3::identity()];
    for &(x, y, z) in &axes {
        let axis = nalgebra::Unit::new_normalize(Vector3::new(x, y, z));
        for k in [-4.0, -3.0, -2.0, -1.0, 1.0, 2.0, 3.0, 4.0] {
            rotations.push(Rotation3::from_axis_angle(&axis, k * 10f64.to_radians()));
        }
    }
    let inliers = |pose: &RelativePose| -> Vec<bool> {
        let e = pose.essential();
        x1.iter().zip(x2).map(|(a, b)| sampson_distance(&e, a, b) < thr2).collect()
    };
    for r in rotations {
        // Translation for this rotation from the given inliers, then re-selected on its own inliers.
        let Some(mut t) = translation_for_rotation(&r, x1, x2, keep) else { continue };
        for _ in 0..2 {
            let own = inliers(&RelativePose { rotation: r, translation: t });
            if own.iter().filter(|&&v| v).count() < 8 {
                break;
            }
            match translation_for_rotation(&r, x1, x2, &own) {
                Some(t2) => t = if t2.dot(&t) < 0.0 { -t2 } else { t2 },
                None => break,
            }
        }
        for t in [t, -t] {
            push(RelativePose { rotation: r, translation: t }, &mut starts);
        }
    }
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best: Option<(RelativePose, usize, f64)> = None;
    for (_, start) in starts.iter().take(12 + seeds.len()) {
        let mut refined = *start;
        for _ in 0..3 {
            let own = inliers(&refined);
            if own.iter().filter(|&&v| v).count() < 8 {
                break;
            }
            refined = refine_pose(&refined, x1, x2, &own, 20);
        }
        let (count, cost) = score(&refined.essential(), x1, x2, thr2);
        if best.as_ref().is_none_or(|b| cost < b.2) {
            best = Some((refined, count, cost));
        }
    }
    best
}

/// Inlier count and truncated Sampson cost of a hypothesis (MSAC).
fn score(e: &Matrix3<f64>, x1: &[Vector2<f64>], x2: &[Vector2<f64>], thr2: f64) -> (usize, f64) {
    let (mut count, mut cost) = (0, 0.0);
    for (a, b) in x1.iter().zip(x2) {
        let d = sampson_distance(e, a, b);
        if d < thr2 {
            count += 1;
            cost += d;
        } else {
            cost += thr2;
        }
    }
    (count, cost)
}

/// Levenberg–Marquardt refinement of a relative pose on the Sampson error of the chosen
/// correspondences: rotation by a left-multiplied rotation vector (3 parameters), translation on the
/// unit sphere (2 tangent parameters). Never returns a pose with a higher cost.
pub fn refine_pose(
    pose: &RelativePose,
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    use_points: &[bool],
    iterations: usize,
) -> RelativePose {
    let idx: Vec<usize> = (0..x1.len()).filter(|&i| use_points.get(i).copied().unwrap_or(false)).collect();
    if idx.len() < 6 {
        return *pose;
    }
    let residuals = |p: &RelativePose, out: &mut Vec<f64>| {
        out.clear();
        let e = p.essential();
        for &i in &idx {
            let (a3, b3) = (x1[i].push(1.0), x2[i].push(1.0));
            let ea = e * a3;
            let etb = e.transpose() * b3;
            let den = (ea.x * ea.x + ea.y * ea.y + etb.x * etb.x + etb.y * etb.y).sqrt();
            out.push(if den > 0.0 { b3.dot(&ea) / den } else { 0.0 });
        }
    };
    let apply = |p: &RelativePose, d: &nalgebra::SVector<f64, 5>| -> RelativePose {
        let t = p.translation.normalize();
        // A tangent basis of the sphere at t.
        let helper = if t.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let b1 = t.cross(&helper).normalize();
        let b2 = t.cross(&b1);
        RelativePose {
            rotation: Rotation3::new(Vector3::new(d[0], d[1], d[2])) * p.rotation,
            translation: (t + b1 * d[3] + b2 * d[4]).normalize(),
        }
    };
    let mut cur = RelativePose { rotation: pose.rotation, translation: pose.translation.normalize() };
    let (mut r, mut rp) = (Vec::new(), Vec::new());
    residuals(&cur, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let h = 1e-7;
    for _ in 0..iterations {
        let mut jac = vec![[0.0; 5]; idx.len()];
        for k in 0..5 {
            let mut d = nalgebra::SVector::<f64, 5>::zeros();
            d[k] = h;
            residuals(&apply(&cur, &d), &mut rp);
            d[k] = -h;
            let mut rm = Vec::new();
            residuals(&apply(&cur, &d), &mut rm);
            for (row, (p, m)) in jac.iter_mut().zip(rp.iter().zip(&rm)) {
                row[k] = (p - m) / (2.0 * h);
            }
        }
        let mut jtj = nalgebra::SMatrix::<f64, 5, 5>::zeros();
        let mut jtr = nalgebra::SVector::<f64, 5>::zeros();
        for (row, res) in jac.iter().zip(&r) {
            let j = nalgebra::SVector::<f64, 5>::from_row_slice(row);
            jtj += j * j.transpose();
            jtr += j * *res;
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for k in 0..5 {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let cand = apply(&cur, &(-step));
            residuals(&cand, &mut rp);
            let c: f64 = rp.iter().map(|v| v * v).sum();
            if c < cost {
                let done = cost - c < 1e-14 * cost;
                cur = cand;
                cost = c;
                std::mem::swap(&mut r, &mut rp);
                lambda = (lambda * 0.3).max(1e-12);
                improved = !done;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    cur
}

fn select(x1: &[Vector2<f64>], x2: &[Vector2<f64>], keep: &[bool]) -> (Vec<Vector2<f64>>, Vec<Vector2<f64>>) {
    x1.iter().zip(x2).zip(keep).filter(|(_, &k)| k).map(|((a, b), _)| (*a, *b)).unzip()
}

/// The rotation that best maps the first view's rays onto the second's (Kabsch on bearing vectors).
fn rotation_only_fit(x1: &[Vector2<f64>], x2: &[Vector2<f64>]) -> Rotation3<f64> {
    let mut m = Matrix3::zeros();
    for (a, b) in x1.iter().zip(x2) {
        let (ra, rb) = (a.push(1.0).normalize(), b.push(1.0).normalize());
        m += rb * ra.transpose();
    }
    procrustes(&m)
}

/// The rotation R maximising tr(Rᵀ M) (orthogonal Procrustes with det R = +1).
pub(crate) fn procrustes(m: &Matrix3<f64>) -> Rotation3<f64> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u.expect("requested"), svd.v_t.expect("requested"));
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        let s = svd.singular_values;
        let k = (0..3).min_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap_or(2);
        d[(k, k)] = -1.0;
    }
    Rotation3::from_matrix_unchecked(u * d * vt)
}

/// A DLT homography x₂ ~ H x₁ (Hartley-normalised), `None` if the system is degenerate.
fn homography_fit(x1: &[Vector2<f64>], x2: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    if x1.len() < 4 {
        return None;
    }
    let (t1, t2) = (hartley(x1), hartley(x2));
    let mut rows = Vec::with_capacity(2 * x1.len());
    for (a, b) in x1.iter().zip(x2) {
        let (a, b) = (apply_h(&t1, a), apply_h(&t2, b));
        rows.push([-a.x, -a.y, -1.0, 0.0, 0.0, 0.0, b.x * a.x, b.x * a.y, b.x]);
        rows.push([0.0, 0.0, 0.0, -a.x, -a.y, -1.0, b.y * a.x, b.y * a.y, b.y]);
    }
    let (v, _, _) = null_vector9(&rows);
    let h = t2.try_inverse()? * Matrix3::from_row_slice(v.as_slice()) * t1;
    h.iter().all(|v| v.is_finite()).then_some(h)
}

/// Which degenerate model (if any) explains the correspondences within `threshold`: pure rotation
/// (checked first) or a plane (a homography). `None` if neither does.
pub fn classify_degeneracy(x1: &[Vector2<f64>], x2: &[Vector2<f64>], threshold: f64) -> Option<Degeneracy> {
    degenerate_by_models(x1, x2, threshold, 0.9)
}

fn degenerate_by_models(
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    threshold: f64,
    fraction: f64,
) -> Option<Degeneracy> {
    let n = x1.len();
    if n == 0 {
        return None;
    }
    let explains = |count: usize| count as f64 >= fraction * n as f64;
    let r = rotation_only_fit(x1, x2);
    let rot_in = x1
        .iter()
        .zip(x2)
        .filter(|(a, b)| {
            let p = r * a.push(1.0);
            p.z > 0.0 && (Vector2::new(p.x / p.z, p.y / p.z) - **b).norm() < threshold
        })
        .count();
    if explains(rot_in) {
        return Some(Degeneracy::PureRotation);
    }
    let h = homography_fit(x1, x2)?;
    let h_in = x1
        .iter()
        .zip(x2)
        .filter(|(a, b)| {
            let p = h * a.push(1.0);
            p.z.abs() > 1e-12 && (Vector2::new(p.x / p.z, p.y / p.z) - **b).norm() < threshold
        })
        .count();
    explains(h_in).then_some(Degeneracy::CoplanarPoints)
}

/// The four (R, t) factorisations of E (eqs. 3–4): t = ±(left null vector of E), R = the Procrustes
/// solution of min ‖±E − [t]×R‖.
pub fn decompose_essential(e: &Matrix3<f64>) -> [RelativePose; 4] {
    let svd = e.svd(true, false);
    let u = svd.u.expect("requested");
    let s = svd.singular_values;
    let k = (0..3).min_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap_or(2);
    let t: Vector3<f64> = u.column(k).into_owned().normalize();
    let tx = skew(&t);
    let ra = procrustes(&(tx.transpose() * e));
    let rb = procrustes(&(-(tx.transpose() * e)));
    [
        RelativePose { rotation: ra, translation: t },
        RelativePose { rotation: ra, translation: -t },
        RelativePose { rotation: rb, translation: t },
        RelativePose { rotation: rb, translation: -t },
    ]
}

/// Linear triangulation (eq. 5) of one point seen at `m1`, `m2` by the projection matrices `p1`, `p2`:
/// the four rows (pₖ − u p₃) · [M; 1] = 0 solved by least squares. `None` if the rays are parallel.
pub fn triangulate(
    p1: &Matrix3x4<f64>,
    p2: &Matrix3x4<f64>,
    m1: &Vector2<f64>,
    m2: &Vector2<f64>,
) -> Option<Vector3<f64>> {
    let mut ztz = Sym3::default();
    let mut ztb = [0.0; 3];
    for (p, m) in [(p1, m1), (p2, m2)] {
        for (row, coord) in [(0, m.x), (1, m.y)] {
            let z = [
                p[(row, 0)] - coord * p[(2, 0)],
                p[(row, 1)] - coord * p[(2, 1)],
                p[(row, 2)] - coord * p[(2, 2)],
            ];
            let rhs = coord * p[(2, 3)] - p[(row, 3)];
            ztz.add_outer(&z, 1.0);
            for k in 0..3 {
                ztb[k] += z[k] * rhs;
            }
        }
    }
    // Conditioning guard without an eigen-solve: det / (trace / 3)³ is the product of the
    // eigenvalues relative to their mean cubed, tiny when the rays are (nearly) parallel.
    let tr = ztz.trace() / 3.0;
    let det = ztz.determinant();
    if !(tr.is_finite() && det.is_finite()) || tr <= 0.0 || det <= 1e-14 * tr * tr * tr {
        return None;
    }
    let m = ztz.solve(&ztb)?;
    m.iter().all(|v| v.is_finite()).then_some(m)
}

/// The upper triangle of a symmetric 3×3 matrix (normal equations of a 3-parameter least-squares
/// problem), with an LDLᵀ solve: the per-point hot path of triangulation, where nalgebra's generic
/// decompositions cost more than the arithmetic.
#[derive(Clone, Copy, Default)]
struct Sym3 {
    a00: f64,
    a01: f64,
    a02: f64,
    a11: f64,
    a12: f64,
    a22: f64,
}

impl Sym3 {
    /// self += w · z zᵀ
    #[inline]
    fn add_outer(&mut self, z: &[f64; 3], w: f64) {
        let (x, y, t) = (z[0] * w, z[1] * w, z[2] * w);
        self.a00 += x * z[0];
        self.a01 += x * z[1];
        self.a02 += x * z[2];
        self.a11 += y * z[1];
        self.a12 += y * z[2];
        self.a22 += t * z[2];
    }

    fn trace(&self) -> f64 {
        self.a00 + self.a11 + self.a22
    }

    fn determinant(&self) -> f64 {
        self.a00 * (self.a11 * self.a22 - self.a12 * self.a12)
            - self.a01 * (self.a01 * self.a22 - self.a12 * self.a02)
            + self.a02 * (self.a01 * self.a12 - self.a11 * self.a02)
    }

    /// x with self · x = b by the adjugate (one division, no dependent chain of them as in a
    /// Cholesky solve); `None` unless self is positive definite (Sylvester's criterion).
    #[inline]
    fn solve(&self, b: &[f64; 3]) -> Option<Vector3<f64>> {
        let Sym3 { a00, a01, a02, a11, a12, a22 } = *self;
        let c00 = a11 * a22 - a12 * a12;
        let c01 = a02 * a12 - a01 * a22;
        let c02 = a01 * a12 - a02 * a11;
        let c11 = a00 * a22 - a02 * a02;
        let c12 = a01 * a02 - a00 * a12;
        let c22 = a00 * a11 - a01 * a01;
        let det = a00 * c00 + a01 * c01 + a02 * c02;
        if !(a00 > 0.0 && c22 > 0.0 && det > 0.0) {
            return None;
        }
        let inv = 1.0 / det;
        Some(Vector3::new(
            (c00 * b[0] + c01 * b[1] + c02 * b[2]) * inv,
            (c01 * b[0] + c11 * b[1] + c12 * b[2]) * inv,
            (c02 * b[0] + c12 * b[1] + c22 * b[2]) * inv,
        ))
    }
}

/// Reprojection cost Σ‖π(P x) − m‖² and its Gauss–Newton normal equations at `x`; `None` if `x` is
/// behind a view.
#[inline(always)]
fn point_normal_equations(
    views: &[(Matrix3x4<f64>, Vector2<f64>)],
    x: &Vector3<f64>,
) -> Option<(f64, Sym3, [f64; 3])> {
    let mut cost = 0.0;
    let mut jtj = Sym3::default();
    let mut jtr = [0.0; 3];
    for (p, m) in views {
        let row = |k: usize| p[(k, 0)] * x.x + p[(k, 1)] * x.y + p[(k, 2)] * x.z + p[(k, 3)];
        let hz = row(2);
        if hz.is_nan() || hz <= 0.0 {
            return None;
        }
        let iz = 1.0 / hz;
        let (u, v) = (row(0) * iz, row(1) * iz);
        let r = [u - m.x, v - m.y];
        cost += r[0] * r[0] + r[1] * r[1];
        for (k, (proj, rk)) in [(u, r[0]), (v, r[1])].into_iter().enumerate() {
            let j = [
                (p[(k, 0)] - proj * p[(2, 0)]) * iz,
                (p[(k, 1)] - proj * p[(2, 1)]) * iz,
                (p[(k, 2)] - proj * p[(2, 2)]) * iz,
            ];
            jtj.add_outer(&j, 1.0);
            for c in 0..3 {
                jtr[c] += j[c] * rk;
            }
        }
    }
    Some((cost, jtj, jtr))
}

/// Gauss–Newton refinement of a triangulated point on the reprojection error over any number of views
/// (`views`: projection matrix and observed point in the same units). Never returns a worse point.
/// Each trial point's cost and normal equations come from one pass over the views.
pub fn refine_point(
    views: &[(Matrix3x4<f64>, Vector2<f64>)],
    start: &Vector3<f64>,
    iterations: usize,
) -> Vector3<f64> {
    let mut x = *start;
    let Some((mut c, mut jtj, mut jtr)) = point_normal_equations(views, &x) else { return x };
    for _ in 0..iterations {
        let Some(step) = jtj.solve(&jtr) else { break };
        if step.norm() <= 1e-12 * x.norm() {
            break;
        }
        let cand = x - step;
        let Some((cc, cj, cr)) = point_normal_equations(views, &cand) else { break };
        if cc.is_nan() || cc >= c {
            break;
        }
        let done = c - cc < 1e-16 * c.max(1e-300);
        x = cand;
        (c, jtj, jtr) = (cc, cj, cr);
        if done {
            break;
        }
    }
    x
}

/// The candidate of [`decompose_essential`] with most points in front of both cameras, and its
/// triangulated points (first camera's frame; `None` for points that could not be triangulated or lie
/// behind a camera). Points flagged `false` in `use_points` are skipped.
pub fn recover_pose(
    e: &Matrix3<f64>,
    x1: &[Vector2<f64>],
    x2: &[Vector2<f64>],
    use_points: Option<&[bool]>,
) -> Result<(RelativePose, Vec<Option<Vector3<f64>>>)> {
    const WHAT: &str = "relative pose";
    if !e.iter().all(|v| v.is_finite()) {
        return Err(ReconError::NonFinite { what: "essential matrix", index: 0 });
    }
    check_correspondences(WHAT, x1, x2, 1)?;
    let used = |i: usize| use_points.is_none_or(|u| u.get(i).copied().unwrap_or(false));
    let total = (0..x1.len()).filter(|&i| used(i)).count();
    let p1 = rt_matrix(&Rotation3::identity(), &Vector3::zeros());
    let mut best: Option<(usize, RelativePose, TriangulatedPoints)> = None;
    for cand in decompose_essential(e) {
        let p2 = cand.projection();
        let pts: Vec<Option<Vector3<f64>>> = (0..x1.len())
            .map(|i| {
                if !used(i) {
                    return None;
                }
                let m = triangulate(&p1, &p2, &x1[i], &x2[i])?;
                let z2 = (cand.rotation * m + cand.translation).z;
                (m.z > 0.0 && z2 > 0.0).then_some(m)
            })
            .collect();
        let front = pts.iter().filter(|p| p.is_some()).count();
        if best.as_ref().is_none_or(|(f, _, _)| front > *f) {
            best = Some((front, cand, pts));
        }
    }
    let (front, pose, pts) = best.expect("four candidates");
    if total == 0 || front * 2 <= total {
        return Err(ReconError::Failed {
            what: WHAT,
            reason: format!(
                "no factorisation of E puts most points in front of both cameras ({front} of {total})"
            ),
        });
    }
    Ok((pose, pts))
}

/// Options of a full two-view reconstruction.
#[derive(Clone, Copy, Debug)]
pub struct TwoViewOptions {
    pub ransac: RansacOptions,
    /// Gauss–Newton iterations per point after the linear triangulation (0 = paper's linear solution).
    pub refine_iterations: usize,
}

impl Default for TwoViewOptions {
    fn default() -> Self {
        TwoViewOptions { ransac: RansacOptions::default(), refine_iterations: 5 }
    }
}

/// A reconstruction from two views, up to scale: ‖t‖ = 1, points in the first camera's frame.
#[derive(Clone, Debug)]
pub struct TwoViewReconstruction {
    pub pose: RelativePose,
    pub essential: Matrix3<f64>,
    pub inliers: Vec<bool>,
    /// One per input correspondence: `None` for outliers and points behind a camera.
    pub points: Vec<Option<Vector3<f64>>>,
    /// RMS reprojection error of the reconstructed points, in pixels of the given camera.
    pub reprojection_rms_px: f64,
}

/// Reconstruct from pixel correspondences seen by one calibrated camera in two frames (the paper's
/// set-up: the head moves in front of a fixed camera), or by two cameras with the same intrinsics.
/// Pose and points are relative to the first frame's camera; scale is fixed by [`TwoViewReconstruction::scaled_to`].
pub fn reconstruct(
    camera: &Camera,
    px1: &[Vector2<f64>],
    px2: &[Vector2<f64>],
    opts: &TwoViewOptions,
) -> Result<TwoViewReconstruction> {
    reconstruct_pair(camera, camera, px1, px2, opts)
}

/// As [`reconstruct`] with a different camera (intrinsics and distortion) for each view.
pub fn reconstruct_pair(
    cam1: &Camera,
    cam2: &Camera,
    px1: &[Vector2<f64>],
    px2: &[Vector2<f64>],
    opts: &TwoViewOptions,
) -> Result<TwoViewReconstruction> {
    const WHAT: &str = "two-view reconstruction";
    check_correspondences(WHAT, px1, px2, 8)?;
    let norm = |cam: &Camera, px: &[Vector2<f64>]| -> Result<Vec<Vector2<f64>>> {
        px.iter()
            .enumerate()
            .map(|(i, p)| {
                cam.normalise(*p).ok_or_else(|| ReconError::Failed {
                    what: WHAT,
                    reason: format!("pixel {i} ({:.1}, {:.1}) cannot be undistorted", p.x, p.y),
                })
            })
            .collect()
    };
    let (x1, x2) = (norm(cam1, px1)?, norm(cam2, px2)?);
    let mut est = essential_ransac(&x1, &x2, &opts.ransac)?;
    let (mut pose, mut points) = recover_pose(&est.essential, &x1, &x2, Some(&est.inliers))?;
    if opts.refine_iterations > 0 {
        // Gold-standard-like pose: LM on the Sampson error of the inliers, re-selecting inliers once.
        let thr2 = opts.ransac.threshold * opts.ransac.threshold;
        for _ in 0..2 {
            let refined = refine_pose(&pose, &x1, &x2, &est.inliers, 50);
            let e = refined.essential();
            let inliers: Vec<bool> =
                x1.iter().zip(&x2).map(|(a, b)| sampson_distance(&e, a, b) < thr2).collect();
            if inliers.iter().filter(|&&v| v).count() < 8 {
                break;
            }
            match recover_pose(&e, &x1, &x2, Some(&inliers)) {
                Ok((p, pts)) if rotation_angle(&p.rotation, &refined.rotation) < 1e-9 => {
                    (pose, points) = (p, pts);
                    est.essential = e;
                    est.inliers = inliers;
                }
                _ => break,
            }
        }
    }
    let p1 = rt_matrix(&Rotation3::identity(), &Vector3::zeros());
    let p2 = pose.projection();
    if opts.refine_iterations > 0 {
        for (i, p) in points.iter_mut().enumerate() {
            if let Some(m) = p {
                let views = [(p1, x1[i]), (p2, x2[i])];
                *m = refine_point(&views, m, opts.refine_iterations);
            }
        }
    }
    let mut sse = 0.0;
    let mut count = 0;
    for (i, p) in points.iter().enumerate() {
        if let Some(m) = p {
            let a = cam1.denormalise(Vector2::new(m.x / m.z, m.y / m.z));
            let c2 = pose.rotation * m + pose.translation;
            let b = cam2.denormalise(Vector2::new(c2.x / c2.z, c2.y / c2.z));
            sse += (a - px1[i]).norm_squared() + (b - px2[i]).norm_squared();
            count += 2;
        }
    }
    Ok(TwoViewReconstruction {
        pose,
        essential: est.essential,
        inliers: est.inliers,
        points,
        reprojection_rms_px: if count > 0 { (sse / count as f64).sqrt() } else { 0.0 },
    })
}

impl TwoViewReconstruction {
    /// Fix the unknown scale (and frame) from points whose 3-D positions are known: `known` pairs an
    /// index into the correspondences with its true position. Returns the similarity mapping the
    /// reconstruction's frame onto the known frame, and all reconstructed points in that frame.
    pub fn scaled_to(
        &self,
        known: &[(usize, Vector3<f64>)],
    ) -> Result<(crate::similarity::SimilarityFit, Vec<Option<Vector3<f64>>>)> {
        let mut from = Vec::new();
        let mut to = Vec::new();
        for &(i, y) in known {
            if let Some(Some(x)) = self.points.get(i) {
                from.push(*x);
                to.push(y);
            }
        }
        let fit = crate::similarity::fit_similarity(&from, &to, None)?;
        let pts = self.points.iter().map(|p| p.map(|x| fit.transform.apply(&x))).collect();
        Ok((fit, pts))
    }
}

#[cfg(test)]
mod tests;

/// Lindstrom's optimal two-view correction ("Triangulation made easy", CVPR 2010, algorithm
/// niter2): the smallest change of the normalised points `m1`, `m2` (in the sum of squared
/// distances) after which they satisfy the epipolar constraint m₂ᵀ E m₁ = 0 exactly. Their rays
/// then meet, and eq. 5 on the corrected points is the reprojection-error optimum that
/// [`refine_point`] iterates towards, for the cost of two Sampson-like steps. `None` where the
/// correction is undefined (a point on an epipole, non-finite input).
pub fn correct_to_epipolar(
    e: &Matrix3<f64>,
    m1: &Vector2<f64>,
    m2: &Vector2<f64>,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let (x1, x2) = (Vector3::new(m1.x, m1.y, 1.0), Vector3::new(m2.x, m2.y, 1.0));
    let e1 = e * x1;
    let e2 = e.transpose() * x2;
    let et: Matrix2<f64> = e.fixed_view::<2, 2>(0, 0).into_owned();
    // Lindstrom's x, x' are (m2, m1): n = S E x', n' = S Eᵀ x.
    let mut n = Vector2::new(e1.x, e1.y);
    let mut n1 = Vector2::new(e2.x, e2.y);
    let a = n.dot(&(et * n1));
    let b = 0.5 * (n.norm_squared() + n1.norm_squared());
    let c = x2.dot(&e1);
    let disc = b * b - a * c;
    if !(disc >= 0.0 && b > 0.0) {
        return None;
    }
    let d = disc.sqrt();
    let mut lambda = c / (b + d);
    let (dx2, dx1) = (n * lambda, n1 * lambda);
    n -= et * dx1;
    n1 -= et.transpose() * dx2;
    let nn = n.norm_squared() + n1.norm_squared();
    if nn.is_nan() || nn <= 0.0 {
        return None;
    }
    lambda *= 2.0 * d / nn;
    let (c1, c2) = (m1 - n1 * lambda, m2 - n * lambda);
    c1.iter().chain(c2.iter()).all(|v| v.is_finite()).then_some((c1, c2))
}

/// Triangulate points seen by two calibrated cameras (a stereo rig): eq. 5 on undistorted normalised
/// coordinates. With `refine_iterations` > 0 the result is the reprojection-error optimum: the
/// points are first moved onto their optimal epipolar match ([`correct_to_epipolar`]), which makes
/// eq. 5 exact; where that correction is undefined, up to `refine_iterations` of Gauss–Newton
/// ([`refine_point`]) from eq. 5 on the measured points instead. Points are in the world frame of the rig;
/// `None` where a pixel cannot be undistorted, the rays are parallel, or the point is behind a camera.
pub fn triangulate_pixels(
    left: &Camera,
    right: &Camera,
    px_left: &[Vector2<f64>],
    px_right: &[Vector2<f64>],
    refine_iterations: usize,
) -> Result<TriangulatedPoints> {
    if px_left.len() != px_right.len() {
        return Err(ReconError::LengthMismatch {
            what: "stereo triangulation",
            a: px_left.len(),
            b: px_right.len(),
        });
    }
    let p1 = rt_matrix(&left.rotation, &left.translation);
    let p2 = rt_matrix(&right.rotation, &right.translation);
    // The right view relative to the left: X₂ = R X₁ + t, E = [t]× R.
    let r = right.rotation * left.rotation.inverse();
    let e = skew(&(right.translation - r * left.translation)) * r.matrix();
    Ok(px_left
        .iter()
        .zip(px_right)
        .map(|(a, b)| {
            let (na, nb) = (left.normalise(*a)?, right.normalise(*b)?);
            let optimal = (refine_iterations > 0)
                .then(|| correct_to_epipolar(&e, &na, &nb))
                .flatten()
                .and_then(|(ca, cb)| triangulate(&p1, &p2, &ca, &cb));
            let m = match optimal {
                Some(m) => m,
                None if refine_iterations > 0 => {
                    let m = triangulate(&p1, &p2, &na, &nb)?;
                    refine_point(&[(p1, na), (p2, nb)], &m, refine_iterations)
                }
                None => triangulate(&p1, &p2, &na, &nb)?,
            };
            (left.to_camera_frame(&m).z > 0.0 && right.to_camera_frame(&m).z > 0.0).then_some(m)
        })
        .collect())
}
