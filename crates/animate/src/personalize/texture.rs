//! Multi-direction texture mapping (paper §V): one texture atlas for the personal face, filled from
//! the frontal photo where the surface faces the front camera and from the profile photo elsewhere.
//!
//! The atlas uses the model's own UV layout (MediaPipe's canonical face has one; meshes without UVs
//! get a cylindrical unwrap). Every atlas texel inside a triangle gets its surface point p and
//! interpolated normal n. The paper's rule — frontal photo where the angle between n and the frontal
//! view direction is under 30°, else the profile — becomes a normal-weighted blend ([`front_weight`]:
//! each photo weighted by the cosine between n and its view direction, equal at 30°), so there is
//! no seam to show, and each photo's baked-in shading is mixed as a view between them would see it.
//! Points on the side the profile photo does not see are
//! mirrored across the midline (faces are nearly symmetric) and projected into it. Each photo's
//! depth buffer of the personal mesh (through its camera, [`super::FrontMap::project3`]) tells
//! whether p is visible there; an occluded texel takes the other photo. A profile sample must lie
//! inside the side photo's silhouette (one pixel in), so where the mesh overhangs the profile the
//! backdrop does not bleed in. Unfilled texels next to filled ones are dilated so bilinear filtering
//! across UV seams shows no dark lines.

use super::camera::{FrontMap, SideMap};
use super::profile::Mask;
use super::raster::raster;
use crate::mesh::{normalize, FaceMesh, Texture};
use image::RgbImage;

/// The paper's 30° rule as a blend: the frontal photo's weight for a surface whose normal has
/// cosine `cos_front` with the frontal view direction and `cos_side` with the profile's. Each photo
/// weighs as much as its pixels cover the surface (the cosine: a surface seen at a slant is
/// stretched over fewer pixels), the profile's scaled by cos 30° / cos 60° so the two weigh the same
/// where the normal is 30° from the frontal view.
pub fn front_weight(cos_front: f32, cos_side: f32) -> f32 {
    let bias = 30f32.to_radians().cos() / 60f32.to_radians().cos();
    let (f, s) = (cos_front.max(0.0), bias * cos_side.max(0.0));
    if f + s > 0.0 {
        f / (f + s)
    } else {
        0.5
    }
}

pub(crate) struct DepthBuffer {
    w: usize,
    h: usize,
    /// photo pixels per buffer pixel
    k: f32,
    depth: Vec<f32>,
}

impl DepthBuffer {
    pub(crate) fn new(img: &RgbImage) -> DepthBuffer {
        let k = (img.width().max(img.height()) as f32 / 1024.0).max(1.0);
        let w = (img.width() as f32 / k).ceil() as usize;
        let h = (img.height() as f32 / k).ceil() as usize;
        DepthBuffer { w, h, k, depth: vec![f32::NEG_INFINITY; w * h] }
    }
    /// Rasterise triangles given per-vertex (photo u, photo v, depth; larger depth = nearer).
    pub(crate) fn fill(&mut self, proj: &[[f32; 3]], triangles: &[[u32; 3]]) {
        let (w, h, k) = (self.w, self.h, self.k);
        for t in triangles {
            let [a, b, c] = t.map(|i| proj[i as usize]);
            let s = |p: [f32; 3]| [p[0] / k, p[1] / k];
            let d = &mut self.depth;
            raster(s(a), s(b), s(c), w, h, |x, y, l| {
                let z = l[0] * a[2] + l[1] * b[2] + l[2] * c[2];
                let i = y * w + x;
                if z > d[i] {
                    d[i] = z;
                }
            });
        }
    }
    /// Whether a point of depth `z` at photo pixel (u, v) is seen: not behind the farthest surface
    /// drawn in the 3×3 neighbourhood by more than `eps`. The farthest, not the nearest: on a steep
    /// slope (the sides of the nose) neighbouring pixels are much nearer than the point itself, and
    /// testing against them marks every other texel occluded (a stipple of the other photo).
    pub(crate) fn sees(&self, u: f32, v: f32, z: f32, eps: f32) -> bool {
        let (x, y) = ((u / self.k).round(), (v / self.k).round());
        if x < 0.0 || y < 0.0 || x as usize >= self.w || y as usize >= self.h {
            return false;
        }
        let (x, y) = (x as usize, y as usize);
        let mut far = f32::INFINITY;
        for yy in y.saturating_sub(1)..=(y + 1).min(self.h - 1) {
            for xx in x.saturating_sub(1)..=(x + 1).min(self.w - 1) {
                let d = self.depth[yy * self.w + xx];
                if d.is_finite() {
                    far = far.min(d);
                }
            }
        }
        !far.is_finite() || z >= far - eps
    }
}

