//! The enhanced active shape model (paper §III-C; Cootes et al. 1995, and the paper's ref. [22], Wang,
//! Shan, Gao & Cao 2002): a PCA point-distribution model of the 68-point shape plus, for every point and
//! every pyramid level, a Gaussian model of the grey-level profile across the contour; fitting alternates
//! a local profile search along each point's normal with a projection onto the shape model, coarse to
//! fine.
//!
//! The paper's two enhancements, both here:
//! - **initialisation from the coarse organs**: [`AsmModel::fit_from`] starts from any initial shape —
//!   the detector box's mean shape ([`AsmModel::fit_in_box`]) or the shape the coarse-to-fine organ
//!   locator ([`crate::c2f`]) builds from the irises, nose and lips — and [`AsmModel::fit_from`] can hold
//!   those located organs as anchors (region constraints on the search);
//! - **edge-based profiles for the face contour**: the 17 jaw points model the profile of the gradient
//!   magnitude (the contour lies on a strong edge) instead of the normalised grey-level derivative the
//!   inner points use.
//!
//! Geometry: every face is warped by a similarity to a canonical frame ([`CANON_SIZE`]² pixels, the
//! mean shape at [`CANON_RADIUS`] pixels RMS radius, about 60 px between the outer eye corners — the
//! paper's database scale), so profiles are learnt and searched at one scale; pyramid level `l` halves
//! it `l` times.
//!
//! `mpeg4face train-asm DIR -o asm.json` learns a model from `.pts` annotations; the committed
//! [`DEFAULT_MODEL_JSON`] was learnt on the LFPW train images whose index is not a multiple of 4, so the
//! other quarter is held out for `eval-landmarks --method asm --holdout 4`.
//!
//! Measured (`mpeg4face eval-landmarks ../shared/data/landmarks/lfpw-train --holdout 4 --method M`, the
//! 202 held-out images, detector HOG then SeetaFace, 201 found; NME by the outer eye corners):
//!
//! | method | NME68 mean / median | NME51 | failures > 8% | E (px, IOD ≈ 102 px) |
//! |---|---|---|---|---|
//! | ERT (dlib's model) | 2.87% / 2.53% | 2.35% | 1.0% | 2.89 |
//! | mean shape in the box (no search) | 16.58% / 15.74% | — | — | — |
//! | this ASM (profiles of 17 samples, 3 levels) | 12.18% / 10.81% | 8.93% | 75.1% | 12.19 |
//! | the same with profiles of 9 samples | 14.52% / 12.67% | 10.89% | 93.0% | 14.54 |
//! | coarse-to-fine + ASM ([`crate::c2f`]) | 24.32% / 16.30% | 19.53% | 77.1% | 23.96 |
//!
//! The ASM improves on its start but stays far from the ERT and from the paper's figure (E = 2.59 px at
//! ~60 px eye distance, ≈ 4.3%, on their own 300-face database with 103 points, leave-one-out): its
//! profile search from a detector box converges only part of the way. (dlib's ERT was trained on
//! 300-W, which includes LFPW train, so its figure here is not held out.)

use std::path::Path;

use image::{GrayImage, RgbImage};
use serde::{Deserialize, Serialize};

use crate::detect::adapter::dlib_box_from_landmarks;
use crate::detect::eval::annotated_images;
use crate::landmarks::{FaceBox, Point2};
use crate::shape::Similarity2;
use crate::tracker::pca::ShapePca;

/// Side of the canonical face image, pixels.
pub const CANON_SIZE: u32 = 224;
/// RMS radius of the mean shape in the canonical frame, pixels.
pub const CANON_RADIUS: f32 = 52.0;
/// The committed model (LFPW train, 3 of every 4 images).
pub const DEFAULT_MODEL_JSON: &str = include_str!("../../models/asm_lfpw68.json");

const N: usize = 68;
const JAW: std::ops::Range<usize> = 0..17;

