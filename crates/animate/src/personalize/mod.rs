//! A personal face from two orthogonal photos (paper §V): a frontal photo with its 68 iBUG landmarks
//! and a side photo whose silhouette gives the profile. The generic model is fitted globally (x, y
//! scales from the frontal points through the photo's camera, [`camera`]; the z scale from the
//! profile, [`profile`]) and locally (radial basis warps, [`rbf`]), and textured from both photos
//! ([`texture`]); [`personalize`] lists the steps. [`eval`] scores the whole pipeline against the
//! textured menpo3d scan rendered by known cameras; the result is written and read as a GLB model
//! file ([`glb`]). The same fit from 3-D feature points and any number of video frames (§VII) is
//! [`from_views`] (the frames' cameras: [`view`]), textured by [`view_atlas`].

pub mod eval;
pub mod from_views;
pub mod glb;
pub mod profile;
mod raster;
pub mod rbf;
pub mod texture;
pub mod view;
pub mod view_atlas;

pub mod camera;
mod points;

pub use camera::{focal_pixels, FrontMap, Perspective, SideMap, DEFAULT_FOCAL_35MM};
pub use points::{FrontPoints, PointsFile, SidePoints};

use crate::binding::{ibug68_fdp_recipe, BoundPoint};
use crate::error::{AnimateError, Result};
use crate::mesh::{norm, sub, FaceMesh};
use crate::models::FaceModel;
use fba::{fp, FeaturePoint};
use image::RgbImage;
use profile::{Facing, Profile, ProfileFeature};
use rbf::{Kernel, Rbf};
use serde::Serialize;
use std::collections::BTreeMap;

/// Profile features that the frontal landmarks also show (iBUG 0-based index), for tying the two
/// photos together.
pub const SHARED_WITH_FRONT: [(ProfileFeature, usize); 5] = [
    (ProfileFeature::NoseBridge, 27),
    (ProfileFeature::NoseTip, 30),
    (ProfileFeature::Subnasale, 33),
    (ProfileFeature::UpperLip, 51),
    (ProfileFeature::LowerLip, 57),
];

/// Profile features whose depth is compared with the generic model's: the forehead point (where
/// the tangent from the nose tip touches the forehead) depends on how much forehead a mesh or photo
/// shows, and the stomion on whether the lips are apart, so neither is a stable correspondence.
pub const DEPTH_FEATURES: [ProfileFeature; 7] = [
    ProfileFeature::NoseBridge,
    ProfileFeature::NoseTip,
    ProfileFeature::Subnasale,
    ProfileFeature::UpperLip,
    ProfileFeature::LowerLip,
    ProfileFeature::ChinSulcus,
    ProfileFeature::Chin,
];

/// Depth of the ear's front (tragion) behind the subnasale, in bitragion widths: adult norms put
/// the tragion ≈ 96 mm behind the subnasale for a ≈ 145 mm bitragion width (Farkas, "Anthropometry
/// of the head and face", 1994; depth from the t–sn distance less its width and height components).
/// The generic meshes end in front of the ear (MediaPipe's 234 / 454, bound to FDP 10.10 / 10.9,
/// are on the cheek), so the ear seen on the profile is compared with this norm, not with a vertex.
pub const EAR_DEPTH_BEHIND_SUBNASALE: f32 = 0.66;

/// What to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Apply the global x, y, z scales.
    pub global: bool,
    /// Apply the local (RBF) transforms.
    pub local: bool,
    /// Build the texture atlas (else the model is painted with skin colours).
    pub texture: bool,
    /// Atlas width and height in texels.
    pub atlas_size: u32,
    /// Background separation threshold of the side photo (RGB distance from the border colour).
    pub segment_threshold: f32,
    /// Set the depth of the face's sides from the ear on the profile (when one is found or given).
    pub ear: bool,
    /// Focal length of both photos' cameras in 35 mm-equivalent millimetres (the image's longer
    /// side taken as the 36 mm of the frame); None = orthographic (a distant camera).
    pub focal_35mm: Option<f32>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            global: true,
            local: true,
            texture: true,
            atlas_size: 1024,
            segment_threshold: 40.0,
            ear: true,
            focal_35mm: Some(DEFAULT_FOCAL_35MM),
        }
    }
}

