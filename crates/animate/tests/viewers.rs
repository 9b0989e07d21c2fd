//! The GLB in the viewers people use. Blender 3.4 (Debian, headless) imports the animation of the
//! Xface joy stream on the canonical face, and the evaluated vertices at sampled frames — one of
//! them where a two-way FAP is negative — are where the FAP engine puts them. three.js (GLTFLoader,
//! in Debian's headless Chromium) renders a frame of it with the renderer's camera and lighting, and
//! the image matches the renderer's frame. The tools come from `scripts/install-viewers.sh`; a test
//! whose tool is missing prints a note and passes, unless `MPEG4FACE_REQUIRE_VIEWERS=1` is set, when
//! it fails.

use std::path::{Path, PathBuf};
use std::process::Command;

use animate::{player, FaceModel, FapEngine, RenderOptions, Renderer};
use serde_json::{json, Value};

fn data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// `Some(())` when the tool is there; otherwise a note (or a failure when viewers are required).
fn require(tool: &str, present: bool) -> Option<()> {
    if present {
        return Some(());
    }
    let msg = format!("{tool} is not installed (scripts/install-viewers.sh)");
    if std::env::var("MPEG4FACE_REQUIRE_VIEWERS").is_ok_and(|v| v == "1") {
        panic!("{msg}, and MPEG4FACE_REQUIRE_VIEWERS=1");
    }
    eprintln!("note: {msg}: skipping");
    None
}

/// The joy stream on the canonical face, exported, with the model vertex of every GLB vertex.
struct Export {
    model: FaceModel,
    engine: FapEngine,
    seq: fba::FapSequence,
    glb: PathBuf,
    source_vertex: Vec<usize>,
    metres: f64,
    _dir: tempfile::TempDir,
}

fn export() -> Export {
    export_named(animate::gltf::MorphNames::Fap)
}

