//! The 2-D feature vector Φ (paper §II-C, §IV step 1): the relative displacement of each tracked
//! landmark from the subject's neutral ("standard static") shape, after removing in-plane pose.
//!
//! Each frame's 70 points (iBUG 68 + two irises; eye-contour centroids stand in for missing irises)
//! are mapped onto the neutral shape by the least-squares similarity fitted on the rigid points
//! (eye corners and nose), then Φ = (aligned − neutral) / inter-ocular distance of the neutral shape,
//! 140 values, followed by the similarity's rotation angle and log-scale (head roll and distance
//! are FAPs too, and aligning removes them from the displacements).

use serde::{Deserialize, Serialize};
use track::{Irises, Landmarks68, Point2, Similarity2};

/// Points used to fit the alignment: eye corners, nose bridge and nose base (they move little with
/// expression).
pub const RIGID_POINTS: [usize; 14] = [36, 39, 42, 45, 27, 28, 29, 30, 31, 32, 33, 34, 35, 0];

/// Length of Φ.
pub const PHI_LEN: usize = 70 * 2 + 2;

/// The 70 points of one frame: 68 landmarks then the left and right iris.
pub fn frame_points(l: &Landmarks68, irises: Option<&Irises>) -> Option<Vec<Point2>> {
    if l.points.len() != Landmarks68::COUNT
        || l.points.iter().any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return None;
    }
    let centroid = |r: std::ops::Range<usize>| {
        let n = r.len() as f32;
        let (sx, sy) = r.fold((0.0, 0.0), |(x, y), i| (x + l.points[i][0], y + l.points[i][1]));
        [sx / n, sy / n]
    };
    // Subject's left eye is iBUG 42..47 (image right in a frontal view).
    let (left, right) = match irises {
        Some(i) => (i.left, i.right),
        None => (centroid(42..48), centroid(36..42)),
    };
    let mut pts = l.points.clone();
    pts.push(left);
    pts.push(right);
    Some(pts)
}

/// A subject's neutral shape, the origin of Φ.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NeutralShape {
    pub points: Vec<Point2>,
    pub inter_ocular: f32,
}

impl NeutralShape {
    pub fn new(points: Vec<Point2>) -> Option<NeutralShape> {
        if points.len() != 70 {
            return None;
        }
        let (a, b) = (points[36], points[45]);
        let iod = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        (iod.is_finite() && iod > 1.0).then_some(NeutralShape { points, inter_ocular: iod })
    }

    /// Φ for one frame's 70 points, or `None` when the shape cannot be aligned.
    pub fn phi(&self, pts: &[Point2]) -> Option<Vec<f64>> {
        if pts.len() != 70 {
            return None;
        }
        let from: Vec<Point2> = RIGID_POINTS[..13].iter().map(|&i| pts[i]).collect();
        let to: Vec<Point2> = RIGID_POINTS[..13].iter().map(|&i| self.points[i]).collect();
        let sim = Similarity2::fit(&from, &to, None)?;
        let mut out = Vec::with_capacity(PHI_LEN);
        let iod = self.inter_ocular as f64;
        for (p, n) in pts.iter().zip(&self.points) {
            let q = sim.apply(*p);
            out.push((q[0] - n[0]) as f64 / iod);
            out.push((q[1] - n[1]) as f64 / iod);
        }
        // The frame→neutral map undoes the head's in-plane rotation and scale; report the head's own.
        out.push(-sim.angle());
        out.push(-sim.scale().ln());
        Some(out)
    }
}

/// Φ of every frame of a landmark track (68 points per frame) against the track's own frame
/// `neutral`. Irises are not used (eye-contour centroids stand in), so Φ is the same whether the
/// tracker reports irises or not. Frames without landmarks, or with landmarks that cannot be aligned,
/// give `None`; an unusable neutral frame is an error naming it.
pub fn track_phi(frames: &[Option<&[Point2]>], neutral: usize) -> Result<Vec<Option<Vec<f64>>>, String> {
    let pts = |l: &[Point2]| frame_points(&Landmarks68 { points: l.to_vec() }, None);
    let n = frames
        .get(neutral)
        .ok_or_else(|| format!("neutral frame {neutral} is past the last frame ({})", frames.len()))?
        .ok_or_else(|| format!("neutral frame {neutral} has no landmarks"))?;
    let shape = pts(n).and_then(NeutralShape::new).ok_or_else(|| {
        format!("neutral frame {neutral}: landmarks not 68 finite points with distinct eye corners")
    })?;
    Ok(frames.iter().map(|f| f.and_then(pts).and_then(|p| shape.phi(&p))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face() -> Landmarks68 {
        Landmarks68 {
            points: (0..68)
                .map(|i| [100.0 + (i % 17) as f32 * 7.0, 100.0 + (i / 17) as f32 * 15.0 + (i % 5) as f32])
                .collect(),
        }
    }

    #[test]
    fn neutral_has_zero_phi_and_rotation_shows_only_in_the_pose_terms() {
        let l = face();
        let n = NeutralShape::new(frame_points(&l, None).unwrap()).unwrap();
        let phi = n.phi(&frame_points(&l, None).unwrap()).unwrap();
        assert_eq!(phi.len(), PHI_LEN);
        assert!(phi.iter().all(|v| v.abs() < 1e-5));
        let t = Similarity2 { a: 0.9 * 0.2f64.cos(), b: 0.9 * 0.2f64.sin(), tx: 30.0, ty: 5.0 };
        let moved = Landmarks68 { points: l.points.iter().map(|&p| t.apply(p)).collect() };
        let phi = n.phi(&frame_points(&moved, None).unwrap()).unwrap();
        assert!(phi[..140].iter().all(|v| v.abs() < 1e-4));
        assert!((phi[140] - 0.2).abs() < 1e-5 && (phi[141] - 0.9f64.ln()).abs() < 1e-5);
    }

    #[test]
    fn bad_shapes_are_refused() {
        let mut l = face();
        l.points[3] = [f32::NAN, 0.0];
        assert!(frame_points(&l, None).is_none());
        assert!(NeutralShape::new(vec![[0.0, 0.0]; 70]).is_none());
    }
}
