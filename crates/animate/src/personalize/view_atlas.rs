//! Multi-direction texture mapping from any number of views (paper §V's texture mapping with the
//! frames of a video as the photos, §VII): one atlas in the model's UV layout, every texel from the
//! views that see its surface point, each weighted by cosⁿ of the angle between the surface normal
//! and the direction to that view's camera — so each point comes essentially from the frame that
//! sees it most squarely, and neighbouring views cross-fade where their weights meet instead of
//! leaving a seam.
//!
//! A view gives nothing where its depth buffer of the mesh says the point is hidden, where the point
//! faces away, and inside that frame's eye openings and inner mouth (outlined by its tracked
//! landmarks): a frame whose eyes happen to be open or mouth open would otherwise paint eyeball or
//! mouth interior onto the skin — the eyes and the mouth interior are the model's own (its eyeballs
//! and mouth cavity). Texels no view sees are grown from their filled neighbours (a face filmed
//! only from the front gets its sides from the frontal frame's edge), and the rest take the generic
//! model's own texture, matched to the subject's mean skin colour.

use super::raster::raster;
use super::texture::{dilate, sample, DepthBuffer};
use super::view::{inverse, View};
use crate::error::{AnimateError, Result};
use crate::mesh::{dot, norm, normalize, sub, FaceMesh, Similarity, Texture};
use crate::models::FaceModel;
use serde::Serialize;

/// Where the atlas's texels came from.
#[derive(Debug, Clone, Default, Serialize)]
pub struct AtlasReport {
    /// Each view's name and the share of the face's texels for which it has the largest weight.
    pub views: Vec<(String, f32)>,
    /// Share of texels no view saw, grown from neighbouring texels.
    pub grown: f32,
    /// Share of texels from the generic model's own texture.
    pub model: f32,
}

/// Texels of growth from seen texels into unseen ones.
const GROW_PASSES: usize = 24;

fn inside(poly: &[[f32; 2]], p: [f32; 2]) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            c = !c;
        }
    }
    c
}

/// The model's own colour of each skin texel: its texture where it has one, else its vertex colours.
struct OwnColour<'a> {
    generic: &'a FaceModel,
    /// Generic triangle of each skin triangle.
    triangle: Vec<usize>,
}

impl OwnColour<'_> {
    fn at(&self, t: usize, l: [f32; 3]) -> [f32; 3] {
        let m = &self.generic.mesh;
        let gt = self.triangle[t];
        if let (Some(tex), Some(uvt)) = (&m.texture, &m.uv_triangles) {
            let uv = uvt[gt].map(|k| m.uvs[k as usize]);
            let u = l[0] * uv[0][0] + l[1] * uv[1][0] + l[2] * uv[2][0];
            let v = l[0] * uv[0][1] + l[1] * uv[1][1] + l[2] * uv[2][1];
            return tex.sample(u, v).map(|c| 255.0 * c);
        }
        if let Some(c) = &m.colors {
            let tri = m.triangles[gt];
            return [0, 1, 2].map(|k| 255.0 * (0..3).map(|j| l[j] * c[tri[j] as usize][k]).sum::<f32>());
        }
        [200.0, 160.0, 140.0]
    }
}