/// Figures and warnings of one fit.
#[derive(Debug, Clone, Default, Serialize)]
pub struct FitReport {
    /// Global x, y, z scales of the generic model.
    pub scale: [f32; 3],
    /// RMS distance (model units) of the globally scaled generic FDPs from the frontal ones (x, y).
    pub front_rms_global: f32,
    /// RMS (model units) of the side ↔ front y tie, and that relative to the nose-bridge–lower-lip span.
    pub profile_tie_rms: f32,
    /// See `profile_tie_rms`.
    pub profile_tie_relative: f32,
    /// RMS depth (model units) of the subject's profile features from the global fit.
    pub profile_depth_rms_global: f32,
    /// Which way the profile photo faces.
    pub facing: Option<Facing>,
    /// How far the ear moved the face's sides back (−) or forward, relative to the half-width
    /// between the ears; None when no ear is found (the sides keep the generic face's depth).
    pub ear_depth_shift: Option<f32>,
    /// Warnings for the user (marginal agreement, fallbacks).
    pub warnings: Vec<String>,
}

/// A personalised model with the points it is fitted to.
pub struct Fit {
    /// The personal face.
    pub model: FaceModel,
    /// Every point used (the points file).
    pub points: PointsFile,
    /// The frontal photo's camera.
    pub front: FrontMap,
    /// The side photo's camera.
    pub side: SideMap,
    /// Figures and warnings.
    pub report: FitReport,
}

/// Relative side ↔ front tie residual above which the photos are taken to show different people.
pub const DIFFERENT_PERSON_ERROR: f32 = 0.12;
/// ... and above which a warning is given.
pub const DIFFERENT_PERSON_WARNING: f32 = 0.06;