fn export_named(names: animate::gltf::MorphNames) -> Export {
    let model = FaceModel::canonical(&data()).unwrap();
    let engine = FapEngine::new(&model);
    let (seq, _) =
        fba::fapfile::read(&data().join("fap/xface/joy.fap"), fba::ReadOptions { lenient: true }).unwrap();
    let (text, bin, _) = animate::gltf::build_named(&model, &engine, &seq, Some(json!({})), names).unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    let source_vertex: Vec<usize> =
        serde_json::from_value(doc["extras"]["mpeg4face"]["source_vertex"].clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("joy.glb");
    std::fs::write(&glb, animate::gltf::glb_bytes(&text, &bin)).unwrap();
    let metres = animate::gltf::metres_per_unit(&model);
    Export { model, engine, seq, glb, source_vertex, metres, _dir: dir }
}

/// The frame and FAP where a FAP that has a morph target is most negative.
fn most_negative(e: &Export) -> (usize, u8, f32) {
    let frames = player::held_frames(&e.seq);
    let mut best = (0, 0u8, 0.0f32);
    for (k, f) in frames.iter().enumerate() {
        let v = e.engine.effective_values(f, &mut vec![]);
        for n in 3..=68u8 {
            if e.engine.basis[n as usize].is_some() && v[n as usize] < best.2 {
                best = (k, n, v[n as usize]);
            }
        }
    }
    best
}

#[test]
fn blender_imports_the_animation_and_its_vertices_follow_the_engine() {
    let blender = Command::new("blender").arg("--version").output().is_ok_and(|o| o.status.success());
    if require("blender", blender).is_none() {
        return;
    }
    let e = export();
    let (k_neg, fap_neg, v_neg) = most_negative(&e);
    assert!(v_neg < 0.0, "the joy stream has a negative FAP");
    let frames = player::held_frames(&e.seq);
    let mut samples = vec![0usize, k_neg, 20, 60, frames.len() - 1];
    samples.sort_unstable();
    samples.dedup();
    let expected: Vec<Vec<[f32; 3]>> = samples
        .iter()
        .map(|&k| {
            let mut pos = vec![];
            e.engine.deform(&frames[k], &mut pos);
            pos
        })
        .collect();
    let r = blender_report(&e, &samples, &expected);
    eprintln!("blender: {r}");
    assert_eq!(r["unmatched"], 0, "every Blender vertex is a GLB vertex");
    for (s, err) in samples.iter().zip(r["max_error_m"].as_array().unwrap()) {
        let err = err.as_f64().unwrap();
        // 0.02 mm on a 15 cm face: float precision of the import, far below any visible motion
        assert!(err < 2e-5, "frame {s}: evaluated vertices {:.3} mm from the engine's", err * 1e3);
    }
    let neg_name = animate::gltf::target_name(fap_neg, false);
    let keys: Vec<&str> = r["shape_keys"].as_array().unwrap().iter().map(|k| k.as_str().unwrap()).collect();
    assert!(keys.contains(&neg_name.as_str()), "{neg_name} among the shape keys {keys:?}");
    eprintln!(
        "FAP {fap_neg} = {v_neg} at frame {k_neg}; max error {:?} m",
        r["max_error_m"].as_array().unwrap()
    );
}

/// Import `e.glb` in Blender and return its report on the evaluated vertices at `samples` against
/// `expected` (model units, one position list per sample).
fn blender_report(e: &Export, samples: &[usize], expected: &[Vec<[f32; 3]>]) -> Value {
    let to_m = |p: [f32; 3]| p.map(|c| c as f64 * e.metres);
    let expected: Vec<Vec<[f64; 3]>> =
        expected.iter().map(|pos| e.source_vertex.iter().map(|&v| to_m(pos[v])).collect()).collect();
    let rest: Vec<[f64; 3]> = e.source_vertex.iter().map(|&v| to_m(e.model.mesh.positions[v])).collect();
    // eyeball rotations are linearised morph targets: not compared
    let eye: std::collections::HashSet<usize> =
        e.model.eyes.iter().flat_map(|x| x.vertices.iter().map(|&v| v as usize)).collect();
    let skip: Vec<usize> =
        (0..e.source_vertex.len()).filter(|&i| eye.contains(&e.source_vertex[i])).collect();
    let dir = e.glb.parent().unwrap();
    let spec = dir.join("expected.json");
    std::fs::write(
        &spec,
        json!({"samples": samples, "expected": expected, "rest": rest, "skip": skip}).to_string(),
    )
    .unwrap();
    let out = dir.join("blender.json");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/viewers/blender_check.py");
    let run = Command::new("blender")
        .args(["-b", "--factory-startup", "--python-exit-code", "1", "--python"])
        .arg(&script)
        .arg("--")
        .args([&e.glb, &spec, &out])
        .output()
        .unwrap();
    assert!(
        run.status.success() && out.exists(),
        "blender failed:\n{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
}

#[test]
fn blender_plays_the_arkit_named_glb_on_arkit_shape_keys() {
    let blender = Command::new("blender").arg("--version").output().is_ok_and(|o| o.status.success());
    if require("blender", blender).is_none() {
        return;
    }
    let mapping = animate::arkit::ArkitMapping::load(&data()).unwrap();
    let e = export_named(animate::gltf::MorphNames::Arkit(&mapping));
    let frames = player::held_frames(&e.seq);
    let columns = mapping.shape_faps();
    let samples = vec![0usize, 20, 35, 60, frames.len() - 1];
    // what the file means: each frame's ARKit weights through the shapes' FAP values, with the
    // frame's own rotations
    let expected: Vec<Vec<[f32; 3]>> = samples
        .iter()
        .map(|&k| {
            let v = e.engine.effective_values(&frames[k], &mut vec![]);
            let w = mapping.weights(&frames[k]);
            let mut u = [0.0f32; fba::FAP_COUNT + 1];
            for (s, col) in columns.iter().enumerate() {
                for (x, c) in u.iter_mut().zip(col) {
                    *x += w[s] * c;
                }
            }
            for n in [23, 24, 25, 26, 48, 49, 50] {
                u[n] = v[n];
            }
            let mut pos = vec![];
            e.engine.deform_values(&u, &mut pos);
            pos
        })
        .collect();
    let r = blender_report(&e, &samples, &expected);
    eprintln!("blender (ARKit names): {r}");
    assert_eq!(r["unmatched"], 0, "every Blender vertex is a GLB vertex");
    let keys: Vec<&str> = r["shape_keys"].as_array().unwrap().iter().map(|k| k.as_str().unwrap()).collect();
    for column in animate::arkit::LIVE_LINK_SHAPES {
        let name = animate::gltf::arkit_target_name(column);
        assert!(keys.contains(&name.as_str()), "{name} among the shape keys {keys:?}");
    }
    for (s, err) in samples.iter().zip(r["max_error_m"].as_array().unwrap()) {
        let err = err.as_f64().unwrap();
        assert!(err < 2e-5, "frame {s}: evaluated vertices {:.3} mm from the file's", err * 1e3);
    }
    // the expression is there: the smile moves the face
    let moved = expected[2]
        .iter()
        .zip(&e.model.mesh.positions)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max) as f64
        * e.metres;
    assert!(moved > 1e-3, "joy's smile moves a vertex {moved} m");
}

#[test]
fn three_js_renders_the_glb_like_the_renderer() {
    let tools = repo().join(".tools/node");
    let present = Path::new("/usr/bin/chromium").exists()
        && tools.join("node_modules/three/build/three.module.js").exists()
        && tools.join("node_modules/puppeteer-core/package.json").exists()
        && Command::new("node").arg("--version").output().is_ok_and(|o| o.status.success());
    if require("chromium + three.js + puppeteer-core", present).is_none() {
        return;
    }
    let e = export();
    let k = 35; // joy's smile
    let frames = player::held_frames(&e.seq);
    let (w, h) = (256u32, 256u32);
    let options = RenderOptions { width: w, height: h, supersample: 1, ..Default::default() };
    let camera = player::face_camera(&e.model, 1.0);
    let mut pos = vec![];
    e.engine.deform(&frames[k], &mut pos);
    let ours = Renderer::new(options).render(&e.model.mesh, &pos, &camera);
    let dir = e.glb.parent().unwrap();
    let params = dir.join("params.json");
    std::fs::write(
        &params,
        json!({
            "width": w, "height": h, "eye": camera.eye, "target": camera.target, "up": camera.up,
            "fov_y_deg": camera.fov_y_deg, "light": options.light, "background": options.background,
            "time": k as f32 / e.seq.fps, "metres": e.metres,
        })
        .to_string(),
    )
    .unwrap();
    let png = dir.join("three.png");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/viewers/three_render.cjs");
    let run = Command::new("node").arg(&script).arg(&tools).args([&e.glb, &params, &png]).output().unwrap();
    assert!(
        run.status.success(),
        "three.js render failed:\n{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let theirs = image::open(&png).unwrap().to_rgb8();
    assert_eq!(theirs.dimensions(), (w, h));
    if let Ok(d) = std::env::var("MPEG4FACE_VIEWER_OUT") {
        ours.save_png(&Path::new(&d).join("ours.png")).unwrap();
        std::fs::copy(&png, Path::new(&d).join("three.png")).unwrap();
    }
    // compared over the pixels either image draws the face in
    let bg = options.background;
    let (mut n, mut sum, mut big) = (0usize, 0u64, 0usize);
    let mut diffs = vec![];
    for (a, b) in ours.rgb.chunks_exact(3).zip(theirs.as_raw().chunks_exact(3)) {
        if a == bg && b == bg {
            continue;
        }
        let d = (0..3).map(|c| (a[c] as i32 - b[c] as i32).unsigned_abs()).max().unwrap();
        n += 1;
        sum += d as u64;
        big += (d > 24) as usize;
        diffs.push(d);
    }
    diffs.sort_unstable();
    let mean = sum as f64 / n.max(1) as f64;
    let p95 = diffs[diffs.len() * 95 / 100];
    let share_big = big as f64 / n.max(1) as f64;
    eprintln!("three.js vs renderer: {n} face pixels, mean max-channel |Δ| {mean:.2}, 95th percentile {p95}, {:.2} % over 24", share_big * 100.0);
    // Tolerance: per-pixel shading (three.js) against per-vertex (the renderer) and edge pixels
    // without anti-aliasing differ by a few levels; a texture or UV fault moves whole regions.
    // Measured: mean 4.7, 95th percentile 16, 2.2 % over 24 (the texture smeared by UVs pinned to
    // one patch and vertex colours read as linear: mean 35, 95th percentile 61, 73 % over 24).
    assert!(mean < 8.0, "mean difference {mean:.2} levels");
    assert!(p95 <= 24, "95th percentile difference {p95} levels");
    assert!(share_big < 0.05, "{:.2} % of face pixels differ by more than 24 levels", share_big * 100.0);
}
