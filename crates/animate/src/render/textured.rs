//! The textured half of the resolve's run shader, four pixels at a time on x86-64 (SSE2, in the
//! baseline): the same operations as [`super::shade`] and [`crate::mesh::Texture::sample`] per
//! lane, so the same bytes as the scalar path.
//!
//! Why by hand: the lips and brows of the default face are painted in texture space, and in the
//! scalar path their pixels made the whole frame 1.44× slower than the per-vertex paint — four
//! `floorf` calls a pixel (x86-64's baseline has no rounding instruction), twelve texel reads and
//! three separate blends; with this path, 1.25×.
//! Here the perspective divide, the wrap and the texel addresses are computed for four pixels in
//! one register, and each pixel's bilinear blend runs on its three channels at once.

use super::TriSetup;
use crate::mesh::Texture;
use std::arch::x86_64::*;

/// Coordinates are wrapped and floored without `floorf` only below this size (the truncation
/// trick holds for |x| < 2³¹; far below that here). Larger, infinite or NaN coordinates — only
/// ever extrapolations outside a triangle — take the scalar path.
const SMALL: f32 = 4_194_304.0; // 2²²

/// `floor` for |a| < 2³¹: truncate, then step down where truncation went up.
#[inline(always)]
fn floor4(a: __m128) -> __m128 {
    // SAFETY: SSE2 is in the x86-64 baseline.
    unsafe {
        let t = _mm_cvtepi32_ps(_mm_cvttps_epi32(a));
        _mm_sub_ps(t, _mm_and_ps(_mm_cmpgt_ps(t, a), _mm_set1_ps(1.0)))
    }
}

/// The texel at byte offset `i` as four f32 lanes (r, g, b, anything finite).
#[inline(always)]
fn texel(rgb: &[u8], i: usize) -> __m128 {
    // SAFETY: SSE2 is in the x86-64 baseline.
    unsafe {
        let word = match rgb.get(i..i + 4) {
            Some(b) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            None => u32::from_le_bytes([rgb[i], rgb[i + 1], rgb[i + 2], 0]), // the last texel
        };
        let z = _mm_setzero_si128();
        let v = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(word as i32), z), z);
        _mm_cvtepi32_ps(v)
    }
}

/// Texel addresses and bilinear weights of four texture lookups (the first half of
/// [`Texture::sample`]), or `None` when a coordinate is not [`SMALL`].
struct Lookups {
    xa: [i32; 4],
    xb: [i32; 4],
    ya: [i32; 4],
    yb: [i32; 4],
    fx: [f32; 4],
    fy: [f32; 4],
}

#[inline(always)]
fn lookups(tex: &Texture, u: __m128, v: __m128) -> Option<Lookups> {
    // SAFETY: SSE2 is in the x86-64 baseline; the loads and stores below are unaligned ones.
    unsafe {
        let splat = _mm_set1_ps;
        let (w, h) = (tex.width as usize, tex.height as usize);
        let abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff));
        let small = _mm_and_ps(
            _mm_cmplt_ps(_mm_and_ps(u, abs_mask), splat(SMALL)),
            _mm_cmplt_ps(_mm_and_ps(v, abs_mask), splat(SMALL)),
        );
        if _mm_movemask_ps(small) != 0b1111 || w == 0 || h == 0 {
            return None;
        }
        let (one, half) = (splat(1.0), splat(0.5));
        let fu = _mm_sub_ps(u, floor4(u));
        let fv = _mm_sub_ps(v, floor4(v));
        let xs = _mm_sub_ps(_mm_mul_ps(fu, splat(w as f32)), half);
        let ys = _mm_sub_ps(_mm_mul_ps(_mm_sub_ps(one, fv), splat(h as f32)), half);
        let (x0, y0) = (floor4(xs), floor4(ys));
        let idx = |k: __m128, hi: usize| {
            let c = _mm_min_ps(_mm_max_ps(k, _mm_setzero_ps()), splat(hi as f32));
            let mut o = [0i32; 4];
            _mm_storeu_si128(o.as_mut_ptr().cast(), _mm_cvttps_epi32(c));
            o
        };
        let lanes = |a: __m128| {
            let mut o = [0.0f32; 4];
            _mm_storeu_ps(o.as_mut_ptr(), a);
            o
        };
        Some(Lookups {
            xa: idx(x0, w - 1),
            xb: idx(_mm_add_ps(x0, one), w - 1),
            ya: idx(y0, h - 1),
            yb: idx(_mm_add_ps(y0, one), h - 1),
            fx: lanes(_mm_sub_ps(xs, x0)),
            fy: lanes(_mm_sub_ps(ys, y0)),
        })
    }
}

/// The bilinear blend of lookup `lane` (the second half of [`Texture::sample`]), 0..1 RGB in
/// the first three lanes.
#[inline(always)]
fn blend(tex: &Texture, l: &Lookups, lane: usize) -> __m128 {
    // SAFETY: SSE2 is in the x86-64 baseline; the loads and stores below are unaligned ones.
    unsafe {
        let w = tex.width as usize;
        let at = |xx: i32, yy: i32| texel(&tex.rgb, (yy as usize * w + xx as usize) * 3);
        let one = _mm_set1_ps(1.0);
        let (fx, fy) = (_mm_set1_ps(l.fx[lane]), _mm_set1_ps(l.fy[lane]));
        let (gx, gy) = (_mm_sub_ps(one, fx), _mm_sub_ps(one, fy));
        let (xa, xb, ya, yb) = (l.xa[lane], l.xb[lane], l.ya[lane], l.yb[lane]);
        let top = _mm_add_ps(_mm_mul_ps(at(xa, ya), gx), _mm_mul_ps(at(xb, ya), fx));
        let bot = _mm_add_ps(_mm_mul_ps(at(xa, yb), gx), _mm_mul_ps(at(xb, yb), fx));
        _mm_div_ps(_mm_add_ps(_mm_mul_ps(top, gy), _mm_mul_ps(bot, fy)), _mm_set1_ps(255.0))
    }
}