/// Personalise `generic` from a frontal photo with its 68 landmarks and a side photo (whose profile is
/// detected; `side_points` overrides facing and any profile feature).
///
/// 1. **Frontal mapping** ([`FrontMap`]): the frontal feature points (FDPs that the 68 landmarks define,
///    [`crate::binding::ibug68_fdp_recipe`]) are de-rotated (in-plane roll from a 2-D similarity fit) and
///    fitted per axis to the generic model's FDPs: `u = a_x·X + b_x` (a camera facing the subject sees
///    the subject's left, +x, on the image's right), `−v = a_y·Y + b_y`. The generic
///    model keeps its overall size (`c = √(a_x a_y)` pixels per model unit); `s_x = a_x / c` and
///    `s_y = a_y / c` are the **global x, y scales**. Photos come from pinhole cameras
///    ([`Options::focal_35mm`], 50 mm equivalent by default, or orthographic): with a focal length f
///    (pixels) the camera stands `D = f / c` model units from the face, and each point's
///    magnification `D / (D − z)` about the image centre, z its depth on the generic face, is undone
///    ahead of the fit (four rounds, D settling with c); the texture projects through the same camera.
/// 2. **Profile mapping** ([`SideMap`]): profile features are found on the side photo's silhouette
///    ([`profile`]); their image rows are tied to the model's y through the five points both views see
///    (nose bridge, nose tip, subnasale, upper and lower lip ↔ iBUG 27, 30, 33, 51, 57) — the residual
///    of that fit is also the check that both photos show one person. Their depths, against the same
///    features on the generic model's own silhouette, give the **global z scale** `s_z`. The
///    profile's features lie in the midline plane, which the side camera's map is fitted in, so only
///    the ear (nearer that camera by the face's half-width) needs its perspective undone.
/// 3. **Local transforms** ([`rbf`]): the residual offset of every frontal feature point (x, y) is
///    spread over the mesh by a 3-D biharmonic spline through all organs' points (eyes, brows, nose,
///    mouth, chin, face contour); then the residual depth of every profile feature against the warped
///    model's silhouette is spread by a compactly supported (Wendland) spline around the midline.
///    Last, the face's sides: the ear found on the profile ([`profile::find_ear`], or given) says how
///    far behind the subnasale the face wraps back to the ear; against where an average face of the
///    same width has it ([`EAR_DEPTH_BEHIND_SUBNASALE`]) that gives a depth shift Δ at the ears, spread
///    as Δ·(|x − x_mid| / half-width)² so the midline profile stays as fitted.
///    Vertices move, topology does not: the FDP binding (vertex / blend / surface points) stays valid and
///    the personal face animates like the generic one. Free-position points (7.1) move with the warp.
/// 4. **Multi-direction texture mapping** ([`texture`]): a texture atlas in the model's UV layout, each
///    texel from the frontal photo where the surface normal is within 30° of the frontal view, else from
///    the profile photo (mirrored for the far side), cross-faded over ±10° around the 30° rule so no
///    seam shows; occluded texels fall back to the other view.
pub fn personalize(
    generic: &FaceModel,
    front: &RgbImage,
    front_points: &[[f32; 2]],
    side: &RgbImage,
    side_points: Option<&SidePoints>,
    opts: &Options,
) -> Result<Fit> {
    let mut report = FitReport::default();
    check_front_points(front, front_points, &mut report)?;
    let (mut mesh, mut binding, synthetic_eyes, candide_eyes) = skin_of(generic);
    let generic_fdp = binding.positions(&mesh);

    // --- 1. frontal mapping
    let subj_fdp2: BTreeMap<FeaturePoint, [f32; 2]> = ibug68_fdp_recipe()
        .into_iter()
        .filter(|(f, _)| generic_fdp.contains_key(f))
        .map(|(f, r)| {
            let mut p = [0.0; 2];
            for (i, w) in r {
                p[0] += w * front_points[i][0];
                p[1] += w * front_points[i][1];
            }
            (f, p)
        })
        .collect();
    let mut fmap = fit_front(&subj_fdp2, &generic_fdp)?;
    // a perspective camera: undo each point's magnification by its depth on the generic face
    // (relative to the points' mean depth), and refit, until the distance settles
    let mut subj_fdp2 = subj_fdp2;
    let mut front_points = front_points.to_vec();
    if let Some(focal) = opts.focal_35mm {
        let f_px = focal_pixels(focal, front);
        let principal = [0.5 * front.width() as f32 - 0.5, 0.5 * front.height() as f32 - 0.5];
        let raw_fdp = subj_fdp2.clone();
        let raw68 = front_points.clone();
        let z0 = raw_fdp.keys().map(|f| generic_fdp[f][2]).sum::<f32>() / raw_fdp.len().max(1) as f32;
        // each landmark takes the depth of the nearest feature point in the photo
        let depth68: Vec<f32> = raw68
            .iter()
            .map(|q| {
                raw_fdp
                    .iter()
                    .min_by(|a, b| dist2(*a.1, *q).total_cmp(&dist2(*b.1, *q)))
                    .map_or(0.0, |(f, _)| generic_fdp[f][2] - z0)
            })
            .collect();
        for _ in 0..4 {
            let cam = Perspective { distance: f_px / fmap.c, principal };
            subj_fdp2 = raw_fdp.iter().map(|(f, p)| (*f, cam.remove(*p, generic_fdp[f][2] - z0))).collect();
            front_points = raw68.iter().zip(&depth68).map(|(p, d)| cam.remove(*p, *d)).collect();
            fmap = fit_front(&subj_fdp2, &generic_fdp)?;
        }
        fmap.perspective = Some(Perspective { distance: f_px / fmap.c, principal });
        fmap.z0 = z0;
        let (lo, hi) = generic.mesh.bounds();
        let heights = f_px / fmap.c / (hi[1] - lo[1]).max(1e-6);
        if heights < 2.0 {
            report.warnings.push(format!(
                "the frontal camera would be only {heights:.1} face heights from the face for a {focal} mm \
                 focal length: check --focal"
            ));
        }
    }
    let front_points = &front_points[..];
    let subj_xy: BTreeMap<FeaturePoint, [f32; 2]> =
        subj_fdp2.iter().map(|(f, p)| (*f, fmap.unproject(*p))).collect();

    // --- 2. profile
    let prof = side_profile(side, side_points, opts.segment_threshold)?;
    report.facing = Some(prof.facing);
    // tie rows to model y through the points both photos show
    let mut pairs = vec![];
    for (f, i) in SHARED_WITH_FRONT {
        if let Some(p) = prof.points.get(&f) {
            pairs.push((fmap.unproject(front_points[i])[1], p[1]));
        }
    }
    let (alpha, beta, tie_rms_px) = fit_line(&pairs);
    let tie_rms = tie_rms_px / alpha.abs();
    if pairs.len() < 3 || alpha.is_nan() || alpha >= 0.0 {
        return Err(AnimateError::invalid(
            "side photo",
            "its profile points do not line up with the frontal landmarks (the face should be upright in both)",
        ));
    }
    let span = {
        let ys: Vec<f32> = pairs.iter().map(|p| p.0).collect();
        ys.iter().copied().fold(f32::NEG_INFINITY, f32::max)
            - ys.iter().copied().fold(f32::INFINITY, f32::min)
    };
    report.profile_tie_rms = tie_rms;
    report.profile_tie_relative = tie_rms / span.max(1e-6);
    if report.profile_tie_relative > DIFFERENT_PERSON_ERROR {
        return Err(AnimateError::invalid(
            "front and side photos",
            format!(
                "the profile's proportions do not match the frontal face (nose bridge, nose tip, subnasale \
                 and lips disagree by {:.0}% of their span, same-person photos agree within {:.0}%): are \
                 they photos of the same person, both upright? Fix the points with --points if detection \
                 went wrong",
                100.0 * report.profile_tie_relative,
                100.0 * DIFFERENT_PERSON_WARNING
            ),
        ));
    }
    if report.profile_tie_relative > DIFFERENT_PERSON_WARNING {
        report.warnings.push(format!(
            "the side profile matches the frontal face only within {:.0}% of the nose–lip span: check that \
             both photos show the same person and the profile points are right",
            100.0 * report.profile_tie_relative
        ));
    }
    let cs = -alpha;
    let sign = if prof.facing == Facing::Right { 1.0 } else { -1.0 };
    let subj_profile: BTreeMap<ProfileFeature, [f32; 2]> =
        prof.points.iter().map(|(f, p)| (*f, [(p[1] - beta) / alpha, sign * p[0] / cs])).collect(); // (y, z + t)

    // generic profile features
    let pixel = {
        let (lo, hi) = mesh.bounds();
        (hi[1] - lo[1]) / 450.0
    };
    let gen_prof = model_profile(&mesh.positions, &mesh.triangles, pixel)?;
    let mut zpairs = vec![];
    for (f, g) in gen_prof.iter().filter(|(f, _)| DEPTH_FEATURES.contains(f)) {
        if let Some(s) = subj_profile.get(f) {
            zpairs.push((g[1], s[1]));
        }
    }
    if zpairs.len() < 3 {
        return Err(AnimateError::invalid(
            "side photo",
            "fewer than 3 profile features match the generic model's",
        ));
    }
    // z + t = sz · Z  (fitted with offset: z' = sz Z + t)
    let (sz, t, zrms) = fit_line(&zpairs);
    if !(0.4..2.5).contains(&sz) {
        return Err(AnimateError::invalid(
            "side photo",
            format!(
                "the profile's depth is {sz:.2} × the generic face's: the profile points are wrong, or \
                 the photos show two different faces"
            ),
        ));
    }
    if !(0.7..1.4).contains(&sz) {
        report.warnings.push(format!("unusual face depth: {sz:.2} × the generic face's"));
    }
    report.profile_depth_rms_global = zrms;
    let side_perspective = opts.focal_35mm.map(|focal| Perspective {
        distance: focal_pixels(focal, side) / cs,
        principal: [0.5 * side.width() as f32 - 0.5, 0.5 * side.height() as f32 - 0.5],
    });
    let mut smap =
        SideMap { facing: prof.facing, alpha, beta, t, sz, perspective: side_perspective, x_mid: 0.0 };
    let subj_yz: BTreeMap<ProfileFeature, [f32; 2]> =
        subj_profile.iter().map(|(f, p)| (*f, [p[0], p[1] - t])).collect();
    report.scale = [fmap.sx, fmap.sy, sz];

    // --- 3. deform
    let s = if opts.global { [fmap.sx, fmap.sy, sz] } else { [1.0; 3] };
    let scale_p = |p: [f32; 3]| [p[0] * s[0], p[1] * s[1], p[2] * s[2]];
    for p in &mut mesh.positions {
        *p = scale_p(*p);
    }
    let mut free: Vec<(FeaturePoint, [f32; 3])> = binding
        .points
        .iter()
        .filter_map(|(f, b)| {
            if let BoundPoint::Position { position } = b {
                Some((*f, scale_p(*position)))
            } else {
                None
            }
        })
        .collect();
    let scaled_fdp = binding.positions(&mesh);
    report.front_rms_global = rms(subj_xy.iter().map(|(f, q)| {
        let g = scaled_fdp[f];
        ((g[0] - q[0]).powi(2) + (g[1] - q[1]).powi(2)).sqrt()
    }));
    if opts.local {
        let centres: Vec<[f32; 3]> = subj_xy.keys().map(|f| scaled_fdp[f]).collect();
        let values: Vec<Vec<f32>> =
            subj_xy.iter().map(|(f, q)| vec![q[0] - scaled_fdp[f][0], q[1] - scaled_fdp[f][1]]).collect();
        let warp = Rbf::fit(&centres, &values, Kernel::Biharmonic, 0.0)?;
        let apply = |p: &mut [f32; 3]| {
            let d = warp.eval(*p);
            p[0] += d[0];
            p[1] += d[1];
        };
        mesh.positions.iter_mut().for_each(apply);
        free.iter_mut().for_each(|(_, p)| apply(p));
        // depth along the profile, against the warped model's silhouette
        let (m, map) = profile::mesh_side_mask(&mesh.positions, &mesh.triangles, pixel);
        let reach = |y: f32| -> Option<f32> {
            let row = ((map[1] - y) / map[2]).round();
            if row < 0.0 || row as usize >= m.height {
                return None;
            }
            let row = row as usize;
            m.data[row * m.width..(row + 1) * m.width]
                .iter()
                .rposition(|&b| b)
                .map(|x| map[0] + x as f32 * map[2])
        };
        let fdp_now = binding.positions(&mesh);
        let mids: Vec<f32> = [fp(9, 3), fp(9, 15), fp(8, 1), fp(8, 2), fp(2, 1), fp(9, 12)]
            .iter()
            .filter_map(|f| fdp_now.get(f).map(|p| p[0]))
            .collect();
        let x_mid = mids.iter().sum::<f32>() / mids.len().max(1) as f32;
        let mut centres = vec![];
        let mut values = vec![];
        for (_, q) in subj_yz.iter().filter(|(f, _)| DEPTH_FEATURES.contains(f)) {
            if let Some(z) = reach(q[0]) {
                centres.push([x_mid, q[0], z]);
                values.push(vec![q[1] - z]);
            }
        }
        if centres.len() >= 3 {
            let es0 = norm(sub(fdp_now[&fp(3, 5)], fdp_now[&fp(3, 6)]));
            let depth = Rbf::fit(&centres, &values, Kernel::Wendland { radius: 1.1 * es0 as f64 }, 0.0)?;
            for p in &mut mesh.positions {
                p[2] += depth.eval(*p)[0];
            }
            for (_, p) in &mut free {
                p[2] += depth.eval(*p)[0];
            }
        }
    }
    // the side depth from the ear: the face wraps back to where the ear meets it
    let ear_fdp = if smap.visible_sign() < 0.0 { fp(10, 10) } else { fp(10, 9) };
    let fdp_now = binding.positions(&mesh);
    if let (true, Some(e), Some(m), Some(l), Some(r)) = (
        opts.local && opts.ear,
        subj_yz.get(&ProfileFeature::Ear),
        fdp_now.get(&ear_fdp),
        fdp_now.get(&fp(10, 9)),
        fdp_now.get(&fp(10, 10)),
    ) {
        let (xm, xe) = (0.5 * (l[0] + r[0]), 0.5 * (l[0] - r[0]).abs());
        // the ear is nearer the side camera than the midline by about the half-width
        let e = match (&smap.perspective, prof.points.get(&ProfileFeature::Ear)) {
            (Some(c), Some(px)) => {
                let q = smap.unproject(c.remove(*px, xe));
                [q[0], q[1]]
            }
            _ => *e,
        };
        // where an average face of this width has its ear: the generic mesh ends in front of it
        let sn = fdp_now.get(&fp(9, 15)).map_or(m[2] + EAR_DEPTH_BEHIND_SUBNASALE * 2.0 * xe, |p| p[2]);
        let expected = sn - EAR_DEPTH_BEHIND_SUBNASALE * 2.0 * xe;
        let delta = e[1] - expected;
        let _ = m;
        report.ear_depth_shift = Some(delta / xe.max(1e-6));
        if xe > 0.0 && delta.abs() < 0.6 * xe {
            let warp = |p: &mut [f32; 3]| {
                let t = ((p[0] - xm).abs() / xe).min(1.3);
                p[2] += delta * t * t;
            };
            mesh.positions.iter_mut().for_each(warp);
            free.iter_mut().for_each(|(_, p)| warp(p));
        } else {
            report.warnings.push(format!(
                "the ear found on the side photo lies {:.0}% of the face's half-width from the generic \
                 face's: ignored (correct \"ear\" in the points file if it is right)",
                100.0 * delta.abs() / xe.max(1e-6)
            ));
        }
    }
    for (f, p) in free {
        binding.points.insert(f, BoundPoint::Position { position: p });
    }

    // --- 4. texture
    let fdp_now = binding.positions(&mesh);
    let mids: Vec<f32> = [fp(9, 3), fp(9, 15), fp(8, 1), fp(8, 2), fp(2, 1)]
        .iter()
        .filter_map(|f| fdp_now.get(f).map(|p| p[0]))
        .collect();
    if !mids.is_empty() {
        smap.x_mid = mids.iter().sum::<f32>() / mids.len() as f32;
    }
    if opts.texture {
        if mesh.uv_triangles.is_none() {
            texture::cylindrical_uvs(&mut mesh);
        }
        let side_mask = profile::segment_photo(side, opts.segment_threshold).ok();
        let atlas =
            texture::build_atlas(&mesh, front, &fmap, side, &smap, side_mask.as_ref(), opts.atlas_size);
        mesh.texture = Some(atlas);
        mesh.colors = None;
    } else {
        mesh.texture = None;
    }
    mesh.name = format!("personal-{}", generic.mesh.name);
    binding.model = mesh.name.clone();
    binding.source = format!("{} personalised from two photos (paper §V)", binding.source);
    let mut model = FaceModel::assemble(mesh, binding, synthetic_eyes, !opts.texture)?;
    if let Some(eyes) = candide_eyes {
        model.eyes = eyes;
    }
    let points = PointsFile {
        front: Some(FrontPoints { image: None, ibug68: front_points.to_vec() }),
        side: Some(SidePoints { image: None, facing: Some(prof.facing), profile: prof.points.clone() }),
    };
    Ok(Fit { model, points, front: fmap, side: smap, report })
}