/// Build the atlas of `mesh` (the personal skin in the generic model's frame, with UVs; its
/// triangles the generic model's skin triangles in order) from `views`, whose cameras look at the
/// subject's face frame that `to_subject` carries model points into; `sharpness` is the exponent
/// n of the cosine weights.
pub fn build_view_atlas(
    mesh: &FaceMesh,
    generic: &FaceModel,
    to_subject: &Similarity,
    views: &[View],
    atlas_size: u32,
    sharpness: f32,
) -> Result<(Texture, AtlasReport)> {
    let Some(uvt) = &mesh.uv_triangles else {
        return Err(AnimateError::invalid("texture atlas", "the mesh has no texture coordinates"));
    };
    let skin = generic.skin_vertices as u32;
    let triangle: Vec<usize> = (0..generic.mesh.triangles.len())
        .filter(|&t| generic.mesh.triangles[t].iter().all(|&v| v < skin))
        .collect();
    if triangle.len() != mesh.triangles.len() {
        return Err(AnimateError::invalid(
            "texture atlas",
            format!("{} skin triangles for the model's {}", mesh.triangles.len(), triangle.len()),
        ));
    }
    let own = OwnColour { generic, triangle };
    let size = atlas_size.clamp(16, 8192) as usize;
    let pos = &mesh.positions;
    let normals = mesh.vertex_normals(pos);
    let (lo, hi) = mesh.bounds();
    let eps = 0.01 * (hi[1] - lo[1]) * to_subject.scale;
    let to_model = inverse(to_subject);
    struct Prepared {
        centre: [f32; 3],
        buffer: DepthBuffer,
        eyes: [Vec<[f32; 2]>; 2],
        mouth: Vec<[f32; 2]>,
    }
    let prepared: Vec<Prepared> = views
        .iter()
        .map(|v| {
            let mut buffer = DepthBuffer::new(v.image);
            let proj: Vec<[f32; 3]> = pos
                .iter()
                .map(|p| {
                    let c = v.camera.to_camera(to_subject.apply(*p));
                    match v.camera.pixel(c) {
                        Some(q) => [q[0], q[1], -c[2]],
                        None => [f32::NAN; 3],
                    }
                })
                .collect();
            buffer.fill(&proj, &mesh.triangles);
            let lm = |r: std::ops::RangeInclusive<usize>| -> Vec<[f32; 2]> {
                if v.landmarks.len() == 68 {
                    r.map(|i| v.landmarks[i]).collect()
                } else {
                    vec![]
                }
            };
            Prepared {
                centre: to_model.apply(v.camera.centre()),
                buffer,
                eyes: [lm(36..=41), lm(42..=47)],
                mouth: lm(60..=67),
            }
        })
        .collect();

    let mut acc = vec![[0.0f32; 3]; size * size];
    let mut filled = vec![false; size * size];
    let mut face = vec![false; size * size];
    let mut own_col = vec![[0.0f32; 3]; size * size];
    let mut best_count = vec![0usize; views.len()];
    let mut weights = vec![0.0f32; views.len()];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if uvt[t][0] == uvt[t][1] && uvt[t][1] == uvt[t][2] {
            continue;
        }
        let uv = uvt[t].map(|k| mesh.uvs[k as usize]);
        let to_px = |q: [f32; 2]| [q[0] * size as f32 - 0.5, (1.0 - q[1]) * size as f32 - 0.5];
        let [i0, i1, i2] = tri.map(|i| i as usize);
        raster(to_px(uv[0]), to_px(uv[1]), to_px(uv[2]), size, size, |x, y, l| {
            let idx = y * size + x;
            let p = [0, 1, 2].map(|k| l[0] * pos[i0][k] + l[1] * pos[i1][k] + l[2] * pos[i2][k]);
            let n = normalize(
                [0, 1, 2].map(|k| l[0] * normals[i0][k] + l[1] * normals[i1][k] + l[2] * normals[i2][k]),
            );
            face[idx] = true;
            own_col[idx] = own.at(t, l);
            let q = to_subject.apply(p);
            let (mut sum, mut col) = (0.0f32, [0.0f32; 3]);
            for (k, (v, pr)) in views.iter().zip(&prepared).enumerate() {
                weights[k] = 0.0;
                let d = sub(pr.centre, p);
                let cos = dot(n, d) / norm(d).max(1e-12);
                if cos <= 0.0 {
                    continue;
                }
                let c = v.camera.to_camera(q);
                let Some(px) = v.camera.pixel(c) else { continue };
                if !pr.buffer.sees(px[0], px[1], -c[2], eps)
                    || pr.eyes.iter().any(|e| e.len() > 2 && inside(e, px))
                    || (pr.mouth.len() > 2 && inside(&pr.mouth, px))
                {
                    continue;
                }
                let Some(s) = sample(v.image, px[0], px[1]) else { continue };
                let w = cos.powf(sharpness);
                weights[k] = w;
                sum += w;
                for c in 0..3 {
                    col[c] += w * s[c];
                }
            }
            if sum > 0.0 {
                acc[idx] = col.map(|c| c / sum);
                filled[idx] = true;
                let best = (0..views.len()).max_by(|&a, &b| weights[a].total_cmp(&weights[b])).unwrap_or(0);
                best_count[best] += 1;
            }
        });
    }
    let total = face.iter().filter(|f| **f).count().max(1) as f32;
    let seen = filled.clone();
    dilate(&mut acc, &mut filled, size, GROW_PASSES);
    let grown = face.iter().zip(&seen).zip(&filled).filter(|((f, s), g)| **f && !**s && **g).count();
    // the rest: the model's own colours, scaled to the subject's mean skin colour
    let mean = |v: &mut dyn Iterator<Item = [f32; 3]>| {
        let (mut s, mut n) = ([0.0f64; 3], 0.0f64);
        for c in v {
            for k in 0..3 {
                s[k] += c[k] as f64;
            }
            n += 1.0;
        }
        s.map(|x| (x / n.max(1.0)) as f32)
    };
    let seen_mean = mean(&mut (0..size * size).filter(|&i| seen[i]).map(|i| acc[i]));
    let own_mean = mean(&mut (0..size * size).filter(|&i| seen[i]).map(|i| own_col[i]));
    let gain = [0, 1, 2].map(|k| if own_mean[k] > 1.0 { seen_mean[k] / own_mean[k] } else { 1.0 });
    let mut from_model = 0usize;
    for i in 0..size * size {
        if face[i] && !filled[i] {
            acc[i] = [0, 1, 2].map(|k| own_col[i][k] * gain[k]);
            filled[i] = true;
            from_model += 1;
        }
    }
    dilate(&mut acc, &mut filled, size, 4);
    let rgb = acc
        .iter()
        .zip(&filled)
        .flat_map(|(c, &f)| (if f { *c } else { seen_mean }).map(|x| x.round().clamp(0.0, 255.0) as u8))
        .collect();
    let report = AtlasReport {
        views: views.iter().zip(&best_count).map(|(v, &c)| (v.name.clone(), c as f32 / total)).collect(),
        grown: grown as f32 / total,
        model: from_model as f32 / total,
    };
    Ok((Texture { width: size as u32, height: size as u32, rgb }, report))
}

#[cfg(test)]
mod tests {
    use super::inside;

    #[test]
    fn point_in_polygon() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!(inside(&sq, [1.0, 1.0]));
        assert!(!inside(&sq, [3.0, 1.0]));
        // a closed eye: all points on one line enclose nothing
        let line = [[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [1.0, 1.0]];
        assert!(!inside(&line, [1.0, 1.0]));
    }
}