/// The 68-point contours, for the normals: open chains and closed loops.
const CHAINS: &[(std::ops::Range<usize>, bool)] = &[
    (0..17, false),
    (17..22, false),
    (22..27, false),
    (27..31, false),
    (31..36, false),
    (36..42, true),
    (42..48, true),
    (48..60, true),
    (60..68, true),
];

#[derive(Debug, thiserror::Error)]
pub enum AsmError {
    #[error("ASM model: {0}")]
    Invalid(String),
    #[error("ASM model JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("{0}")]
    Data(String),
}

/// The Gaussian model of one point's profile at one level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileModel {
    pub mean: Vec<f32>,
    /// Inverse covariance, row-major.
    pub inv_cov: Vec<f32>,
}

/// Settings of the search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AsmSearch {
    /// Offsets searched either side of a point along its normal, level pixels.
    pub range: usize,
    /// Iterations per level.
    pub iterations: usize,
    /// Shape coefficients are clamped to ± this many standard deviations.
    pub clamp_sd: f64,
}

impl Default for AsmSearch {
    fn default() -> Self {
        AsmSearch { range: 3, iterations: 6, clamp_sd: 3.0 }
    }
}

/// The trained model (see the module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AsmModel {
    pub version: u32,
    pub source: String,
    pub samples: usize,
    pub shape: ShapePca,
    /// Profile half-length `k`: profiles have `2k + 1` samples.
    pub half_length: usize,
    /// `profiles[level][point]`, level 0 the finest.
    pub profiles: Vec<Vec<ProfileModel>>,
    /// Mean shape in the dlib-convention face box's unit frame (box corners at (0,0) and (1,1)), the
    /// initial shape for a detected face.
    pub box_mean: Vec<Point2>,
    pub search: AsmSearch,
    /// Fisher's discriminant of lip against skin colour (paper §III-B), learnt on the same faces, for
    /// the coarse-to-fine locator ([`crate::c2f`]).
    pub lip_fisher: crate::c2f::LipFisher,
}

/// The canonical-frame image pyramid of one face: grey levels and, per level, gradient magnitudes.
struct Pyramid {
    grey: Vec<Plane>,
    edges: Vec<Plane>,
}

#[derive(Clone)]
struct Plane {
    w: usize,
    h: usize,
    pix: Vec<f32>,
}

impl Plane {
    fn at(&self, x: f32, y: f32) -> f32 {
        let x = x.clamp(0.0, (self.w - 1) as f32);
        let y = y.clamp(0.0, (self.h - 1) as f32);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.w - 1), (y0 + 1).min(self.h - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let g = |xx: usize, yy: usize| self.pix[yy * self.w + xx];
        (g(x0, y0) * (1.0 - fx) + g(x1, y0) * fx) * (1.0 - fy)
            + (g(x0, y1) * (1.0 - fx) + g(x1, y1) * fx) * fy
    }

    fn half(&self) -> Plane {
        let (w, h) = (self.w / 2, self.h / 2);
        let mut pix = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let g = |dx: usize, dy: usize| self.pix[(2 * y + dy) * self.w + 2 * x + dx];
                pix[y * w + x] = (g(0, 0) + g(1, 0) + g(0, 1) + g(1, 1)) / 4.0;
            }
        }
        Plane { w, h, pix }
    }

    fn gradient_magnitude(&self) -> Plane {
        let (w, h) = (self.w, self.h);
        let mut pix = vec![0.0; w * h];
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let gx = self.pix[y * w + x + 1] - self.pix[y * w + x - 1];
                let gy = self.pix[(y + 1) * w + x] - self.pix[(y - 1) * w + x];
                pix[y * w + x] = gx.hypot(gy);
            }
        }
        Plane { w, h, pix }
    }
}

fn bilinear(img: &GrayImage, x: f32, y: f32) -> f32 {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let x = x.clamp(0.0, (w - 1) as f32);
    let y = y.clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let g = |xx: i64, yy: i64| img.get_pixel(xx as u32, yy as u32)[0] as f32;
    (g(x0, y0) * (1.0 - fx) + g(x1, y0) * fx) * (1.0 - fy) + (g(x0, y1) * (1.0 - fx) + g(x1, y1) * fx) * fy
}