/// The profile of a side photo: detected on its silhouette, then overridden by `side_points` (facing
/// and any feature); checked for the features the fit needs.
pub fn side_profile(side: &RgbImage, side_points: Option<&SidePoints>, threshold: f32) -> Result<Profile> {
    let mask = profile::segment_photo(side, threshold)?;
    let facing = side_points.and_then(|s| s.facing);
    let mut prof = match profile::find_profile(&mask, facing, "side photo") {
        Ok(p) => p,
        Err(e) => match side_points {
            // a complete manual profile needs no detection
            Some(s)
                if s.facing.is_some()
                    && ProfileFeature::REQUIRED.iter().all(|f| s.profile.contains_key(f)) =>
            {
                Profile { facing: s.facing.unwrap_or(Facing::Right), points: BTreeMap::new() }
            }
            _ => return Err(e),
        },
    };
    if let Some(s) = side_points {
        for (f, p) in &s.profile {
            prof.points.insert(*f, *p);
        }
    }
    if !prof.points.contains_key(&ProfileFeature::Ear) {
        if let Some(e) = profile::find_ear(side, &mask, &prof) {
            prof.points.insert(ProfileFeature::Ear, e);
        }
    }
    profile::check_profile(&prof, "side photo")?;
    Ok(prof)
}