pub(crate) fn sample(img: &RgbImage, u: f32, v: f32) -> Option<[f32; 3]> {
    let (w, h) = (img.width() as f32, img.height() as f32);
    if !(u >= 0.0 && v >= 0.0 && u <= w - 1.0 && v <= h - 1.0) {
        return None;
    }
    let (x0, y0) = (u.floor(), v.floor());
    let (fx, fy) = (u - x0, v - y0);
    let (x0, y0) = (x0 as u32, y0 as u32);
    let (x1, y1) = ((x0 + 1).min(img.width() - 1), (y0 + 1).min(img.height() - 1));
    let p = |x, y, c: usize| img.get_pixel(x, y).0[c] as f32;
    Some([0, 1, 2].map(|c| {
        (p(x0, y0, c) * (1.0 - fx) + p(x1, y0, c) * fx) * (1.0 - fy)
            + (p(x0, y1, c) * (1.0 - fx) + p(x1, y1, c) * fx) * fy
    }))
}

/// Give a mesh without texture coordinates a cylindrical unwrap about the vertical axis (u = angle,
/// v = height), one UV per vertex.
pub fn cylindrical_uvs(mesh: &mut FaceMesh) {
    let (lo, hi) = mesh.bounds();
    let c = [(lo[0] + hi[0]) / 2.0, (lo[2] + hi[2]) / 2.0 - 0.5 * (hi[2] - lo[2])];
    mesh.uvs = mesh
        .positions
        .iter()
        .map(|p| {
            let a = (p[0] - c[0]).atan2(p[2] - c[1]);
            [0.5 + a / std::f32::consts::PI * 0.5, (p[1] - lo[1]) / (hi[1] - lo[1]).max(1e-6)]
        })
        .collect();
    mesh.uv_triangles = Some(mesh.triangles.clone());
}

