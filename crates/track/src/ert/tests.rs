//! Unit tests of the dlib reader and the evaluator on small synthetic models written in dlib's format.

use super::dlib_format::tests::{put_float, put_int};
use super::*;

/// One synthetic tree: splits (idx1, idx2, thresh) breadth first, then the leaves.
type Tree = (Vec<(u64, u64, f32)>, Vec<Vec<f32>>);

/// A synthetic shape predictor, serialised like dlib's `serialize(shape_predictor)`.
#[derive(Clone)]
struct Model {
    version: i64,
    initial: Vec<f32>,
    /// Per cascade, per tree.
    forests: Vec<Vec<Tree>>,
    anchors: Vec<Vec<u64>>,
    deltas: Vec<Vec<[f32; 2]>>,
}

fn put_column(out: &mut Vec<u8>, v: &[f32]) {
    // Newer dlib format: negated dimensions.
    put_int(out, -(v.len() as i64));
    put_int(out, -1);
    for &x in v {
        put_float(out, x);
    }
}

impl Model {
    fn bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        put_int(&mut b, self.version);
        put_column(&mut b, &self.initial);
        put_int(&mut b, self.forests.len() as i64);
        for trees in &self.forests {
            put_int(&mut b, trees.len() as i64);
            for (splits, leaves) in trees {
                put_int(&mut b, splits.len() as i64);
                for &(i1, i2, th) in splits {
                    put_int(&mut b, i1 as i64);
                    put_int(&mut b, i2 as i64);
                    put_float(&mut b, th);
                }
                put_int(&mut b, leaves.len() as i64);
                for l in leaves {
                    put_column(&mut b, l);
                }
            }
        }
        put_int(&mut b, self.anchors.len() as i64);
        for a in &self.anchors {
            put_int(&mut b, a.len() as i64);
            for &i in a {
                put_int(&mut b, i as i64);
            }
        }
        put_int(&mut b, self.deltas.len() as i64);
        for d in &self.deltas {
            put_int(&mut b, d.len() as i64);
            for p in d {
                put_float(&mut b, p[0]);
                put_float(&mut b, p[1]);
            }
        }
        b
    }

    /// Mean shape on an ellipse in the unit box; one cascade, one depth-1 tree splitting on feature
    /// pixels 0 and 1 (anchored at landmarks 0 and 1, offsets (0.1, 0) and (0, 0)): left leaf moves every point
    /// +0.05 in x, right leaf −0.05.
    fn simple() -> Model {
        let initial: Vec<f32> = (0..PARTS)
            .flat_map(|i| {
                let a = i as f32 / PARTS as f32 * std::f32::consts::TAU;
                [0.5 + 0.3 * a.cos(), 0.5 + 0.4 * a.sin()]
            })
            .collect();
        let left: Vec<f32> = (0..SHAPE_LEN).map(|k| if k % 2 == 0 { 0.05 } else { 0.0 }).collect();
        let right: Vec<f32> = left.iter().map(|v| -v).collect();
        Model {
            version: 1,
            initial,
            forests: vec![vec![(vec![(0, 1, 10.0)], vec![left, right])]],
            anchors: vec![vec![0, 1]],
            deltas: vec![vec![[0.1, 0.0], [0.0, 0.0]]],
        }
    }
}

fn load(m: &Model) -> Result<ShapePredictor, ErtError> {
    ShapePredictor::from_bytes(&m.bytes(), Path::new("synthetic.dat"))
}

/// Image-pixel position (dlib rounding) of a normalised point for a box.
fn pixel_of(face: &FaceBox, p: [f32; 2]) -> (i64, i64) {
    let [l, t, r, b] = dlib_corners(face);
    (((r - l) * p[0] as f64 + l + 0.5).floor() as i64, ((b - t) * p[1] as f64 + t + 0.5).floor() as i64)
}

#[test]
fn synthetic_model_loads_with_its_structure() {
    let sp = load(&Model::simple()).unwrap();
    assert_eq!(sp.cascades(), 1);
    assert_eq!(sp.trees_per_cascade(), vec![1]);
    assert_eq!(sp.tree_depths(), vec![1]);
    assert_eq!(sp.feature_pool_sizes(), vec![2]);
    assert_eq!(sp.mean_shape()[0], [Model::simple().initial[0], Model::simple().initial[1]]);
}