/// The generic model's skin (vertices from its source file, triangles among them), its binding,
/// whether its eyes were synthetic (then they are rebuilt on the personal face), and modelled eyes to
/// keep (Candide-3's own eye vertices).
pub(crate) fn skin_of(
    m: &FaceModel,
) -> (FaceMesh, crate::binding::FdpBinding, bool, Option<Vec<crate::mesh::Eyeball>>) {
    let n = m.skin_vertices as u32;
    let mut mesh = m.mesh.clone();
    if let Some(uvt) = &mut mesh.uv_triangles {
        // the generic face's own texture coordinates, for the new atlas
        for &(t, k) in &m.albedo_flat {
            uvt[t as usize] = k;
        }
    }
    mesh.positions.truncate(m.skin_vertices);
    let keep: Vec<bool> = mesh.triangles.iter().map(|t| t.iter().all(|&v| v < n)).collect();
    mesh.retain_triangles(&keep, false); // the eyeballs go (rebuilt on the personal face)
    if let Some(c) = &mut mesh.colors {
        c.truncate(m.skin_vertices);
    }
    mesh.texture = None;
    let synthetic = m.eyes.iter().any(|e| e.vertices.iter().any(|&v| v >= n));
    let own = (!m.eyes.is_empty() && !synthetic).then(|| m.eyes.clone());
    (mesh, m.binding.clone(), synthetic, own)
}

