//! Headless CPU software rasteriser for face meshes (the display stage of paper §VII).
//!
//! Perspective pinhole camera, z-buffer, smooth (Gouraud) shading — Lambert + Blinn lighting per
//! vertex from area-weighted vertex normals, two-sided — with perspective-correct interpolation of
//! texture coordinates, lighting and vertex colours (vertex colours are used on triangles whose
//! texture coordinates are degenerate, e.g. added eyeballs or mouth cavity on a textured mesh),
//! bilinear texture filtering and anti-aliasing by ordered supersampling (s × s samples per pixel,
//! box-filtered). Single-threaded and free of data races or hashing, so the output is bit-for-bit
//! deterministic for the same input.

use crate::mesh::{cross, dot, normalize, sub, FaceMesh};

/// A pinhole camera looking from `eye` at `target`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    pub up: [f32; 3],
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

impl Camera {
    /// A frontal camera (on +z, looking towards −z) that frames the box `lo..hi` with a margin,
    /// for an image of aspect `width / height`.
    pub fn frontal(lo: [f32; 3], hi: [f32; 3], aspect: f32) -> Camera {
        let fov_y_deg = 25.0f32;
        let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0];
        let half_h = ((hi[1] - lo[1]) / 2.0).max((hi[0] - lo[0]) / 2.0 / aspect.max(1e-3)) * 1.12;
        let dist = half_h / (fov_y_deg.to_radians() / 2.0).tan() + (hi[2] - c[2]);
        Camera { eye: [c[0], c[1], c[2] + dist], target: c, up: [0.0, 1.0, 0.0], fov_y_deg }
    }
}

/// Rendering settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    /// Supersampling factor per axis (1 = no anti-aliasing; 2 = 4 samples per pixel).
    pub supersample: u32,
    /// Background colour.
    pub background: [u8; 3],
    /// Direction towards the light in camera space (x right, y up, z towards the viewer).
    pub light: [f32; 3],
    /// Albedo used when the mesh has neither texture nor vertex colours.
    pub base_color: [f32; 3],
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 512,
            height: 512,
            supersample: 2,
            background: [40, 44, 52],
            light: [-0.35, 0.45, 1.0],
            base_color: [0.86, 0.70, 0.60],
        }
    }
}

/// An RGB8 image, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Frame {
    /// Write as PNG (atomically: temp file + rename).
    pub fn save_png(&self, path: &std::path::Path) -> crate::Result<()> {
        let img = image::RgbImage::from_raw(self.width, self.height, self.rgb.clone())
            .ok_or_else(|| crate::AnimateError::invalid("frame", "pixel buffer size mismatch"))?;
        crate::video::write_atomic(path, |tmp| {
            img.save_with_format(tmp, image::ImageFormat::Png)
                .map_err(|e| crate::AnimateError::Image { path: tmp.to_path_buf(), message: e.to_string() })
        })
    }
}

/// A renderer with reusable buffers.
pub struct Renderer {
    pub options: RenderOptions,
    depth: Vec<f32>,
    color: Vec<[u8; 3]>,
    // per-vertex scratch
    screen: Vec<[f32; 4]>, // x, y (samples), 1/w, view-space depth
    lit: Vec<[f32; 2]>,    // Gouraud shade factor and specular term
}

impl Renderer {
    /// A renderer for the given options (supersample is clamped to 1..=4, sizes to ≥ 1).
    pub fn new(mut options: RenderOptions) -> Renderer {
        options.supersample = options.supersample.clamp(1, 4);
        options.width = options.width.max(1);
        options.height = options.height.max(1);
        Renderer { options, depth: vec![], color: vec![], screen: vec![], lit: vec![] }
    }