/// The similarity taking image points `shape` onto the canonical mean shape.
fn canonical_pose(pca: &ShapePca, shape: &[Point2]) -> Option<Similarity2> {
    let c = CANON_SIZE as f32 / 2.0;
    let target: Vec<Point2> =
        pca.mean.iter().map(|p| [p[0] * CANON_RADIUS + c, p[1] * CANON_RADIUS + c]).collect();
    Similarity2::fit(shape, &target, None)
}

/// Warps `grey` into the canonical frame by `to_canon` (image → canonical) and builds the pyramid.
fn pyramid(grey: &GrayImage, to_canon: &Similarity2, levels: usize) -> Option<Pyramid> {
    let inv = to_canon.inverse()?;
    let s = inv.scale() as f32;
    let n = CANON_SIZE as usize;
    let mut pix = vec![0.0; n * n];
    // Image pixels per canonical pixel above 1.5: average 2×2 samples so the warp does not alias.
    let sub: &[(f32, f32)] =
        if s > 1.5 { &[(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] } else { &[(0.0, 0.0)] };
    for y in 0..n {
        for x in 0..n {
            let mut acc = 0.0;
            for &(dx, dy) in sub {
                let p = inv.apply([x as f32 + dx, y as f32 + dy]);
                acc += bilinear(grey, p[0], p[1]);
            }
            pix[y * n + x] = acc / sub.len() as f32;
        }
    }
    let mut g = vec![Plane { w: n, h: n, pix }];
    for _ in 1..levels {
        let next = g.last().expect("one level").half();
        g.push(next);
    }
    let edges = g.iter().map(Plane::gradient_magnitude).collect();
    Some(Pyramid { grey: g, edges })
}

/// Unit normals of the 68-point contours at `shape`.
fn normals(shape: &[Point2]) -> Vec<[f32; 2]> {
    let mut out = vec![[1.0, 0.0]; N];
    for (range, closed) in CHAINS {
        let (a, b) = (range.start, range.end);
        let len = b - a;
        #[allow(clippy::needless_range_loop)]
        for i in a..b {
            let k = i - a;
            let prev = if k > 0 {
                i - 1
            } else if *closed {
                b - 1
            } else {
                i
            };
            let next = if k + 1 < len {
                i + 1
            } else if *closed {
                a
            } else {
                i
            };
            let (dx, dy) = (shape[next][0] - shape[prev][0], shape[next][1] - shape[prev][1]);
            let l = dx.hypot(dy);
            if l > 1e-6 {
                out[i] = [-dy / l, dx / l];
            }
        }
    }
    out
}

/// The profile of point `i` at canonical position `p` (level-0 pixels) along `n`, offset by `d` level
/// pixels, at level `level`.
fn profile(pyr: &Pyramid, level: usize, i: usize, p: Point2, n: [f32; 2], d: f32, k: usize) -> Vec<f32> {
    let f = 1.0 / (1u32 << level) as f32;
    let (cx, cy) = (p[0] * f + d * n[0], p[1] * f + d * n[1]);
    let k = k as isize;
    let mut g: Vec<f32> = if JAW.contains(&i) {
        let plane = &pyr.edges[level];
        (-k..=k).map(|j| plane.at(cx + j as f32 * n[0], cy + j as f32 * n[1])).collect()
    } else {
        let plane = &pyr.grey[level];
        let v: Vec<f32> =
            (-k - 1..=k + 1).map(|j| plane.at(cx + j as f32 * n[0], cy + j as f32 * n[1])).collect();
        (1..v.len() - 1).map(|j| v[j + 1] - v[j - 1]).collect()
    };
    let s: f32 = g.iter().map(|x| x.abs()).sum::<f32>() + 1e-3;
    for x in g.iter_mut() {
        *x /= s;
    }
    g
}

/// Inverse of a symmetric positive-definite matrix by Gauss–Jordan elimination with partial pivoting.
pub(crate) fn invert(mut a: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for c in 0..n {
        let p = (c..n).max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))?;
        if a[p * n + c].abs() < 1e-12 {
            return None;
        }
        for k in 0..n {
            a.swap(c * n + k, p * n + k);
            inv.swap(c * n + k, p * n + k);
        }
        let d = a[c * n + c];
        for k in 0..n {
            a[c * n + k] /= d;
            inv[c * n + k] /= d;
        }
        for r in 0..n {
            if r != c {
                let f = a[r * n + c];
                if f != 0.0 {
                    for k in 0..n {
                        a[r * n + k] -= f * a[c * n + k];
                        inv[r * n + k] -= f * inv[c * n + k];
                    }
                }
            }
        }
    }
    Some(inv)
}