fn check_front_points(img: &RgbImage, pts: &[[f32; 2]], report: &mut FitReport) -> Result<()> {
    let what = "frontal photo landmarks";
    if pts.len() != 68 {
        return Err(AnimateError::invalid(what, format!("expected 68 iBUG landmarks, got {}", pts.len())));
    }
    let (w, h) = (img.width() as f32, img.height() as f32);
    if let Some(i) = pts.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(AnimateError::invalid(what, format!("landmark {i} is not finite")));
    }
    let outside =
        pts.iter().filter(|p| p[0] < -0.1 * w || p[0] > 1.1 * w || p[1] < -0.1 * h || p[1] > 1.1 * h).count();
    if outside > 0 {
        return Err(AnimateError::invalid(
            what,
            format!("{outside} landmarks lie outside the {w}×{h} image"),
        ));
    }
    let d = |a: usize, b: usize| ((pts[a][0] - pts[b][0]).powi(2) + (pts[a][1] - pts[b][1]).powi(2)).sqrt();
    let iod = d(36, 45);
    if iod < 20.0 {
        return Err(AnimateError::invalid(
            what,
            format!("the face is too small ({iod:.0} px between the eye corners, need ≥ 20)"),
        ));
    }
    // a turned head: the nose tip sits closer to one eye
    let (l, r) = (d(30, 45), d(30, 36));
    let ratio = l.max(r) / l.min(r).max(1e-6);
    if ratio > 1.8 {
        return Err(AnimateError::invalid(
            what,
            format!("the face is turned (nose tip {ratio:.1}× nearer one eye than the other): the frontal photo must face the camera"),
        ));
    }
    if ratio > 1.3 {
        report.warnings.push(format!(
            "the frontal face looks turned (nose tip {ratio:.2}× nearer one eye): the fit assumes a frontal view"
        ));
    }
    Ok(())
}