#[test]
fn split_goes_left_when_difference_exceeds_threshold() {
    let m = Model::simple();
    let sp = load(&m).unwrap();
    let face = FaceBox { left: 10.0, top: 20.0, width: 101.0, height: 81.0 };
    let f0 = [m.initial[0] + 0.1, m.initial[1]];
    let f1 = [m.initial[2], m.initial[3]];
    let (p0, p1) = (pixel_of(&face, f0), pixel_of(&face, f1));
    assert_ne!(p0, p1);
    for (v0, v1, dx) in [(200u8, 100u8, 0.05f32), (100, 95, -0.05), (100, 90, -0.05), (101, 90, 0.05)] {
        let mut img = GrayImage::new(160, 140);
        img.put_pixel(p0.0 as u32, p0.1 as u32, image::Luma([v0]));
        img.put_pixel(p1.0 as u32, p1.1 as u32, image::Luma([v1]));
        let out = sp.predict(&img, &face);
        for (k, p) in out.points.iter().enumerate() {
            let ex = 100.0 * (m.initial[2 * k] + dx) + 10.0;
            let ey = 80.0 * m.initial[2 * k + 1] + 20.0;
            assert!((p[0] - ex).abs() < 1e-4 && (p[1] - ey).abs() < 1e-4, "{v0}-{v1}: point {k} {p:?}");
        }
    }
}

#[test]
fn pixels_outside_the_image_read_as_zero() {
    let m = Model::simple();
    let sp = load(&m).unwrap();
    // Shift the box so feature pixel 0 (right of landmark 0, the rightmost point) falls off the right
    // edge while pixel 1 stays inside.
    let face = FaceBox { left: 0.0, top: 0.0, width: 101.0, height: 101.0 };
    let p0 = pixel_of(&face, [m.initial[0] + 0.1, m.initial[1]]);
    let p1 = pixel_of(&face, [m.initial[2], m.initial[3]]);
    let w = p0.0 as u32; // p0 is at column w: just outside
    assert!(p1.0 < w as i64);
    let mut img = GrayImage::from_pixel(w, 101, image::Luma([255]));
    img.put_pixel(p1.0 as u32, p1.1 as u32, image::Luma([0]));
    // 0 (outside) − 0 > 10 is false → right leaf.
    let out = sp.predict(&img, &face);
    assert!((out.points[5][0] - (100.0 * (m.initial[10] - 0.05))).abs() < 1e-4);
    // Same box on a wide image: 255 − 0 > 10 → left leaf.
    let mut img = GrayImage::from_pixel(w + 1, 101, image::Luma([255]));
    img.put_pixel(p1.0 as u32, p1.1 as u32, image::Luma([0]));
    let out = sp.predict(&img, &face);
    assert!((out.points[5][0] - (100.0 * (m.initial[10] + 0.05))).abs() < 1e-4);
}

#[test]
fn similarity_recovers_rotation_and_scale() {
    let sp = load(&Model::simple()).unwrap();
    let (s, th) = (1.7f64, 0.3f64);
    let (c, si) = (s * th.cos(), s * th.sin());
    let mut cur = [0f32; SHAPE_LEN];
    for (q, p) in cur.chunks_exact_mut(2).zip(sp.initial_shape.chunks_exact(2)) {
        let (x, y) = (p[0] as f64, p[1] as f64);
        q[0] = (c * x - si * y + 3.0) as f32;
        q[1] = (si * x + c * y - 2.0) as f32;
    }
    let m = sp.similarity_from_mean(&cur);
    let expect = [c, -si, si, c];
    for k in 0..4 {
        assert!((m[k] as f64 - expect[k]).abs() < 1e-5, "{m:?} vs {expect:?}");
    }
}

#[test]
fn face_box_and_dlib_rectangle_convert_both_ways() {
    let f = face_box_from_dlib(97, 180, 283, 366);
    assert_eq!(f, FaceBox { left: 97.0, top: 180.0, width: 187.0, height: 187.0 });
    assert_eq!(dlib_corners(&f), [97.0, 180.0, 283.0, 366.0]);
}