impl ProfileModel {
    fn cost(&self, g: &[f32]) -> f32 {
        let n = self.mean.len();
        let d: Vec<f32> = g.iter().zip(&self.mean).map(|(a, b)| a - b).collect();
        let mut s = 0.0;
        for r in 0..n {
            let row = &self.inv_cov[r * n..(r + 1) * n];
            s += d[r] * row.iter().zip(&d).map(|(a, b)| a * b).sum::<f32>();
        }
        s
    }
}

/// Which images of a folder take part: all, only the held-out ones (index multiple of `k`), or the rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    All,
    HeldOut(usize),
    Training(usize),
}

impl Split {
    pub fn keeps(&self, index: usize) -> bool {
        match *self {
            Split::All => true,
            Split::HeldOut(k) => k > 0 && index.is_multiple_of(k),
            Split::Training(k) => k == 0 || !index.is_multiple_of(k),
        }
    }
}

impl AsmModel {
    pub const VERSION: u32 = 1;

    /// The committed model ([`DEFAULT_MODEL_JSON`]).
    pub fn default_model() -> Result<Self, AsmError> {
        Self::from_json(DEFAULT_MODEL_JSON)
    }

    pub fn from_json(text: &str) -> Result<Self, AsmError> {
        let m: AsmModel = serde_json::from_str(text)?;
        m.validate()?;
        Ok(m)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an ASM model serialises")
    }

    /// Checks sizes and finiteness.
    pub fn validate(&self) -> Result<(), AsmError> {
        let bad = |m: String| Err(AsmError::Invalid(m));
        if self.version != Self::VERSION {
            return bad(format!("version {} (expected {})", self.version, Self::VERSION));
        }
        self.shape.validate().map_err(|e| AsmError::Invalid(e.to_string()))?;
        if self.box_mean.len() != N || self.box_mean.iter().flatten().any(|v| !v.is_finite()) {
            return bad(format!("box_mean has {} points (expected {N} finite)", self.box_mean.len()));
        }
        if self.profiles.is_empty() || self.profiles.len() > 5 {
            return bad(format!("{} pyramid levels (expected 1 to 5)", self.profiles.len()));
        }
        let len = 2 * self.half_length + 1;
        if self.half_length == 0 || self.half_length > 20 {
            return bad(format!("profile half-length {}", self.half_length));
        }
        for (l, level) in self.profiles.iter().enumerate() {
            if level.len() != N {
                return bad(format!("level {l} has {} profile models (expected {N})", level.len()));
            }
            for (i, p) in level.iter().enumerate() {
                if p.mean.len() != len
                    || p.inv_cov.len() != len * len
                    || p.mean.iter().chain(&p.inv_cov).any(|v| !v.is_finite())
                {
                    return bad(format!(
                        "level {l} point {i}: profile model of the wrong size or not finite"
                    ));
                }
            }
        }
        if !self.lip_fisher.is_valid() {
            return bad(format!("lip Fisher discriminant {:?}", self.lip_fisher));
        }
        if self.search.range == 0 || self.search.range > 20 || self.search.iterations > 100 {
            return bad(format!("search settings {:?}", self.search));
        }
        Ok(())
    }