    /// Render `mesh` with vertex `positions` (same topology as `mesh`, e.g. a deformed frame).
    pub fn render(&mut self, mesh: &FaceMesh, positions: &[[f32; 3]], camera: &Camera) -> Frame {
        let o = self.options;
        let s = o.supersample as usize;
        let (w, h) = (o.width as usize * s, o.height as usize * s);
        let bg = o.background;
        self.depth.clear();
        self.depth.resize(w * h, 0.0); // stores 1/w: 0 = infinitely far
        self.color.clear();
        self.color.resize(w * h, bg);

        // Camera basis: forward f, right r, up u.
        let f = normalize(sub(camera.target, camera.eye));
        let r = normalize(cross(f, camera.up));
        let u = cross(r, f);
        let focal = (h as f32 / 2.0) / (camera.fov_y_deg.to_radians() / 2.0).tan();
        let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
        let world_normals = mesh.vertex_normals(positions);
        let light = normalize(o.light);
        let half = normalize([light[0], light[1], light[2] + 1.0]);
        self.screen.clear();
        self.lit.clear();
        for (p, n) in positions.iter().zip(&world_normals) {
            let d = sub(*p, camera.eye);
            let (xv, yv, zv) = (dot(d, r), dot(d, u), dot(d, f)); // zv > 0 in front
            let inv = if zv > 1e-6 { 1.0 / zv } else { -1.0 };
            self.screen.push([cx + focal * xv * inv, cy - focal * yv * inv, inv, zv]);
            // Gouraud: light each vertex once (camera space: x right, y up, z towards the viewer),
            // two-sided so that the inside of the lips is lit too
            let mut nc = [dot(*n, r), dot(*n, u), -dot(*n, f)];
            if nc[2] < 0.0 {
                nc = [-nc[0], -nc[1], -nc[2]];
            }
            let diff = dot(nc, light).max(0.0);
            let spec = dot(nc, half).max(0.0).powi(24) * 0.12;
            self.lit.push([0.28 + 0.78 * diff, spec]);
        }
        let tex = mesh.texture.as_ref().filter(|_| mesh.uv_triangles.is_some());
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let [i0, i1, i2] = tri.map(|i| i as usize);
            let (a, b, c) = (self.screen[i0], self.screen[i1], self.screen[i2]);
            if a[2] <= 0.0 || b[2] <= 0.0 || c[2] <= 0.0 {
                continue; // behind the camera: faces are never that close, skip rather than clip
            }
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            if area.abs() < 1e-12 {
                continue;
            }
            let minx = a[0].min(b[0]).min(c[0]).floor().max(0.0) as usize;
            let maxx = (a[0].max(b[0]).max(c[0]).ceil() as isize).min(w as isize - 1);
            let miny = a[1].min(b[1]).min(c[1]).floor().max(0.0) as usize;
            let maxy = (a[1].max(b[1]).max(c[1]).ceil() as isize).min(h as isize - 1);
            if maxx < 0 || maxy < 0 || minx > maxx as usize || miny > maxy as usize {
                continue;
            }
            let (maxx, maxy) = (maxx as usize, maxy as usize);
            let inv_area = 1.0 / area;
            let uv_v: Option<[[f32; 2]; 3]> = match (tex, &mesh.uv_triangles) {
                (Some(_), Some(uvt))
                    if !(uvt[t][0] == uvt[t][1] && uvt[t][1] == uvt[t][2] && mesh.colors.is_some()) =>
                {
                    Some(uvt[t].map(|k| mesh.uvs[k as usize]))
                }
                _ => None,
            };
            // per-vertex attributes: lit colour (untextured) or (shade, spec) (textured)
            let lv = [self.lit[i0], self.lit[i1], self.lit[i2]];
            let col_v: [[f32; 3]; 3] = {
                let alb = |i: usize| match &mesh.colors {
                    Some(cs) => cs[i],
                    None => o.base_color,
                };
                let mk = |i: usize, l: [f32; 2]| {
                    let al = alb(i);
                    [al[0] * l[0] + l[1], al[1] * l[0] + l[1], al[2] * l[0] + l[1]]
                };
                [mk(i0, lv[0]), mk(i1, lv[1]), mk(i2, lv[2])]
            };
            let ws = [a[2], b[2], c[2]];
            let edge = |p: [f32; 4], q: [f32; 4]| -> (f32, f32, f32) {
                (p[1] - q[1], q[0] - p[0], p[0] * q[1] - p[1] * q[0])
            };
            // normalised edge functions: l_k(x, y) = A_k x + B_k y + C_k, barycentric of vertex k
            let (a0, b0, c0) = edge(b, c);
            let (a1, b1, c1) = edge(c, a);
            let (a2, b2, c2) = edge(a, b);
            let (a0, b0, c0) = (a0 * inv_area, b0 * inv_area, c0 * inv_area);
            let (a1, b1, c1) = (a1 * inv_area, b1 * inv_area, c1 * inv_area);
            let (a2, b2, c2) = (a2 * inv_area, b2 * inv_area, c2 * inv_area);
            for y in miny..=maxy {
                let py = y as f32 + 0.5;
                let row = y * w;
                // narrow the row to the span where all three edge functions can be ≥ 0 (one-sample
                // margin; the per-sample test below stays exact)
                let (mut xa, mut xb) = (minx as f32, maxx as f32);
                for (ea, eb, ec) in [(a0, b0, c0), (a1, b1, c1), (a2, b2, c2)] {
                    let rest = eb * py + ec;
                    if ea > 1e-12 {
                        xa = xa.max(-rest / ea - 0.5 - 1.0);
                    } else if ea < -1e-12 {
                        xb = xb.min(-rest / ea - 0.5 + 1.0);
                    } else if rest < 0.0 {
                        xb = -1.0;
                    }
                }
                if xb < xa {
                    continue;
                }
                let (minx, maxx) = (xa.floor().max(minx as f32) as usize, (xb.ceil() as usize).min(maxx));
                let px0 = minx as f32 + 0.5;
                let mut l0 = a0 * px0 + b0 * py + c0;
                let mut l1 = a1 * px0 + b1 * py + c1;
                let mut l2 = a2 * px0 + b2 * py + c2;
                for x in minx..=maxx {
                    let (e0, e1, e2) = (l0, l1, l2);
                    l0 += a0;
                    l1 += a1;
                    l2 += a2;
                    if e0 < 0.0 || e1 < 0.0 || e2 < 0.0 {
                        continue;
                    }
                    let invw = e0 * ws[0] + e1 * ws[1] + e2 * ws[2];
                    let idx = row + x;
                    if invw <= self.depth[idx] {
                        continue;
                    }
                    self.depth[idx] = invw;
                    // perspective-correct barycentrics
                    let k = 1.0 / invw;
                    let (p0, p1, p2) = (e0 * ws[0] * k, e1 * ws[1] * k, e2 * ws[2] * k);
                    let rgb = if let (Some(tx), Some(uv)) = (tex, uv_v) {
                        let uu = p0 * uv[0][0] + p1 * uv[1][0] + p2 * uv[2][0];
                        let vv = p0 * uv[0][1] + p1 * uv[1][1] + p2 * uv[2][1];
                        let al = tx.sample(uu, vv);
                        let shade = p0 * lv[0][0] + p1 * lv[1][0] + p2 * lv[2][0];
                        let spec = p0 * lv[0][1] + p1 * lv[1][1] + p2 * lv[2][1];
                        [al[0] * shade + spec, al[1] * shade + spec, al[2] * shade + spec]
                    } else {
                        [
                            p0 * col_v[0][0] + p1 * col_v[1][0] + p2 * col_v[2][0],
                            p0 * col_v[0][1] + p1 * col_v[1][1] + p2 * col_v[2][1],
                            p0 * col_v[0][2] + p1 * col_v[1][2] + p2 * col_v[2][2],
                        ]
                    };
                    self.color[idx] = rgb.map(|c| (c * 255.0 + 0.5).clamp(0.0, 255.0) as u8);
                }
            }
        }
        // resolve: box filter s×s
        let (ow, oh) = (o.width as usize, o.height as usize);
        let mut rgb = vec![0u8; ow * oh * 3];
        let n = (s * s) as u32;
        for y in 0..oh {
            for x in 0..ow {
                let mut acc = [0u32; 3];
                for sy in 0..s {
                    let row = (y * s + sy) * w + x * s;
                    for c in &self.color[row..row + s] {
                        acc[0] += c[0] as u32;
                        acc[1] += c[1] as u32;
                        acc[2] += c[2] as u32;
                    }
                }
                let k = (y * ow + x) * 3;
                for ch in 0..3 {
                    rgb[k + ch] = ((acc[ch] + n / 2) / n) as u8;
                }
            }
        }
        Frame { width: o.width, height: o.height, rgb }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::parse_obj;
    use std::path::Path;

