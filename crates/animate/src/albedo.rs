//! A procedural albedo texture for untextured faces that have texture coordinates (the MediaPipe
//! canonical face, whose own texture is only a UV visualisation).
//!
//! The lips, the lip line and the brows are drawn in UV space from the FDP binding (ISO/IEC
//! 14496-2 Annex C feature points 8.1–8.10 outer lip, 2.2–2.9 inner lip, 4.1–4.6 brows), so the
//! renderer's perspective-correct texture mapping gives them sharp edges that follow the skin as the
//! FAPs deform it. Painting per vertex instead (the fallback, [`crate::models`]) lets the renderer
//! interpolate colours across whole triangles: on a coarse mesh the lip colour smears from the
//! mouth corners onto the cheeks. The texture is generated at load, deterministically.

use crate::binding::FdpBinding;
use crate::mesh::{norm, sub, FaceMesh, Texture};
use fba::{fp, FeaturePoint};

pub(crate) const SKIN: [f32; 3] = [0.87, 0.69, 0.58];
pub(crate) const LIP: [f32; 3] = [0.72, 0.33, 0.33];
pub(crate) const BROW: [f32; 3] = [0.30, 0.22, 0.17];
/// The line where the lips meet, darker than the lips.
const LIP_LINE: [f32; 3] = [0.50, 0.20, 0.21];

/// Outer lip contour: right corner 8.4 over the upper lip to the left corner 8.3 …
const OUTER_UPPER: [(u8, u8); 7] = [(8, 4), (8, 6), (8, 9), (8, 1), (8, 10), (8, 5), (8, 3)];
/// … and back under the lower lip.
const OUTER_LOWER: [(u8, u8); 5] = [(8, 3), (8, 7), (8, 2), (8, 8), (8, 4)];
const INNER_UPPER: [(u8, u8); 5] = [(2, 5), (2, 7), (2, 2), (2, 6), (2, 4)];
const INNER_LOWER: [(u8, u8); 5] = [(2, 4), (2, 8), (2, 3), (2, 9), (2, 5)];
/// Brows from the inner end outwards (right 4.2 → 4.6, left 4.1 → 4.5).
const BROWS: [[(u8, u8); 3]; 2] = [[(4, 2), (4, 4), (4, 6)], [(4, 1), (4, 3), (4, 5)]];