/// Build the atlas of `mesh` (the personal skin, with UVs) from the two photos and their fitted maps.
pub fn build_atlas(
    mesh: &FaceMesh,
    front: &RgbImage,
    fmap: &FrontMap,
    side: &RgbImage,
    smap: &SideMap,
    side_mask: Option<&Mask>,
    size: u32,
) -> Texture {
    // the side photo's background must not bleed in where the mesh's profile overhangs the photo's
    let on_side_face = |u: f32, v: f32| match side_mask {
        None => true,
        Some(m) => {
            let (x, y) = (u.round() as i64, v.round() as i64);
            [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)].iter().all(|(dx, dy)| {
                let (xx, yy) = (x + dx, y + dy);
                xx >= 0
                    && yy >= 0
                    && (xx as usize) < m.width
                    && (yy as usize) < m.height
                    && m.get(xx as usize, yy as usize)
            })
        }
    };
    let size = size.clamp(16, 8192) as usize;
    let pos = &mesh.positions;
    let normals = mesh.vertex_normals(pos);
    let (lo, hi) = mesh.bounds();
    let eps = 0.01 * (hi[1] - lo[1]);
    let x_mid = 0.5 * (lo[0] + hi[0]);
    let sigma = smap.visible_sign();
    let mut fbuf = DepthBuffer::new(front);
    let fproj: Vec<[f32; 3]> = pos
        .iter()
        .map(|p| {
            let q = fmap.project3(*p);
            [q[0], q[1], p[2]]
        })
        .collect();
    fbuf.fill(&fproj, &mesh.triangles);
    let mut sbuf = DepthBuffer::new(side);
    let sproj: Vec<[f32; 3]> = pos
        .iter()
        .map(|p| {
            let q = smap.project3(*p);
            [q[0], q[1], sigma * p[0]]
        })
        .collect();
    sbuf.fill(&sproj, &mesh.triangles);

    let mut acc = vec![[0.0f32; 3]; size * size];
    let mut filled = vec![false; size * size];
    let Some(uvt) = &mesh.uv_triangles else {
        return Texture { width: size as u32, height: size as u32, rgb: vec![200; size * size * 3] };
    };
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let uv = uvt[t].map(|k| mesh.uvs[k as usize]);
        if uvt[t][0] == uvt[t][1] && uvt[t][1] == uvt[t][2] {
            continue;
        }
        let to_px = |q: [f32; 2]| [q[0] * size as f32 - 0.5, (1.0 - q[1]) * size as f32 - 0.5];
        let [i0, i1, i2] = tri.map(|i| i as usize);
        raster(to_px(uv[0]), to_px(uv[1]), to_px(uv[2]), size, size, |x, y, l| {
            let p = [0, 1, 2].map(|k| l[0] * pos[i0][k] + l[1] * pos[i1][k] + l[2] * pos[i2][k]);
            let n = normalize(
                [0, 1, 2].map(|k| l[0] * normals[i0][k] + l[1] * normals[i1][k] + l[2] * normals[i2][k]),
            );
            // the normal against the side camera's direction, on the side the profile photo shows
            let ns = if sigma * (p[0] - x_mid) >= 0.0 { sigma * n[0] } else { -sigma * n[0] };
            let wf = front_weight(n[2], ns);
            let fq = fmap.project3(p);
            let fcol = fbuf.sees(fq[0], fq[1], p[2], eps).then(|| sample(front, fq[0], fq[1])).flatten();
            let q = if sigma * (p[0] - x_mid) >= 0.0 { p } else { [2.0 * x_mid - p[0], p[1], p[2]] };
            let sq = smap.project3(q);
            let scol = (sbuf.sees(sq[0], sq[1], sigma * q[0], eps) && on_side_face(sq[0], sq[1]))
                .then(|| sample(side, sq[0], sq[1]))
                .flatten();
            let col = match (fcol, scol) {
                (Some(f), Some(s)) => [0, 1, 2].map(|c| wf * f[c] + (1.0 - wf) * s[c]),
                (Some(f), None) => f,
                (None, Some(s)) => s,
                (None, None) => match sample(front, fq[0], fq[1]) {
                    Some(f) => f,
                    None => return,
                },
            };
            acc[y * size + x] = col;
            filled[y * size + x] = true;
        });
    }
    dilate(&mut acc, &mut filled, size, 6);
    let mean = {
        let v: Vec<&[f32; 3]> = acc.iter().zip(&filled).filter(|x| *x.1).map(|x| x.0).collect();
        let n = v.len().max(1) as f32;
        [0, 1, 2].map(|c| v.iter().map(|p| p[c]).sum::<f32>() / n)
    };
    let rgb = acc
        .iter()
        .zip(&filled)
        .flat_map(|(c, &f)| (if f { *c } else { mean }).map(|x| x.round().clamp(0.0, 255.0) as u8))
        .collect();
    Texture { width: size as u32, height: size as u32, rgb }
}

pub(crate) fn dilate(acc: &mut [[f32; 3]], filled: &mut [bool], size: usize, passes: usize) {
    for _ in 0..passes {
        let prev = filled.to_vec();
        let src = acc.to_vec();
        for y in 0..size {
            for x in 0..size {
                let i = y * size + x;
                if prev[i] {
                    continue;
                }
                let mut s = [0.0; 3];
                let mut n = 0.0;
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                    if xx >= 0 && yy >= 0 && (xx as usize) < size && (yy as usize) < size {
                        let j = yy as usize * size + xx as usize;
                        if prev[j] {
                            for c in 0..3 {
                                s[c] += src[j][c];
                            }
                            n += 1.0;
                        }
                    }
                }
                if n > 0.0 {
                    acc[i] = s.map(|v| v / n);
                    filled[i] = true;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thirty_degree_rule_is_the_midpoint_of_the_blend() {
        let w = |deg: f32| {
            let a = deg.to_radians();
            front_weight(a.cos(), a.sin())
        };
        assert_eq!(w(0.0), 1.0);
        assert!((w(30.0) - 0.5).abs() < 1e-5, "{}", w(30.0));
        assert!(w(15.0) > 0.6 && w(45.0) < 0.4);
        assert!(w(90.0) < 1e-6);
        // a normal facing away from the profile's camera leaves the frontal photo alone
        assert_eq!(front_weight(0.3, -0.5), 1.0);
    }
}