/// [`Texture::sample`], bit for bit.
#[target_feature(enable = "sse2")]
pub(super) fn sample(tex: &Texture, u: f32, v: f32) -> [f32; 3] {
    match lookups(tex, _mm_set1_ps(u), _mm_set1_ps(v)) {
        Some(l) => {
            let mut o = [0.0f32; 4];
            // SAFETY: 16-byte array; unaligned store.
            unsafe { _mm_storeu_ps(o.as_mut_ptr(), blend(tex, &l, 0)) };
            [o[0], o[1], o[2]]
        }
        None => tex.sample(u, v),
    }
}

/// Shade `out` (RGB, left to right from pixel centre `px`) of row `py`, all inside the textured
/// triangle `tri`, quantised: what `shade` then `quantise` give pixel by pixel.
#[target_feature(enable = "sse2")]
pub(super) fn shade_run_textured_sse2(tri: &TriSetup, tex: &Texture, px: f32, py: f32, out: &mut [u8]) {
    let splat = _mm_set1_ps;
    let eval = |p: &[f32; 3], x: __m128| {
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(splat(p[0]), x), splat(p[1] * py)), splat(p[2]))
    };
    let n = out.len() / 3;
    let mut k = 0;
    while k < n {
        let lanes = (n - k).min(4);
        let x = _mm_add_ps(splat(px), _mm_setr_ps(k as f32, (k + 1) as f32, (k + 2) as f32, (k + 3) as f32));
        let inv = _mm_div_ps(splat(1.0), eval(&tri.z, x));
        let a = &tri.attr;
        let (u, v) = (_mm_mul_ps(eval(&a[0], x), inv), _mm_mul_ps(eval(&a[1], x), inv));
        let (mut sh, mut sp) = ([0.0f32; 4], [0.0f32; 4]);
        // SAFETY: 16-byte arrays; unaligned stores have no alignment requirement.
        unsafe {
            _mm_storeu_ps(sh.as_mut_ptr(), _mm_mul_ps(eval(&a[2], x), inv));
            _mm_storeu_ps(sp.as_mut_ptr(), _mm_mul_ps(eval(&a[3], x), inv));
        }
        let Some(l) = lookups(tex, u, v) else {
            let (mut us, mut vs) = ([0.0f32; 4], [0.0f32; 4]);
            // SAFETY: as above.
            unsafe {
                _mm_storeu_ps(us.as_mut_ptr(), u);
                _mm_storeu_ps(vs.as_mut_ptr(), v);
            }
            for lane in 0..lanes {
                let c = tex.sample(us[lane], vs[lane]).map(|a| a * sh[lane] + sp[lane]);
                out[(k + lane) * 3..(k + lane) * 3 + 3].copy_from_slice(&c.map(super::quantise));
            }
            k += 4;
            continue;
        };
        for lane in 0..lanes {
            let c = _mm_add_ps(_mm_mul_ps(blend(tex, &l, lane), splat(sh[lane])), splat(sp[lane]));
            // quantise: max(v, 0) turns NaN into 0
            let q = _mm_add_ps(_mm_mul_ps(c, splat(255.0)), splat(0.5));
            let q = _mm_cvttps_epi32(_mm_min_ps(_mm_max_ps(q, _mm_setzero_ps()), splat(255.0)));
            let bytes = _mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(q, q), q)).to_le_bytes();
            out[(k + lane) * 3..(k + lane) * 3 + 3].copy_from_slice(&bytes[..3]);
        }
        k += 4;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_gives_the_scalar_sample_bit_for_bit() {
        // a small odd-sized texture, so wrapping, clamping and the last texel are all reached
        let (w, h) = (7u32, 5u32);
        let rgb = (0..w * h * 3).map(|i| (i * 37 % 256) as u8).collect();
        let tex = Texture { width: w, height: h, rgb };
        let mut coords = vec![0.0f32, -0.0, 1.0, -1.0, 0.5, 1e-9, -1e-9, 0.999_999_9, 3.25, -7.75];
        coords.extend([SMALL, -SMALL, 1e9, -1e9, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, f32::MAX]);
        let mut s = 0x2545_f491_u32; // xorshift: a reproducible spread of coordinates
        for _ in 0..4000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            coords.push((s as f32 / u32::MAX as f32 - 0.5) * 6.0);
        }
        let bits = |c: [f32; 3]| c.map(f32::to_bits);
        let mut vector_path = 0;
        for (i, &u) in coords.iter().enumerate() {
            for &v in coords.iter().skip(i % 7).step_by(97) {
                // SAFETY: SSE2 is in the x86-64 baseline.
                let ours = unsafe { sample(&tex, u, v) };
                assert_eq!(bits(ours), bits(tex.sample(u, v)), "u {u} v {v}");
                vector_path += (u.abs() < SMALL && v.abs() < SMALL) as usize;
            }
        }
        assert!(vector_path > 10_000, "{vector_path} lookups took the vector path");
    }
}