#[test]
fn grey_conversion_is_integer_mean() {
    let rgb = RgbImage::from_raw(2, 1, vec![255, 255, 254, 1, 1, 0]).unwrap();
    assert_eq!(grey_like_dlib(&rgb).as_raw(), &vec![254, 0]);
    // Every channel sum, in an image whose width leaves a remainder after the 32-pixel steps.
    let pixels: Vec<[u8; 3]> = (0..=765u32)
        .flat_map(|s| {
            [
                [(s / 3) as u8, ((s + 1) / 3) as u8, s.div_ceil(3) as u8],
                [(s.min(255)) as u8, (s.saturating_sub(255).min(255)) as u8, s.saturating_sub(510) as u8],
            ]
        })
        .collect();
    let (w, h) = (pixels.len() as u32 / 2, 2);
    let rgb = RgbImage::from_raw(w, h, pixels.iter().flatten().copied().collect()).unwrap();
    let want: Vec<u8> =
        pixels.iter().map(|p| ((p[0] as u32 + p[1] as u32 + p[2] as u32) / 3) as u8).collect();
    assert_eq!(grey_like_dlib(&rgb).as_raw(), &want);
}

fn err_text(m: &Model) -> String {
    load(m).unwrap_err().to_string()
}

#[test]
fn wrong_version_is_rejected() {
    let mut m = Model::simple();
    m.version = 2;
    let e = err_text(&m);
    assert!(e.contains("synthetic.dat") && e.contains("version 1") && e.contains("version 2"), "{e}");
}

#[test]
fn split_index_outside_feature_pool_is_rejected() {
    let mut m = Model::simple();
    m.forests[0][0].0[0].1 = 2;
    let e = err_text(&m);
    assert!(e.contains("cascade 0 tree 0 split 0") && e.contains("only 2"), "{e}");
}

#[test]
fn anchor_outside_shape_is_rejected() {
    let mut m = Model::simple();
    m.anchors[0][1] = 68;
    let e = err_text(&m);
    assert!(e.contains("anchor landmark < 68") && e.contains("found 68"), "{e}");
}

#[test]
fn leaf_count_must_match_splits() {
    let mut m = Model::simple();
    let extra = m.forests[0][0].1[0].clone();
    m.forests[0][0].1.push(extra);
    let e = err_text(&m);
    assert!(e.contains("1 splits and 3 leaves"), "{e}");
}

#[test]
fn leaf_length_must_match_shape() {
    let mut m = Model::simple();
    m.forests[0][0].1[1].pop();
    let e = err_text(&m);
    assert!(e.contains("leaf 1 with 136 values") && e.contains("135 values"), "{e}");
}

#[test]
fn pixel_offsets_must_match_anchors() {
    let mut m = Model::simple();
    m.deltas[0].pop();
    let e = err_text(&m);
    assert!(e.contains("2 pixel offsets in cascade 0"), "{e}");
}

#[test]
fn non_68_point_models_are_rejected() {
    let mut m = Model::simple();
    m.initial.truncate(10);
    for leaves in &mut m.forests[0][0].1 {
        leaves.truncate(10);
    }
    let e = err_text(&m);
    assert!(e.contains("68-landmark") && e.contains("found 5"), "{e}");
}

#[test]
fn non_finite_values_are_rejected() {
    let mut m = Model::simple();
    m.forests[0][0].0[0].2 = f32::NAN;
    let e = err_text(&m);
    assert!(e.contains("threshold") && e.contains("non-finite"), "{e}");
}

#[test]
fn trailing_bytes_are_rejected() {
    let mut b = Model::simple().bytes();
    b.push(0);
    let e = ShapePredictor::from_bytes(&b, Path::new("x.dat")).unwrap_err().to_string();
    assert!(e.contains("1 trailing bytes"), "{e}");
}

#[test]
fn every_truncation_is_a_clear_error() {
    let b = Model::simple().bytes();
    for len in 0..b.len() {
        let e = ShapePredictor::from_bytes(&b[..len], Path::new("cut.dat")).unwrap_err().to_string();
        assert!(e.contains("cut.dat") && e.contains("truncated") && e.contains("expected"), "len {len}: {e}");
    }
}

#[test]
fn missing_file_names_the_path() {
    let e = ShapePredictor::load("/nonexistent/sp.dat").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/sp.dat"), "{e}");
}

proptest::proptest! {
    /// Corrupting any byte gives a model or an error, never a panic or a huge allocation.
    #[test]
    fn corrupted_bytes_never_panic(pos in 0usize..10_000, byte in 0u8..=255) {
        let mut b = Model::simple().bytes();
        let pos = pos % b.len();
        b[pos] = byte;
        if let Ok(sp) = ShapePredictor::from_bytes(&b, Path::new("fuzz.dat")) {
            let img = GrayImage::from_pixel(50, 50, image::Luma([7]));
            let out = sp.predict(&img, &FaceBox { left: 5.0, top: 5.0, width: 40.0, height: 40.0 });
            proptest::prop_assert_eq!(out.points.len(), 68);
        }
    }
}

