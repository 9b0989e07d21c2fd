//! Conformance of `track::ert` with dlib itself: the same images and boxes as
//! `tests/fixtures/ert_dlib_reference.json` (made by `bench/dlib_reference.py` with the dlib Python
//! wheel), the same 68-point model, every landmark within 0.05 px of dlib's.
//!
//! The images are decoded by the `image` crate here and in the fixture: Pillow's libjpeg-turbo and the
//! `image` crate's zune-jpeg differ by up to ±2 grey levels on ~8% of LFPW pixels, which moves dlib's
//! own output by whole pixels, so `bench/dlib_reference.py` runs the ignored
//! `write_decoded_images` below to decode with our decoder and feeds dlib those exact RGB pixels.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use track::ert::{face_box_from_dlib, grey_like_dlib, ShapePredictor};

#[derive(Deserialize)]
struct Fixture {
    dlib_version: String,
    faces: Vec<Face>,
}

#[derive(Deserialize)]
struct Face {
    image: String,
    width: u32,
    height: u32,
    grey_fnv1a64: String,
    box_ltrb: [i64; 4],
    /// dlib's output (the Python wheel), rounded to integers by dlib.
    points: Vec<[i64; 2]>,
    /// dlib's positions before that rounding (its C++ code via `bench/dlib_unrounded.cpp`).
    points_unrounded: Vec<[f64; 2]>,
}

fn data_dir() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/landmarks/lfpw-train")).to_path_buf()
}

fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xCBF2_9CE4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01B3))
}

fn model() -> Option<ShapePredictor> {
    let path = ShapePredictor::default_path();
    if !path.exists() {
        println!(
            "SKIPPED: {} is missing (Debian package libdlib-data); ERT conformance not tested",
            path.display()
        );
        return None;
    }
    Some(ShapePredictor::load(&path).expect("dlib's own model must load"))
}

#[test]
fn dlib_model_structure() {
    let Some(sp) = model() else { return };
    assert_eq!(sp.cascades(), 15);
    assert_eq!(sp.trees_per_cascade(), vec![500; 15]);
    assert_eq!(sp.tree_depths(), vec![4; 15]);
    assert_eq!(sp.feature_pool_sizes(), vec![500; 15]);
    // The mean shape lies in the box's normalised frame, roughly inside the unit square.
    for p in sp.mean_shape() {
        assert!((-0.2..1.2).contains(&p[0]) && (-0.2..1.2).contains(&p[1]), "{p:?}");
    }
}

#[test]
fn matches_dlib_within_0_05_px() {
    let Some(sp) = model() else { return };
    let fixture = load_fixture();
    let c = compare(&sp, &fixture);
    println!(
        "ERT vs dlib {} on {} faces / {} points: rounded like dlib: max {:.3} px mean {:.4} px; \
         unrounded vs dlib's C++ before rounding: max {:.2e} px mean {:.2e} px",
        fixture.dlib_version,
        fixture.faces.len(),
        c.points,
        c.max_rounded,
        c.mean_rounded,
        c.max_unrounded,
        c.mean_unrounded
    );
    assert!(
        c.failures.is_empty(),
        "{} points off by more than 0.05 px:\n{}",
        c.failures.len(),
        c.failures.join("\n")
    );
}

/// Why the evaluator keeps dlib's f32 leaves (module doc of `track::ert`): leaves quantised to 16
/// bits with one scale per leaf — an error of ~1e-4 px per cascade level — already move feature
/// pixels across rounding boundaries, flip splits and put points well beyond 0.05 px from dlib's.
/// Prints the figures for 16, 20 and 24 bits.
#[test]
fn quantised_leaves_do_not_reproduce_dlib() {
    let Some(sp) = model() else { return };
    let fixture = load_fixture();
    for bits in [16, 20, 24] {
        let c = compare(&sp.with_quantised_leaves(bits), &fixture);
        println!(
            "{bits}-bit leaves: {} of {} points more than 0.05 px from dlib; unrounded max {:.3} px mean {:.4} px",
            c.failures.len(),
            c.points,
            c.max_unrounded,
            c.mean_unrounded
        );
        if bits == 16 {
            assert!(c.failures.len() > 10 && c.max_unrounded > 0.2, "16-bit leaves reproduce dlib after all");
        }
    }
}

