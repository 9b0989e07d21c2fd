//! A personal face from 3-D feature points and any number of calibrated views (paper §VII, Fig. 15:
//! "after determining the head motion, we then can reconstruct most of the MPEG-4 feature points in
//! 3-D space and generating the texture image from the video sequence"): the subject's 68 iBUG
//! landmarks in 3-D (in the subject's own face frame, some with a measured depth and some with only
//! x, y measured) carry the generic face to the subject by the global and local fit of §V — a
//! similarity into the generic frame, per-axis scales, then a 3-D biharmonic warp through every
//! feature point ([`super::rbf`]) — and the views texture it by multi-direction mapping
//! ([`super::view_atlas`]). Vertices move, topology does not, so the FDP binding stays valid.

use super::eval::similarity_fit;
use super::rbf::{Kernel, Rbf};
use super::skin_of;
use super::view::{inverse, View};
use super::view_atlas::{build_view_atlas, AtlasReport};
use crate::binding::{ibug68_fdp_recipe, BoundPoint};
use crate::error::{AnimateError, Result};
use crate::mesh::Similarity;
use crate::models::FaceModel;
use fba::FeaturePoint;
use serde::Serialize;
use std::collections::BTreeMap;

/// The subject's 68 landmarks in 3-D, in the subject's face frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SubjectPoints {
    /// iBUG order, any consistent unit.
    pub ibug68: Vec<[f32; 3]>,
    /// Whether each landmark's depth is measured (seen from two directions) or only assumed (its
    /// x, y measured, its depth taken from a generic face): only measured depths move the mesh in z.
    pub depth_measured: Vec<bool>,
}

/// Settings of [`personalize_from_views`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewsOptions {
    /// Apply the local (RBF) warp after the global fit.
    pub local: bool,
    /// Atlas width and height in texels.
    pub atlas_size: u32,
    /// Exponent of the cosine weight of each view (larger: each texel nearer to the single view
    /// that sees it most squarely; smaller: wider blends across seams).
    pub sharpness: f32,
}

impl Default for ViewsOptions {
    fn default() -> Self {
        ViewsOptions { local: true, atlas_size: 1024, sharpness: 6.0 }
    }
}

/// Figures of one fit from views.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ViewsReport {
    /// Feature points fitted (x, y), and those of them with a measured depth.
    pub points: usize,
    /// See `points`.
    pub points_with_depth: usize,
    /// Global x, y, z scales of the generic face (after the similarity into its frame).
    pub scale: [f32; 3],
    /// RMS 3-D distance (generic model units) of the globally fitted feature points from the
    /// subject's (depth included only where measured).
    pub rms_global: f32,
    /// The texture atlas: each view's share of the texels and what the model's own texture filled.
    pub atlas: AtlasReport,
}

/// A personal face fitted to 3-D points and textured from views.
pub struct ViewsFit {
    /// The personal face (generic model frame and size).
    pub model: FaceModel,
    /// Generic model frame → subject face frame.
    pub to_subject: Similarity,
    /// Figures.
    pub report: ViewsReport,
}