    fn quad() -> FaceMesh {
        parse_obj("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n", Path::new("quad.obj")).unwrap()
    }

    #[test]
    fn covers_the_centre_and_not_the_corner_and_is_deterministic() {
        let m = quad();
        let cam = Camera::frontal([-2.0, -2.0, 0.0], [2.0, 2.0, 0.0], 1.0);
        let mut r = Renderer::new(RenderOptions { width: 64, height: 64, ..Default::default() });
        let f1 = r.render(&m, &m.positions, &cam);
        let f2 = r.render(&m, &m.positions, &cam);
        assert_eq!(f1, f2);
        let px = |x: usize, y: usize| &f1.rgb[(y * 64 + x) * 3..(y * 64 + x) * 3 + 3];
        assert_ne!(px(32, 32), &[40, 44, 52][..]);
        assert_eq!(px(0, 0), &[40, 44, 52][..]);
    }

    #[test]
    fn nearer_surface_wins_the_depth_test() {
        // two overlapping quads, red one nearer (z = 0.5)
        let mut m = parse_obj(
            "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv -1 -1 0.5\nv 1 -1 0.5\nv 1 1 0.5\nv -1 1 0.5\nf 5 6 7 8\nf 1 2 3 4\n",
            Path::new("two.obj"),
        )
        .unwrap();
        let mut cols = vec![[0.0, 0.0, 1.0]; 4];
        cols.extend(vec![[1.0, 0.0, 0.0]; 4]);
        m.colors = Some(cols);
        let cam = Camera::frontal([-2.0, -2.0, 0.0], [2.0, 2.0, 0.5], 1.0);
        let mut r =
            Renderer::new(RenderOptions { width: 32, height: 32, supersample: 1, ..Default::default() });
        let f = r.render(&m, &m.positions, &cam);
        let k = (16 * 32 + 16) * 3;
        assert!(f.rgb[k] > 150 && f.rgb[k + 2] < 30, "{:?}", &f.rgb[k..k + 3]);
    }

    #[test]
    fn antialiasing_produces_intermediate_edge_values() {
        let m = quad();
        let cam = Camera::frontal([-1.3, -1.3, 0.0], [1.3, 1.3, 0.0], 1.0);
        let mut r =
            Renderer::new(RenderOptions { width: 37, height: 37, supersample: 4, ..Default::default() });
        let f = r.render(&m, &m.positions, &cam);
        let fg = f.rgb[(18 * 37 + 18) * 3];
        let bg = 40u8;
        let partial = f.rgb.chunks(3).filter(|p| p[0] > bg + 5 && p[0] + 5 < fg).count();
        assert!(partial > 10, "expected blended edge pixels, found {partial}");
    }
}
