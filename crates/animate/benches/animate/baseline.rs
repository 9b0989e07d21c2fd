//! The rasteriser as it was before the speed work of issue 5 (commit 28b7ad9): every one of the
//! s × s samples of a pixel is shaded (full supersampling), then box-filtered. Kept for the bench to
//! compare the current renderer with it in the same run; not used by the crate.

use animate::{Camera, FaceMesh, Frame, RenderOptions};

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn normalize(a: [f32; 3]) -> [f32; 3] {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        let k = 1.0 / n;
        [a[0] * k, a[1] * k, a[2] * k]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// The renderer before issue 5's speed work: s × s full supersampling (every sample shaded).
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