    pub fn levels(&self) -> usize {
        self.profiles.len()
    }

    /// Learns a model from every image with a `.pts` in `dir` that `split` keeps.
    pub fn train_from_dir(
        dir: &Path,
        split: Split,
        modes: usize,
        levels: usize,
        half_length: usize,
    ) -> Result<Self, AsmError> {
        let all = annotated_images(dir, None).map_err(|e| AsmError::Data(e.to_string()))?;
        let faces: Vec<_> =
            all.into_iter().enumerate().filter(|(i, _)| split.keeps(*i)).map(|(_, a)| a).collect();
        if faces.iter().any(|a| a.points.len() != N) {
            return Err(AsmError::Data(format!("{}: every .pts must have {N} points", dir.display())));
        }
        let shapes: Vec<Vec<Point2>> = faces.iter().map(|a| a.points.clone()).collect();
        let shape = ShapePca::train(&shapes, modes, &format!("{} ({:?})", dir.display(), split))
            .map_err(|e| AsmError::Data(e.to_string()))?;
        let len = 2 * half_length + 1;
        // Per level and point: sum and sum of outer products.
        let mut sums = vec![vec![(vec![0.0f64; len], vec![0.0f64; len * len]); N]; levels];
        let mut box_sum = vec![[0.0f64; 2]; N];
        let mut used = 0usize;
        let mut fisher = crate::c2f::FisherStats::default();
        for a in &faces {
            let rgb = image::open(&a.image)
                .map_err(|e| AsmError::Data(format!("{}: {e}", a.image.display())))?
                .to_rgb8();
            fisher.add_face(&rgb, &a.points);
            let img = crate::ert::grey_like_dlib(&rgb);
            let Some(pose) = canonical_pose(&shape, &a.points) else { continue };
            let Some(pyr) = pyramid(&img, &pose, levels) else { continue };
            let Some(b) = dlib_box_from_landmarks(&a.points) else { continue };
            let canon: Vec<Point2> = a.points.iter().map(|&p| pose.apply(p)).collect();
            let nrm = normals(&canon);
            for (l, level) in sums.iter_mut().enumerate() {
                for (i, (s, ss)) in level.iter_mut().enumerate() {
                    let g = profile(&pyr, l, i, canon[i], nrm[i], 0.0, half_length);
                    for r in 0..len {
                        s[r] += g[r] as f64;
                        for c in 0..len {
                            ss[r * len + c] += g[r] as f64 * g[c] as f64;
                        }
                    }
                }
            }
            for (acc, p) in box_sum.iter_mut().zip(&a.points) {
                acc[0] += ((p[0] - b.left) / b.width) as f64;
                acc[1] += ((p[1] - b.top) / b.height) as f64;
            }
            used += 1;
        }
        if used < 10 {
            return Err(AsmError::Data(format!("{}: only {used} usable training faces", dir.display())));
        }
        let n = used as f64;
        let mut profiles = Vec::new();
        for level in &sums {
            let mut models = Vec::new();
            for (s, ss) in level {
                let mean: Vec<f64> = s.iter().map(|v| v / n).collect();
                let mut cov: Vec<f64> =
                    (0..len * len).map(|rc| ss[rc] / n - mean[rc / len] * mean[rc % len]).collect();
                let tr: f64 = (0..len).map(|r| cov[r * len + r]).sum::<f64>() / len as f64;
                for r in 0..len {
                    cov[r * len + r] += 0.05 * tr + 1e-9;
                }
                let inv =
                    invert(cov, len).ok_or_else(|| AsmError::Data("singular profile covariance".into()))?;
                models.push(ProfileModel {
                    mean: mean.iter().map(|&v| v as f32).collect(),
                    inv_cov: inv.iter().map(|&v| v as f32).collect(),
                });
            }
            profiles.push(models);
        }
        let m = AsmModel {
            version: Self::VERSION,
            source: format!("{} ({split:?}), {used} faces", dir.display()),
            samples: used,
            shape,
            half_length,
            profiles,
            box_mean: box_sum.iter().map(|p| [(p[0] / n) as f32, (p[1] / n) as f32]).collect(),
            search: AsmSearch::default(),
            lip_fisher: fisher
                .finish()
                .ok_or_else(|| AsmError::Data("no lip or skin pixels to learn from".into()))?,
        };
        m.validate()?;
        Ok(m)
    }