/// Personalise `generic` from the subject's 3-D landmarks and texture it from `views`.
///
/// 1. The feature points the 68 landmarks define ([`ibug68_fdp_recipe`]); a point's depth counts
///    as measured when all its landmarks' depths are.
/// 2. **Global fit**: a similarity (Umeyama) takes the subject's points with measured depth (all
///    points when fewer than 6 have one) into the generic model's frame and size; the generic face is
///    then scaled per axis (x, y from every point, z from those with measured depth, else kept) to
///    the subject's proportions.
/// 3. **Local fit**: the residual of every point is spread over the mesh by a 3-D biharmonic spline
///    (x, y everywhere; z where measured, 0 elsewhere so the sides keep the scaled generic depth).
///    Free-position points move with the warp.
/// 4. **Texture**: [`build_view_atlas`] in the generic face's UV layout, the views' cameras carried
///    into the model frame by the inverse of the similarity.
pub fn personalize_from_views(
    generic: &FaceModel,
    subject: &SubjectPoints,
    views: &[View],
    opts: &ViewsOptions,
) -> Result<ViewsFit> {
    let what = "subject's 3-D landmarks";
    if subject.ibug68.len() != 68 || subject.depth_measured.len() != 68 {
        return Err(AnimateError::invalid(what, format!("expected 68, got {}", subject.ibug68.len())));
    }
    if let Some(i) = subject.ibug68.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(AnimateError::invalid(what, format!("landmark {i} is not finite")));
    }
    if views.is_empty() {
        return Err(AnimateError::invalid("views", "at least one frame is needed for the texture"));
    }
    let (mut mesh, mut binding, synthetic_eyes, candide_eyes) = skin_of(generic);
    let generic_fdp = binding.positions(&mesh);
    let mut subj: BTreeMap<FeaturePoint, ([f32; 3], bool)> = BTreeMap::new();
    for (f, r) in ibug68_fdp_recipe() {
        if !generic_fdp.contains_key(&f) {
            continue;
        }
        let mut p = [0.0; 3];
        for &(i, w) in &r {
            for (pk, sk) in p.iter_mut().zip(subject.ibug68[i]) {
                *pk += w * sk;
            }
        }
        subj.insert(f, (p, r.iter().all(|&(i, _)| subject.depth_measured[i])));
    }
    let with_depth: Vec<FeaturePoint> = subj.iter().filter(|(_, v)| v.1).map(|(f, _)| *f).collect();
    if subj.len() < 10 {
        return Err(AnimateError::invalid(
            what,
            format!("{} feature points match the model's binding: need 10", subj.len()),
        ));
    }
    // --- global: the subject into the generic frame (through the points with measured depth when
    // there are enough), then per-axis scales of the generic face
    let align: Vec<FeaturePoint> =
        if with_depth.len() >= 6 { with_depth.clone() } else { subj.keys().copied().collect() };
    let src: Vec<[f32; 3]> = align.iter().map(|f| subj[f].0).collect();
    let dst: Vec<[f32; 3]> = align.iter().map(|f| generic_fdp[f]).collect();
    let to_generic = similarity_fit(&src, &dst);
    if !(to_generic.scale.is_finite() && to_generic.scale > 0.0) {
        return Err(AnimateError::invalid(what, "they are degenerate (no similarity to the model's points)"));
    }
    let q: BTreeMap<FeaturePoint, ([f32; 3], bool)> =
        subj.iter().map(|(f, (p, d))| (*f, (to_generic.apply(*p), *d))).collect();
    let centre = |keys: &mut dyn Iterator<Item = &FeaturePoint>| {
        let (mut s, mut n) = ([0.0f64; 3], 0.0f64);
        for f in keys {
            for k in 0..3 {
                s[k] += generic_fdp[f][k] as f64;
            }
            n += 1.0;
        }
        s.map(|v| (v / n.max(1.0)) as f32)
    };
    let g_c = centre(&mut q.keys());
    let q_c = {
        let (mut s, n) = ([0.0f64; 3], q.len() as f64);
        for (p, _) in q.values() {
            for k in 0..3 {
                s[k] += p[k] as f64;
            }
        }
        s.map(|v| (v / n) as f32)
    };
    let axis_scale = |k: usize, depth_only: bool| {
        let (mut sgq, mut sgg) = (0.0f64, 0.0f64);
        for (f, (p, d)) in &q {
            if depth_only && !d {
                continue;
            }
            let g = (generic_fdp[f][k] - g_c[k]) as f64;
            sgq += g * (p[k] - q_c[k]) as f64;
            sgg += g * g;
        }
        if sgg > 0.0 {
            (sgq / sgg) as f32
        } else {
            1.0
        }
    };
    let sz = if with_depth.len() >= 6 { axis_scale(2, true) } else { 1.0 };
    let s = [axis_scale(0, false), axis_scale(1, false), sz];
    if s.iter().any(|v| !(0.5..2.0).contains(v)) {
        return Err(AnimateError::invalid(
            what,
            format!(
                "the face's proportions are {:.2} × {:.2} × {:.2} the generic face's: the landmarks or the \
                 head poses are wrong",
                s[0], s[1], s[2]
            ),
        ));
    }
    let scale_p = |p: [f32; 3]| [0, 1, 2].map(|k| q_c[k] + s[k] * (p[k] - g_c[k]));
    for p in &mut mesh.positions {
        *p = scale_p(*p);
    }
    let mut free: Vec<(FeaturePoint, [f32; 3])> = binding
        .points
        .iter()
        .filter_map(|(f, b)| match b {
            BoundPoint::Position { position } => Some((*f, scale_p(*position))),
            _ => None,
        })
        .collect();
    let scaled = binding.positions(&mesh);
    let residual = |f: &FeaturePoint, p: &[f32; 3], d: bool| {
        let g = scaled[f];
        [p[0] - g[0], p[1] - g[1], if d { p[2] - g[2] } else { 0.0 }]
    };
    let rms_global = {
        let v: Vec<f32> = q.iter().map(|(f, (p, d))| crate::mesh::norm(residual(f, p, *d))).collect();
        (v.iter().map(|x| x * x).sum::<f32>() / v.len().max(1) as f32).sqrt()
    };
    // --- local
    if opts.local {
        let centres: Vec<[f32; 3]> = q.keys().map(|f| scaled[f]).collect();
        let values: Vec<Vec<f32>> = q.iter().map(|(f, (p, d))| residual(f, p, *d).to_vec()).collect();
        let warp = Rbf::fit(&centres, &values, Kernel::Biharmonic, 0.0)?;
        let apply = |p: &mut [f32; 3]| {
            let d = warp.eval(*p);
            for k in 0..3 {
                p[k] += d[k];
            }
        };
        mesh.positions.iter_mut().for_each(apply);
        free.iter_mut().for_each(|(_, p)| apply(p));
    }
    for (f, p) in free {
        binding.points.insert(f, BoundPoint::Position { position: p });
    }
    // --- texture
    if mesh.uv_triangles.is_none() {
        super::texture::cylindrical_uvs(&mut mesh);
    }
    let to_subject = inverse(&to_generic);
    let (atlas, atlas_report) =
        build_view_atlas(&mesh, generic, &to_subject, views, opts.atlas_size, opts.sharpness)?;
    mesh.texture = Some(atlas);
    mesh.colors = None;
    mesh.name = format!("self-{}", generic.mesh.name);
    binding.model = mesh.name.clone();
    binding.source = format!("{} fitted to a filmed face (paper §VII)", binding.source);
    let mut model = FaceModel::assemble(mesh, binding, synthetic_eyes, false)?;
    if let Some(eyes) = candide_eyes {
        model.eyes = eyes;
    }
    let report = ViewsReport {
        points: q.len(),
        points_with_depth: with_depth.len(),
        scale: s,
        rms_global,
        atlas: atlas_report,
    };
    Ok(ViewsFit { model, to_subject, report })
}