/// The texture for `mesh` (size × size texels), or why it cannot be painted in UV space.
pub(crate) fn paint_texture(
    mesh: &FaceMesh,
    binding: &FdpBinding,
    es0: f32,
    size: u32,
) -> std::result::Result<Texture, String> {
    let uvt = mesh.uv_triangles.as_ref().ok_or("the mesh has no texture coordinates")?;
    let mut vertex_uv: Vec<Option<[f32; 2]>> = vec![None; mesh.positions.len()];
    for (t, k) in mesh.triangles.iter().zip(uvt) {
        for (&v, &i) in t.iter().zip(k) {
            if let (Some(slot), Some(uv)) = (vertex_uv.get_mut(v as usize), mesh.uvs.get(i as usize)) {
                slot.get_or_insert(*uv);
            }
        }
    }
    let s = size as f32;
    // texel space: x = u·size, y = (1 − v)·size (row 0 on top, as `Texture::sample` reads it)
    let texel = |f: FeaturePoint| -> std::result::Result<[f32; 2], String> {
        let bp = binding.points.get(&f).ok_or_else(|| format!("feature point {f} is not bound"))?;
        let w = bp.weights(mesh);
        if w.is_empty() {
            return Err(format!("feature point {f} is not on the surface"));
        }
        let mut uv = [0.0f32; 2];
        for (v, wt) in w {
            let q = vertex_uv
                .get(v as usize)
                .copied()
                .flatten()
                .ok_or_else(|| format!("vertex {v} of feature point {f} has no texture coordinate"))?;
            uv = [uv[0] + wt * q[0], uv[1] + wt * q[1]];
        }
        Ok([uv[0] * s, (1.0 - uv[1]) * s])
    };
    let chain = |pts: &[(u8, u8)]| -> std::result::Result<Vec<[f32; 2]>, String> {
        let p: Vec<[f32; 2]> = pts.iter().map(|&(g, i)| texel(fp(g, i))).collect::<Result<_, _>>()?;
        Ok(catmull_rom(&p, 8))
    };
    let mut outline = chain(&OUTER_UPPER)?;
    outline.pop();
    outline.extend(chain(&OUTER_LOWER)?);
    outline.pop(); // closed: the last point is the first
    let area = polygon_area(&outline);
    if area.abs() < 4.0 || self_intersects(&outline) {
        return Err(format!(
            "the outer-lip contour is degenerate in UV space (area {:.1} texels²)",
            area.abs()
        ));
    }
    // texels per model unit, from the mouth corners (3-D vs UV)
    let pos = binding.positions(mesh);
    let (c3, c4) = (pos.get(&fp(8, 3)), pos.get(&fp(8, 4)));
    let (Some(c3), Some(c4)) = (c3, c4) else { return Err("mouth corners 8.3/8.4 are not bound".into()) };
    let (t3, t4) = (texel(fp(8, 3))?, texel(fp(8, 4))?);
    let per_unit = dist(t3, t4) / norm(sub(*c3, *c4)).max(1e-9);
    if !(per_unit.is_finite() && per_unit > 0.0) {
        return Err("the mouth corners share one texture coordinate".into());
    }
    // the lip line is optional: closed-mouth bindings may not separate the inner lips
    let lip_line: Vec<[f32; 2]> =
        [&INNER_UPPER[..], &INNER_LOWER[..]].iter().filter_map(|c| chain(c).ok()).flatten().collect();
    let brows: Vec<Vec<[f32; 2]>> = BROWS.iter().filter_map(|c| chain(c).ok()).collect();

    let n = size as usize;
    let skin = SKIN.map(to_u8);
    let mut rgb: Vec<u8> = skin.iter().copied().cycle().take(n * n * 3).collect();
    let mut put = |x: usize, y: usize, c: [f32; 3], k: f32| {
        let px = &mut rgb[(y * n + x) * 3..][..3];
        for (o, c) in px.iter_mut().zip(c) {
            *o = to_u8((*o as f32 / 255.0) * (1.0 - k) + c * k);
        }
    };
    // brows: soft strokes, 0.075 ES0 half-width at the inner end tapering to 60 % outwards
    let brow_r = 0.075 * es0 * per_unit;
    for b in &brows {
        for_texels_near(b, brow_r + 1.0, n, |x, y, p| {
            let (d, t) = polyline_distance(b, p);
            let r = brow_r * (1.0 - 0.4 * t);
            let k = smooth(1.0 - d / r);
            if k > 0.0 {
                put(x, y, BROW, k);
            }
        });
    }
    // lips: an anti-aliased edge (coverage of the texel by the inside of the contour), darker
    // towards the line where the lips meet
    let line_w = 0.012 * es0 * per_unit;
    for_texels_near(&outline, 1.0, n, |x, y, p| {
        let (d, _) = polyline_distance_closed(&outline, p);
        let signed = if point_in_polygon(&outline, p) { -d } else { d };
        let cover = (0.5 - signed).clamp(0.0, 1.0);
        if cover > 0.0 {
            let dl = if lip_line.len() > 1 { polyline_distance(&lip_line, p).0 } else { f32::INFINITY };
            let k = (-(dl / line_w.max(0.5)).powi(2)).exp();
            let c = [0, 1, 2].map(|i| LIP[i] * (1.0 - k) + LIP_LINE[i] * k);
            put(x, y, c, cover);
        }
    });
    Ok(Texture { width: size, height: size, rgb })
}

