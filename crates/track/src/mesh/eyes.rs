//! How open an eye is, from the iris model's eye contour or from 68 iBUG points, and whether its iris
//! can be seen: the eye aspect ratio (Soukupová and Čech's EAR: mean lid opening over the corner
//! distance) and the iris visibility that the mesh tracker reports as each iris's confidence.
//!
//! The iris model's 71 points begin with the eye itself in MediaPipe's order (its
//! `UpdateFaceLandmarksCalculator` layout): 0..=8 the lower lid from the outer corner (0) to the inner
//! corner (8), 9..=15 the upper lid from outer to inner without the corners; the rest are rings round
//! the eye and the brow.

use crate::landmarks::Point2;

/// Contour indices of the outer and inner eye corners.
pub const CONTOUR_CORNERS: (usize, usize) = (0, 8);
/// Contour index pairs (lower lid, upper lid) facing each other at a third, the middle and two
/// thirds of the eye: the mesh vertices 144/160, 145/159 and 153/158.
pub const CONTOUR_LID_PAIRS: [(usize, usize); 3] = [(3, 11), (4, 12), (5, 13)];

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn xy(p: &[f32; 3]) -> [f32; 2] {
    [p[0], p[1]]
}

/// The eye aspect ratio of an iris-model eye contour (pixels): the lid openings at a third and two
/// thirds of the eye (the pairs of the 68-point EAR) over twice the corner distance. `None` for a
/// contour of fewer than 16 points or a degenerate eye.
pub fn contour_eye_aspect_ratio(contour: &[[f32; 3]]) -> Option<f32> {
    if contour.len() < 16 {
        return None;
    }
    let (a, b) = CONTOUR_CORNERS;
    let width = dist(xy(&contour[a]), xy(&contour[b]));
    let [p, _, q] = CONTOUR_LID_PAIRS;
    let open = dist(xy(&contour[p.0]), xy(&contour[p.1])) + dist(xy(&contour[q.0]), xy(&contour[q.1]));
    (width > 1e-3).then(|| open / (2.0 * width))
}

/// The eye aspect ratio of the 68 iBUG points, for the subject's right eye (`right`: points 36–41)
/// or left eye (42–47): `(|p1 - p5| + |p2 - p4|) / (2 |p0 - p3|)` over the eye's six points.
pub fn ibug_eye_aspect_ratio(points: &[Point2], right: bool) -> Option<f32> {
    let o = if right { 36 } else { 42 };
    let e = points.get(o..o + 6)?;
    let width = dist(e[0], e[3]);
    (width > 1e-3).then(|| (dist(e[1], e[5]) + dist(e[2], e[4])) / (2.0 * width))
}

/// The mean distance of the four iris-edge points from the centre (the first of the five).
pub fn iris_radius(iris: &[[f32; 3]]) -> f32 {
    let Some(c) = iris.first() else {
        return 0.0;
    };
    let edge = &iris[1..];
    if edge.is_empty() {
        return 0.0;
    }
    edge.iter().map(|p| dist(xy(p), xy(c))).sum::<f32>() / edge.len() as f32
}

/// Lid opening over iris diameter at or below which the iris counts as hidden (visibility 0). Set from
/// the blinks of `tests/fixtures/blinks.json` (frames labelled by looking): shut eyes measure up to
/// 0.34, open eyes from 0.73.
pub const HIDDEN_OPENING: f32 = 0.35;
/// Lid opening over iris diameter at or above which the iris counts as fully seen (visibility 1).
pub const SEEN_OPENING: f32 = 0.65;

/// 0–1, how much of the iris the lids leave visible: the lid opening at the eye's middle
/// ([`CONTOUR_LID_PAIRS`]' middle pair) over the iris diameter ([`iris_radius`] × 2), mapped linearly
/// from [`HIDDEN_OPENING`] (0) to [`SEEN_OPENING`] (1). The iris model places an iris in a shut eye as
/// well; this is what says it cannot be seen.
pub fn iris_visibility(contour: &[[f32; 3]], iris: &[[f32; 3]]) -> f32 {
    let diameter = 2.0 * iris_radius(iris);
    if contour.len() < 16 || diameter.is_nan() || diameter <= 1e-3 {
        return 0.0;
    }
    let (lo, up) = CONTOUR_LID_PAIRS[1];
    let opening = dist(xy(&contour[lo]), xy(&contour[up])) / diameter;
    ((opening - HIDDEN_OPENING) / (SEEN_OPENING - HIDDEN_OPENING)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An eye 30 px wide whose lids are `gap` px apart, with an iris of radius 5.
    fn eye(gap: f32) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let mut c = vec![[0.0f32; 3]; 71];
        for (k, p) in c.iter_mut().enumerate().take(9) {
            *p = [30.0 * k as f32 / 8.0, gap / 2.0, 0.0];
        }
        for (k, p) in c.iter_mut().enumerate().take(16).skip(9) {
            *p = [30.0 * (k - 8) as f32 / 8.0, -gap / 2.0, 0.0];
        }
        (c[0][1], c[8][1]) = (0.0, 0.0);
        let iris =
            vec![[15.0, 0.0, 0.0], [20.0, 0.0, 0.0], [15.0, -5.0, 0.0], [10.0, 0.0, 0.0], [15.0, 5.0, 0.0]];
        (c, iris)
    }

    #[test]
    fn aspect_ratio_and_visibility_follow_the_lid_opening() {
        let (open, iris) = eye(9.0);
        assert!((contour_eye_aspect_ratio(&open).unwrap() - 0.3).abs() < 1e-5);
        assert!((iris_radius(&iris) - 5.0).abs() < 1e-6);
        assert_eq!(iris_visibility(&open, &iris), 1.0);
        let (shut, _) = eye(1.5);
        assert!((contour_eye_aspect_ratio(&shut).unwrap() - 0.05).abs() < 1e-5);
        assert_eq!(iris_visibility(&shut, &iris), 0.0);
        let (half, _) = eye(5.0);
        assert!((iris_visibility(&half, &iris) - 0.5).abs() < 1e-5);
        assert_eq!(contour_eye_aspect_ratio(&open[..10]), None);
    }

    #[test]
    fn ibug_aspect_ratio_of_a_regular_eye() {
        let mut p = vec![[0.0f32, 0.0]; 68];
        let eye = [[0.0, 0.0], [10.0, -3.0], [20.0, -3.0], [30.0, 0.0], [20.0, 3.0], [10.0, 3.0]];
        p[42..48].copy_from_slice(&eye);
        assert!((ibug_eye_aspect_ratio(&p, false).unwrap() - 0.2).abs() < 1e-6);
        assert_eq!(ibug_eye_aspect_ratio(&p, true), None);
    }
}
