//! Ground-truth evaluation of `mpeg4face personalize` (paper §V) on the textured menpo3d scan:
//! `cargo run --release -p mpeg4face --example personalize_eval [-- OUT_DIR]`.
//!
//! Renders the scan from the front and its right profile, finds the 68 landmarks of the frontal
//! image with the tracker's detector + ERT, personalises the MediaPipe canonical face and prints the
//! 3-D landmark error (mm, after similarity alignment) and the photometric error of unseen 45° views,
//! for the generic face, global scaling only, and global + local transforms; with the projected true
//! landmarks instead of detected ones as an oracle row. Writes pictures to OUT_DIR if given.

use animate::personalize::eval::{self, SceneCamera};
use animate::personalize::Options;
use animate::{FaceModel, Frame, RenderOptions, Renderer};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    let out = std::env::args().nth(1).map(PathBuf::from);
    let predictor = track::ert::ShapePredictor::load(track::ert::ShapePredictor::default_path())?;
    let generic = FaceModel::canonical(&data)?;
    let cameras = [
        ("framing camera: 25° (81 mm equivalent) at 0.76 m", SceneCamera::Framing),
        ("orthographic (40 m away)", SceneCamera::Orthographic),
        ("50 mm equivalent at 0.6 m", SceneCamera::Perspective { focal_35mm: 50.0, distance_mm: 600.0 }),
    ];
    for (title, camera) in cameras {
        println!("\n== photos by {title}");
        let pictures = if camera == SceneCamera::Framing { out.as_deref() } else { None };
        scene_rows(&data, &predictor, &generic, camera, pictures)?;
    }
    Ok(())
}