/// The renderer's fast path for the painted face: triangles whose texture footprint (with a texel
/// of margin for bilinear filtering) is plain skin, and every triangle whose corners already share
/// one texture coordinate (eyeballs, mouth cavity), get one marker coordinate, and the skin vertices
/// get the skin colour, so the renderer draws those triangles with vertex colours
/// ([`crate::render`]: shared texture coordinate + vertex colours) — the same colour, without the
/// per-pixel texture lookups. The marker points at a white patch in a corner of the texture, so glTF
/// viewers (base colour = texture × `COLOR_0`) show the vertex colour there too. Returns each
/// changed triangle with its texture coordinates (to restore them, e.g. to build a new atlas); none
/// if the face's coordinates reach the corner patch.
pub(crate) fn flatten_plain_skin(mesh: &mut FaceMesh, skin_vertices: usize) -> Vec<(u32, [u32; 3])> {
    let (Some(tex), Some(uvt), Some(colors)) = (&mut mesh.texture, &mut mesh.uv_triangles, &mut mesh.colors)
    else {
        return vec![];
    };
    let n = tex.width as usize;
    if n < 16 || tex.height as usize != n {
        return vec![];
    }
    let s = n as f32;
    let texel = |uv: [f32; 2]| [uv[0] * s - 0.5, (1.0 - uv[1]) * s - 0.5];
    let patch = 4usize;
    let near_patch = uvt.iter().filter(|k| !(k[0] == k[1] && k[1] == k[2])).flatten().any(|&i| {
        let q = texel(mesh.uvs[i as usize]);
        q[0] < 2.0 * patch as f32 && q[1] > (n - 2 * patch) as f32
    });
    if near_patch {
        return vec![];
    }
    for y in n - patch..n {
        tex.rgb[(y * n) * 3..(y * n + patch) * 3].fill(255);
    }
    let marker = mesh.uvs.len() as u32;
    mesh.uvs.push([1.5 / s, 1.5 / s]);
    let skin = SKIN.map(to_u8);
    let plain = |k: &[u32; 3]| {
        let q = k.map(|i| texel(mesh.uvs[i as usize]));
        let lo =
            |m: usize| (q.iter().map(|p| p[m]).fold(f32::INFINITY, f32::min).floor() - 1.0).max(0.0) as usize;
        let hi = |m: usize| {
            (q.iter().map(|p| p[m]).fold(f32::NEG_INFINITY, f32::max).ceil() + 1.0).max(0.0) as usize
        };
        let (x1, y1) = (hi(0).min(n - 1), hi(1).min(n - 1));
        (lo(1)..=y1).all(|y| (lo(0)..=x1).all(|x| tex.rgb[(y * n + x) * 3..][..3] == skin))
    };
    let mut changed = vec![];
    for (t, k) in uvt.iter_mut().enumerate() {
        if (k[0] == k[1] && k[1] == k[2]) || plain(k) {
            changed.push((t as u32, *k));
            *k = [marker; 3];
        }
    }
    let skin = skin.map(|c| c as f32 / 255.0);
    colors.iter_mut().take(skin_vertices).for_each(|c| *c = skin);
    changed
}