fn fit_front(
    subj: &BTreeMap<FeaturePoint, [f32; 2]>,
    generic: &BTreeMap<FeaturePoint, [f32; 3]>,
) -> Result<FrontMap> {
    if subj.len() < 10 {
        return Err(AnimateError::invalid(
            "frontal photo",
            "fewer than 10 feature points match the model's binding",
        ));
    }
    let q: Vec<[f64; 2]> = subj.values().map(|p| [p[0] as f64, -p[1] as f64]).collect();
    let g: Vec<[f64; 2]> = subj.keys().map(|f| [generic[f][0] as f64, generic[f][1] as f64]).collect();
    let n = q.len() as f64;
    let mean = |v: &[[f64; 2]]| {
        let s = v.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [s[0] / n, s[1] / n]
    };
    let (qm, gm) = (mean(&q), mean(&g));
    // roll: argument of Σ q̃ · conj(g̃) (complex least squares)
    let (mut re, mut im) = (0.0, 0.0);
    for (a, b) in q.iter().zip(&g) {
        let (a, b) = ([a[0] - qm[0], a[1] - qm[1]], [b[0] - gm[0], b[1] - gm[1]]);
        re += a[0] * b[0] + a[1] * b[1];
        im += a[1] * b[0] - a[0] * b[1];
    }
    let roll = im.atan2(re);
    let (s, c) = roll.sin_cos();
    let qr: Vec<[f64; 2]> = q.iter().map(|p| [c * p[0] + s * p[1], -s * p[0] + c * p[1]]).collect();
    let axis =
        |k: usize| fit_line(&qr.iter().zip(&g).map(|(a, b)| (b[k] as f32, a[k] as f32)).collect::<Vec<_>>());
    let (ax, bx, _) = axis(0);
    let (ay, by, _) = axis(1);
    if !(ax > 0.0 && ay > 0.0) {
        return Err(AnimateError::invalid(
            "frontal photo landmarks",
            "they are mirrored or upside down relative to the face model",
        ));
    }
    let cc = (ax * ay).sqrt();
    let (sx, sy) = (ax / cc, ay / cc);
    if !(0.6..1.6).contains(&(sx / sy)) {
        return Err(AnimateError::invalid(
            "frontal photo landmarks",
            format!(
                "the face is {:.2}× as wide (relative to its height) as the generic face: not a frontal face",
                sx / sy
            ),
        ));
    }
    Ok(FrontMap { roll: roll as f32, c: cc, sx, sy, bx, by, perspective: None, z0: 0.0 })
}