    /// The model's mean shape placed in a dlib-convention face box.
    pub fn initial_shape(&self, face: &FaceBox) -> Vec<Point2> {
        self.box_mean.iter().map(|p| [face.left + p[0] * face.width, face.top + p[1] * face.height]).collect()
    }

    /// Fits the model in a detected (dlib-convention) face box.
    pub fn fit_in_box(&self, grey: &GrayImage, face: &FaceBox) -> Vec<Point2> {
        let init = self.initial_shape(face);
        self.fit_from(grey, &init, &[], self.levels())
    }

    /// Fits from the initial image shape `init`, starting at pyramid level `start_levels − 1` (fewer
    /// levels for a good initialisation). `anchors` are located organ points `(index, position, weight
    /// 0..1)` that pull their landmarks towards them at every iteration (region constraints).
    pub fn fit_from(
        &self,
        grey: &GrayImage,
        init: &[Point2],
        anchors: &[(usize, Point2, f32)],
        start_levels: usize,
    ) -> Vec<Point2> {
        if init.len() != N || grey.width() < 2 || grey.height() < 2 {
            return init.to_vec();
        }
        let Some(to_canon) = canonical_pose(&self.shape, init) else { return init.to_vec() };
        let Some(pyr) = pyramid(grey, &to_canon, self.levels()) else { return init.to_vec() };
        let Some(back) = to_canon.inverse() else { return init.to_vec() };
        let anchors: Vec<(usize, Point2, f32)> = anchors
            .iter()
            .filter(|a| a.0 < N)
            .map(|&(i, p, w)| (i, to_canon.apply(p), w.clamp(0.0, 1.0)))
            .collect();
        let mut x: Vec<Point2> = init.iter().map(|&p| to_canon.apply(p)).collect();
        let k = self.half_length;
        let m = self.search.range as isize;
        for level in (0..start_levels.clamp(1, self.levels())).rev() {
            for _ in 0..self.search.iterations {
                let nrm = normals(&x);
                let f = (1u32 << level) as f32;
                let mut y = x.clone();
                let mut moved = 0;
                for i in 0..N {
                    let model = &self.profiles[level][i];
                    let best = (-m..=m)
                        .map(|d| (d, model.cost(&profile(&pyr, level, i, x[i], nrm[i], d as f32, k))))
                        .min_by(|a, b| a.1.total_cmp(&b.1))
                        .map_or(0, |b| b.0);
                    if best.unsigned_abs() as isize > m / 2 {
                        moved += 1;
                    }
                    y[i] = [x[i][0] + best as f32 * f * nrm[i][0], x[i][1] + best as f32 * f * nrm[i][1]];
                }
                for &(i, p, w) in &anchors {
                    y[i] = [y[i][0] * (1.0 - w) + p[0] * w, y[i][1] * (1.0 - w) + p[1] * w];
                }
                let Some(mut proj) = self.shape.project(&y) else { break };
                for (b, l) in proj.b.iter_mut().zip(&self.shape.eigenvalues) {
                    let lim = self.search.clamp_sd * l.sqrt();
                    *b = b.clamp(-lim, lim);
                }
                x = self.shape.reconstruct(&proj.pose, &proj.b);
                if moved * 10 < N {
                    break;
                }
            }
        }
        x.iter().map(|&p| back.apply(p)).collect()
    }

    /// Fits in an RGB image's face box (grey conversion included).
    pub fn fit_rgb(&self, rgb: &RgbImage, face: &FaceBox) -> Vec<Point2> {
        self.fit_in_box(&crate::detect::to_grey(rgb), face)
    }
}

#[cfg(test)]
mod tests;