#[test]
fn every_accumulate_path_gives_the_same_bits() {
    // 3 cascades × 70 trees of depth 2 (more than one 64-tree block of the blocked evaluator) and one
    // of 3 trees (fewer than the pipelined evaluator's lead), with pseudo-random leaves.
    let mut m = Model::simple();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    m.forests = [70, 70, 70, 3]
        .into_iter()
        .map(|trees| {
            (0..trees)
                .map(|t| {
                    let splits = vec![(0, 1, rnd() * 50.0), (1, 0, rnd() * 50.0), ((t % 2) as u64, 1, rnd())];
                    let leaves = (0..4).map(|_| (0..SHAPE_LEN).map(|_| rnd() * 1e-3).collect()).collect();
                    (splits, leaves)
                })
                .collect()
        })
        .collect();
    m.anchors = vec![vec![0, 1]; 4];
    m.deltas = vec![vec![[0.1, 0.0], [0.0, 0.05]]; 4];
    let sp = load(&m).unwrap();
    for (v0, v1) in [(0u8, 0u8), (200, 10), (10, 200), (128, 127)] {
        let values = [v0, v1];
        for c in &sp.cascades {
            let leaves = &sp.leaves[c.leaf_base..];
            let mut a = sp.initial_shape;
            let mut b = sp.initial_shape;
            let mut d = sp.initial_shape;
            let mut e = sp.initial_shape;
            let mut f = sp.initial_shape;
            ShapePredictor::accumulate(c, leaves, &values, &mut a);
            ShapePredictor::accumulate_blocked_body::<32>(c, leaves, &values, &mut b);
            ShapePredictor::accumulate_blocked_body::<64>(c, leaves, &values, &mut d);
            ShapePredictor::accumulate_blocked(c, leaves, &values, &mut e);
            ShapePredictor::accumulate_body(c, leaves, &values, &mut f);
            // Reference: tree by tree, coordinate by coordinate.
            let mut r = sp.initial_shape;
            for t in 0..c.trees {
                let s = &c.splits[t * c.splits_per_tree..(t + 1) * c.splits_per_tree];
                let mut i = 0;
                while i < s.len() {
                    let left =
                        (values[s[i].idx1 as usize] as f32 - values[s[i].idx2 as usize] as f32) > s[i].thresh;
                    i = if left { 2 * i + 1 } else { 2 * i + 2 };
                }
                let off = (t * (c.splits_per_tree + 1) + i - s.len()) * SHAPE_LEN;
                for k in 0..SHAPE_LEN {
                    r[k] += leaves[off + k];
                }
            }
            let bits = |x: &[f32; SHAPE_LEN]| x.map(f32::to_bits);
            assert_eq!(bits(&a), bits(&r));
            assert_eq!(bits(&b), bits(&r));
            assert_eq!(bits(&d), bits(&r));
            assert_eq!(bits(&e), bits(&r));
            assert_eq!(bits(&f), bits(&r));
        }
    }
}

#[test]
fn odd_boxes_and_images_never_panic() {
    let sp = load(&Model::simple()).unwrap();
    let img = GrayImage::from_pixel(40, 30, image::Luma([9]));
    let empty = GrayImage::new(0, 0);
    let boxes = [
        FaceBox { left: f32::NAN, top: 0.0, width: 10.0, height: 10.0 },
        FaceBox { left: 0.0, top: 0.0, width: 0.0, height: 0.0 },
        FaceBox { left: -1e30, top: 1e30, width: 1e30, height: -5.0 },
        FaceBox { left: f32::INFINITY, top: 0.0, width: f32::INFINITY, height: 1.0 },
        FaceBox { left: 1e6, top: 1e6, width: 50.0, height: 50.0 },
    ];
    for face in &boxes {
        for im in [&img, &empty] {
            assert_eq!(sp.predict(im, face).points.len(), 68);
        }
    }
    // A box entirely outside the image reads only zeros: 0 − 0 > 10 is false → right leaf.
    let out = sp.predict(&img, &boxes[4]);
    let m = Model::simple();
    assert!((out.points[3][0] - (1e6 + 49.0 * (m.initial[6] - 0.05))).abs() < 0.1);
}