/// Least-squares line y = a x + b through (x, y) pairs, with the RMS residual (in y).
fn fit_line(pairs: &[(f32, f32)]) -> (f32, f32, f32) {
    let n = pairs.len() as f64;
    if n < 2.0 {
        return (f32::NAN, f32::NAN, f32::NAN);
    }
    let (mx, my) = pairs.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0 as f64, a.1 + p.1 as f64));
    let (mx, my) = (mx / n, my / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for p in pairs {
        sxy += (p.0 as f64 - mx) * (p.1 as f64 - my);
        sxx += (p.0 as f64 - mx).powi(2);
    }
    let a = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
    let b = my - a * mx;
    let r = (pairs.iter().map(|p| (p.1 as f64 - a * p.0 as f64 - b).powi(2)).sum::<f64>() / n).sqrt();
    (a as f32, b as f32, r as f32)
}

fn dist2(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

fn rms(v: impl Iterator<Item = f32>) -> f32 {
    let (s, n) = v.fold((0.0f64, 0usize), |a, x| (a.0 + (x as f64).powi(2), a.1 + 1));
    (s / n.max(1) as f64).sqrt() as f32
}

/// Profile features of a mesh (model (y, z) per feature), from its orthographic side silhouette.
pub fn model_profile(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    pixel: f32,
) -> Result<BTreeMap<ProfileFeature, [f32; 2]>> {
    let (mask, map) = profile::mesh_side_mask(positions, triangles, pixel);
    let p = profile::find_profile(&mask, Some(Facing::Right), "generic model's profile")?;
    Ok(p.points.iter().map(|(f, q)| (*f, [map[1] - q[1] * map[2], map[0] + q[0] * map[2]])).collect())
}