fn to_u8(c: f32) -> u8 {
    (c.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn smooth(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A Catmull-Rom curve through `p` (end points repeated, so the ends stay sharp), `k` samples per
/// span, first and last point included.
fn catmull_rom(p: &[[f32; 2]], k: usize) -> Vec<[f32; 2]> {
    if p.len() < 2 {
        return p.to_vec();
    }
    let at = |i: isize| p[i.clamp(0, p.len() as isize - 1) as usize];
    let mut out = vec![];
    for i in 0..p.len() as isize - 1 {
        let (p0, p1, p2, p3) = (at(i - 1), at(i), at(i + 1), at(i + 2));
        for j in 0..k {
            let t = j as f32 / k as f32;
            let (t2, t3) = (t * t, t * t * t);
            let c = |m: usize| {
                0.5 * (2.0 * p1[m]
                    + (p2[m] - p0[m]) * t
                    + (2.0 * p0[m] - 5.0 * p1[m] + 4.0 * p2[m] - p3[m]) * t2
                    + (3.0 * p1[m] - p0[m] - 3.0 * p2[m] + p3[m]) * t3)
            };
            out.push([c(0), c(1)]);
        }
    }
    out.push(p[p.len() - 1]);
    out
}

fn polygon_area(p: &[[f32; 2]]) -> f32 {
    let n = p.len();
    (0..n).map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1]).sum::<f32>() * 0.5
}

fn self_intersects(p: &[[f32; 2]]) -> bool {
    let n = p.len();
    let cross =
        |o: [f32; 2], a: [f32; 2], b: [f32; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        for j in i + 2..n {
            if (j + 1) % n == i {
                continue; // adjacent through the closing edge
            }
            let (c, d) = (p[j], p[(j + 1) % n]);
            let (d1, d2) = (cross(a, b, c), cross(a, b, d));
            let (d3, d4) = (cross(c, d, a), cross(c, d, b));
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                return true;
            }
        }
    }
    false
}

/// Even-odd test of `p` against the closed polygon `poly` (also used by the per-vertex paint).
pub(crate) fn point_in_polygon(poly: &[[f32; 2]], p: [f32; 2]) -> bool {
    if poly.len() < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn segment_distance(a: [f32; 2], b: [f32; 2], p: [f32; 2]) -> (f32, f32) {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t =
        if l2 > 0.0 { (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (dist(p, [a[0] + t * ab[0], a[1] + t * ab[1]]), t)
}

/// Distance from `p` to an open polyline and where along it (0..1 by segment count) it is nearest.
fn polyline_distance(l: &[[f32; 2]], p: [f32; 2]) -> (f32, f32) {
    let segs = l.len().saturating_sub(1).max(1) as f32;
    let mut best = (f32::INFINITY, 0.0);
    for (i, w) in l.windows(2).enumerate() {
        let (d, t) = segment_distance(w[0], w[1], p);
        if d < best.0 {
            best = (d, (i as f32 + t) / segs);
        }
    }
    best
}

fn polyline_distance_closed(l: &[[f32; 2]], p: [f32; 2]) -> (f32, f32) {
    let (d, t) = polyline_distance(l, p);
    let closing = segment_distance(l[l.len() - 1], l[0], p).0;
    (d.min(closing), t)
}

/// Call `f(x, y, centre)` for every texel whose centre is within `margin` of the box of `pts`.
fn for_texels_near(pts: &[[f32; 2]], margin: f32, n: usize, mut f: impl FnMut(usize, usize, [f32; 2])) {
    let lo = |m: usize| pts.iter().map(|p| p[m]).fold(f32::INFINITY, f32::min) - margin;
    let hi = |m: usize| pts.iter().map(|p| p[m]).fold(f32::NEG_INFINITY, f32::max) + margin;
    let range = |m: usize| {
        let a = (lo(m) - 0.5).floor().max(0.0) as usize;
        let b = ((hi(m) - 0.5).ceil().max(0.0) as usize).min(n.saturating_sub(1));
        a..=b
    };
    for y in range(1) {
        for x in range(0) {
            f(x, y, [x as f32 + 0.5, y as f32 + 0.5]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catmull_rom_passes_through_its_points() {
        let p = [[0.0, 0.0], [1.0, 2.0], [3.0, 2.5], [4.0, 0.0]];
        let c = catmull_rom(&p, 8);
        assert_eq!(c.len(), 3 * 8 + 1);
        for (i, q) in p.iter().enumerate() {
            assert!(dist(c[i * 8], *q) < 1e-5, "{i}: {:?} vs {q:?}", c[i * 8]);
        }
    }

    #[test]
    fn a_bow_tie_is_self_intersecting_a_square_is_not() {
        assert!(self_intersects(&[[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]));
        assert!(!self_intersects(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]));
    }
}