fn scene_rows(
    data: &std::path::Path,
    predictor: &track::ert::ShapePredictor,
    generic: &FaceModel,
    camera: SceneCamera,
    out: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let scene = eval::james_scene_with(data, 512, camera)?;
    let rgb = scene.front.clone();
    let det = track::detect::photo::landmarks_on_photo(&rgb, predictor)
        .map_err(anyhow::Error::msg)?
        .ok_or_else(|| anyhow::anyhow!("no face found in the rendered frontal image"))?;
    let detected = det.landmarks.points.clone();
    let nme = detected
        .iter()
        .zip(&scene.front_truth68)
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
        .sum::<f32>()
        / 68.0;
    println!("frontal landmarks: detector+ERT mean distance from the projected scan landmarks {nme:.2} px");
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)?;
        let mut f = Frame { width: rgb.width(), height: rgb.height(), rgb: rgb.as_raw().clone() };
        animate::compose::draw_points(&mut f, &scene.front_truth68, 2.0, [0, 255, 0]);
        animate::compose::draw_points(&mut f, &detected, 2.0, [255, 0, 0]);
        f.save_png(&dir.join("front-landmarks.png"))?;
        let im =
            |i: &image::RgbImage| Frame { width: i.width(), height: i.height(), rgb: i.as_raw().clone() };
        im(&scene.front).save_png(&dir.join("front.png"))?;
        im(&scene.side).save_png(&dir.join("side.png"))?;
        let mut f = im(&scene.side);
        let side68: Vec<[f32; 2]> =
            scene.truth68.iter().map(|p| eval::project(&scene.side_cam, scene.options, *p)).collect();
        animate::compose::draw_points(&mut f, &side68, 2.0, [0, 255, 0]);
        f.save_png(&dir.join("side-landmarks.png"))?;
        for (name, _, f) in scene.views.iter().chain(&scene.profile_views) {
            f.save_png(&dir.join(format!("scan-{name}.png")))?;
        }
    }
    let known = Options { focal_35mm: camera.focal_35mm(), ..Default::default() };
    let mut rows: Vec<(&str, Options, &[[f32; 2]])> = vec![
        ("generic (no fit)", Options { global: false, local: false, ..known }, &detected),
        ("global scale only", Options { local: false, ..known }, &detected),
        ("global + local, no ear", Options { ear: false, ..known }, &detected),
        ("... no ear, true 2-D landmarks", Options { ear: false, ..known }, &scene.front_truth68),
        ("global + local", known, &detected),
        ("global + local, true 2-D landmarks", known, &scene.front_truth68),
    ];
    if known.focal_35mm.is_some() {
        rows.push(("global + local, fit orthographic", Options { focal_35mm: None, ..known }, &detected));
        rows.push((
            "... no ear, fit orthographic",
            Options { focal_35mm: None, ear: false, ..known },
            &detected,
        ));
    }
    println!(
        "{:<36} {:>7} {:>7} {:>7} {:>8} {:>15} {:>15} | {:>7} {:>5} | {:>7} {:>5} | {:>7} {:>7}",
        "model",
        "mean mm",
        "rms mm",
        "max mm",
        "rms z mm",
        "contour rms/max",
        "inner rms/max",
        "MAE R45",
        "IoU",
        "MAE L45",
        "IoU",
        "MAE R90",
        "MAE L90",
    );
    let mut pictures: Vec<(String, Frame)> = vec![];
    for (name, opts, pts) in rows {
        let t0 = std::time::Instant::now();
        let (fit, s) = eval::run(&scene, generic, pts, &opts)?;
        let l = s.landmarks;
        println!(
            "{:<36} {:>7.2} {:>7.2} {:>7.2} {:>8.2} {:>7.2}/{:<7.2} {:>7.2}/{:<7.2} | {:>7.1} {:>5.3} | {:>7.1} {:>5.3} | {:>7.1} {:>7.1}   ({:.1} s; scale {:.3} {:.3} {:.3})",
            name,
            l.mean_mm,
            l.rms_mm,
            l.max_mm,
            l.rms_depth_mm,
            l.contour_rms_mm,
            l.contour_max_mm,
            l.inner_rms_mm,
            l.inner_max_mm,
            s.views[0].mae,
            s.views[0].iou,
            s.views[1].mae,
            s.views[1].iou,
            s.profile_views[0].mae,
            s.profile_views[1].mae,
            t0.elapsed().as_secs_f32(),
            fit.report.scale[0],
            fit.report.scale[1],
            fit.report.scale[2],
        );
        if let Some(e) = fit.report.ear_depth_shift {
            println!(
                "  ear found at {:?}: sides moved by {e:.3} of the half-width",
                fit.points
                    .side
                    .as_ref()
                    .and_then(|s| s.profile.get(&animate::personalize::profile::ProfileFeature::Ear))
            );
        }
        for w in &fit.report.warnings {
            println!("  warning: {w}");
        }
        if name == "global + local" || name == "generic (no fit)" {
            let tag = if name == "generic (no fit)" { "generic" } else { "fitted" };
            for (k, f) in s.renders.iter().enumerate() {
                pictures.push((format!("{tag}-{}", scene.views[k].0), f.clone()));
            }
            for (k, f) in s.profile_renders.iter().enumerate() {
                pictures.push((format!("{tag}-{}", scene.profile_views[k].0), f.clone()));
            }
            if tag == "fitted" {
                let mut m = fit.model.mesh.clone();
                m.transform(&s.align);
                let mut shape = m.clone();
                shape.texture = None;
                shape.colors = None;
                let mut r = Renderer::new(RenderOptions {
                    width: 512,
                    height: 512,
                    supersample: 2,
                    ..Default::default()
                });
                let cam = &scene.views[0].1;
                pictures.push(("fitted-shape-right45".into(), r.render(&shape, &shape.positions, cam)));
                let tex = fit.model.mesh.texture.clone().unwrap();
                pictures.push(("atlas".into(), Frame { width: tex.width, height: tex.height, rgb: tex.rgb }));
            }
        }
    }
    if let Some(dir) = out {
        let im =
            |i: &image::RgbImage| Frame { width: i.width(), height: i.height(), rgb: i.as_raw().clone() };
        for (name, f) in &pictures {
            f.save_png(&dir.join(format!("{name}.png")))?;
        }
        // two strips for the README (256 px tiles)
        let tile = |f: &Frame| {
            let img = image::RgbImage::from_raw(f.width, f.height, f.rgb.clone()).expect("frame size");
            let t = image::imageops::resize(&img, 256, 256, image::imageops::FilterType::Triangle);
            Frame { width: 256, height: 256, rgb: t.into_raw() }
        };
        let get = |n: &str| pictures.iter().find(|p| p.0 == n).map(|p| p.1.clone()).expect("picture");
        let strip = |frames: Vec<Frame>| {
            let mut it = frames.iter().map(tile);
            let first = it.next().expect("a frame");
            it.fold(first, |a, b| animate::compose::side_by_side(&a, &b, [255, 255, 255]))
        };
        strip(vec![im(&scene.front), im(&scene.side), get("fitted-shape-right45"), get("atlas")])
            .save_png(&dir.join("personal-inputs-fit.png"))?;
        let scan = |n: &str| scene.views.iter().find(|v| v.0 == n).map(|v| v.2.clone()).expect("view");
        strip(vec![
            scan("right45"),
            get("fitted-right45"),
            get("generic-right45"),
            scan("left45"),
            get("fitted-left45"),
        ])
        .save_png(&dir.join("personal-rerender.png"))?;
        println!("pictures written to {}", dir.display());
    }
    Ok(())
}