fn load_fixture() -> Fixture {
    // `ERT_DLIB_FIXTURE` points the tests at a bigger, uncommitted fixture made by the same script
    // (`--count N --out FILE`), for one-off full measurements.
    let fixture_path = std::env::var("ERT_DLIB_FIXTURE").unwrap_or_else(|_| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/ert_dlib_reference.json").to_string()
    });
    let text = std::fs::read_to_string(&fixture_path).unwrap_or_else(|e| panic!("{fixture_path}: {e}"));
    let fixture: Fixture = serde_json::from_str(&text).expect("fixture JSON");
    assert!(fixture.faces.len() >= 20, "fixture has {} faces", fixture.faces.len());
    fixture
}

/// Our landmarks against dlib's on every fixture face.
struct Comparison {
    points: usize,
    max_rounded: f64,
    mean_rounded: f64,
    max_unrounded: f64,
    mean_unrounded: f64,
    /// Points more than 0.05 px from dlib's (rounded or unrounded).
    failures: Vec<String>,
}

fn compare(sp: &ShapePredictor, fixture: &Fixture) -> Comparison {
    let (mut n, mut sum, mut max_rounded, mut max_unrounded, mut sum_unrounded) =
        (0usize, 0f64, 0f64, 0f64, 0f64);
    let mut failures = Vec::new();
    for face in &fixture.faces {
        let path = data_dir().join(&face.image);
        let img = image::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
        assert_eq!((img.width(), img.height()), (face.width, face.height), "{}", face.image);
        let grey = grey_like_dlib(&img);
        let hash = format!("{:016x}", fnv1a64(grey.as_raw()));
        assert_eq!(
            hash, face.grey_fnv1a64,
            "{}: our JPEG decode differs from Pillow's (grey hash), so dlib saw other pixels",
            face.image
        );
        let [l, t, r, b] = face.box_ltrb;
        let out = sp.predict(&grey, &face_box_from_dlib(l, t, r, b));
        assert_eq!(out.points.len(), face.points.len());
        assert_eq!(face.points_unrounded.len(), face.points.len());
        for (k, ((p, q), u)) in out.points.iter().zip(&face.points).zip(&face.points_unrounded).enumerate() {
            // dlib rounds its parts to integers with floor(v + 0.5); compare like with like.
            let rounded = [(p[0] as f64 + 0.5).floor(), (p[1] as f64 + 0.5).floor()];
            let d = ((rounded[0] - q[0] as f64).powi(2) + (rounded[1] - q[1] as f64).powi(2)).sqrt();
            let du = ((p[0] as f64 - u[0]).powi(2) + (p[1] as f64 - u[1]).powi(2)).sqrt();
            n += 1;
            sum += d;
            sum_unrounded += du;
            max_rounded = max_rounded.max(d);
            max_unrounded = max_unrounded.max(du);
            if d > 0.05 || du > 0.05 {
                failures.push(format!("{} point {k}: ours {p:?}, dlib {q:?} (unrounded {u:?})", face.image));
            }
        }
    }
    Comparison {
        points: n,
        max_rounded,
        mean_rounded: sum / n as f64,
        max_unrounded,
        mean_unrounded: sum_unrounded / n as f64,
        failures,
    }
}

/// Not a test: the decoder half of `bench/dlib_reference.py`. Writes every image of `ERT_DECODE_SRC`
/// (sorted, first `ERT_DECODE_COUNT`) as a binary PPM (`NAME.ppm`, RGB as the `image` crate decodes it)
/// into `ERT_DECODE_OUT` (a temp dir the script owns). Fails if the variables are missing.
#[test]
#[ignore = "helper for bench/dlib_reference.py"]
fn write_decoded_images() {
    let src = PathBuf::from(std::env::var("ERT_DECODE_SRC").expect("ERT_DECODE_SRC (image folder)"));
    let out = PathBuf::from(std::env::var("ERT_DECODE_OUT").expect("ERT_DECODE_OUT (output folder)"));
    let count: usize = std::env::var("ERT_DECODE_COUNT").map_or(40, |v| v.parse().expect("ERT_DECODE_COUNT"));
    let mut names: Vec<String> = std::fs::read_dir(&src)
        .expect("read ERT_DECODE_SRC")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| {
            let l = n.to_lowercase();
            l.ends_with(".jpg") || l.ends_with(".jpeg") || l.ends_with(".png")
        })
        .collect();
    names.sort();
    assert!(!names.is_empty(), "no images in {}", src.display());
    for name in names.iter().take(count) {
        let img = image::open(src.join(name)).unwrap_or_else(|e| panic!("{name}: {e}")).to_rgb8();
        let mut bytes = format!("P6\n{} {}\n255\n", img.width(), img.height()).into_bytes();
        bytes.extend_from_slice(img.as_raw());
        std::fs::write(out.join(format!("{name}.ppm")), bytes).expect("write PPM");
    }
}
