//! `mpeg4face selftest`: the closed-loop, end-to-end accuracy check of the whole system (paper §VII).
//!
//! A known FAP performance (`learn::synth`: coarticulated speech, expressions, blinks, brow raises and
//! head motion) drives the textured 3-D scan `menpo3d-james` through the FAP engine; the renderer films
//! it with a known pinhole camera into an H.264 video. `mpeg4face run` then turns that video back into
//! FAPs three times — with the camera (3-D recovery, §III-E), without it (the learned mapper, §IV) and
//! by the fit through the face model with a nominal camera (`run --fit`) — and
//! the recovered `anim.fap` files are compared with the FAPs that made the video, per FAP group, in
//! FAP units (the standard's units: FAPU/1024 of the face's own proportions, 1e-5 rad for rotations).
//!
//! Everything the pipeline sees is pixels in a video file: the tracker, the FAPUs, the neutral face
//! and the head pose are all estimated, so this is the project's honest end-to-end figure.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use fba::{FapFrame, FapSequence};
use learn::scoring::{FapScorer, GroupScore};
use pipeline::{data_dir, load_model, FapPath, FapSource, Outputs, Pipeline, PipelineConfig};
use serde::Serialize;

use crate::exit::{pipeline as perr, user};
use crate::terminal::{print_notices, print_summary, Bars};

/// `pred` against `truth` per FAP group ([`FapScorer::compare`]), with the overall err/true and
/// correlation (means over groups).
fn compare(truth: &FapSequence, pred: &FapSequence) -> (Vec<GroupScore>, f64, f64) {
    let groups = FapScorer::compare(truth, pred).groups();
    let (rel, corr) = FapScorer::overall(&groups);
    (groups, rel, corr)
}

/// Render a known performance, run the system on it, compare the FAPs.
#[derive(Args, Debug)]
pub struct SelftestArgs {
    /// Frames of performance (at 25 fps), after 10 neutral frames.
    #[arg(long, default_value_t = 200)]
    pub frames: usize,
    /// Seed of the synthetic performance.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Largest head yaw/pitch of the performance, degrees.
    #[arg(long, default_value_t = 12.0)]
    pub head_degrees: f32,
    /// Width and height of the rendered video.
    #[arg(long, default_value_t = 480)]
    pub size: u32,
    /// Keep the video, the ground truth and both runs' outputs in this folder.
    #[arg(long)]
    pub keep: Option<PathBuf>,
    /// The shared data folder (models3d/...).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Run the system with the causal Kalman filter's landmarks (`run --no-smooth`) instead of the
    /// offline smoothed ones.
    #[arg(long)]
    pub no_smooth: bool,
}

#[derive(Serialize, Debug)]
pub struct PathReport {
    pub path: String,
    /// "tracked": the pipeline's own landmarks from the video (the end-to-end figure); "exact": the
    /// true projections of the scan's 68 landmark points, which isolates the FAP recovery from the
    /// tracker.
    pub landmarks: &'static str,
    pub frames: usize,
    pub tracked_frames: usize,
    pub groups: Vec<GroupScore>,
    /// The mean over groups of err/true (every group weighs the same).
    pub overall_relative: f64,
    /// The mean over groups of the correlation.
    pub overall_correlation: f64,
    /// Eyeball FAPs 23–26 of `anim.fap` against the gaze the video shows: RMS error in degrees over
    /// the frames that carry them, and how many frames did (the rendered scan has painted eyes,
    /// which never turn, so the gaze it shows is 0; the performance's own gaze is not in the
    /// pixels). `anim.fap` sends a gated-out eye as centred ([`pipeline::unmeasured`]), so every
    /// frame with a face counts.
    pub gaze_rms_deg: Option<f64>,
    pub gaze_frames: usize,
}

/// RMS (degrees) of the eyeball FAPs of `pred` against `truth`, and the frames that carry them.
fn gaze_error(truth: &FapSequence, pred: &FapSequence) -> (Option<f64>, usize) {
    let (mut sum, mut n, mut frames) = (0.0, 0usize, 0usize);
    for (t, p) in truth.frames.iter().zip(&pred.frames) {
        let mut any = false;
        for fap in 23u8..=26 {
            if let Some(v) = p.get(fap) {
                let e = ((v - t.get(fap).unwrap_or(0.0)) as f64 * 1e-5).to_degrees();
                sum += e * e;
                n += 1;
                any = true;
            }
        }
        frames += usize::from(any);
    }
    ((n > 0).then(|| (sum / n as f64).sqrt()), frames)
}

#[derive(Serialize, Debug)]
pub struct SelftestReport {
    pub model: String,
    pub frames: usize,
    pub size: u32,
    pub seed: u64,
    pub head_degrees: f32,
    pub camera: serde_json::Value,
    pub paths: Vec<PathReport>,
    /// Paths whose run failed, with the error.
    pub failed: Vec<String>,
}

/// The renderer's camera as a calibrated pinhole camera (recon's convention: x right, y down, z
/// forward; pixel origin at the top-left pixel's centre, where the renderer samples pixel centres).
fn calibrated(cam: &animate::render::Camera, size: u32) -> recon::camera::Camera {
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let v = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let f = (v(cam.target) - v(cam.eye)).normalize();
    let r = f.cross(&v(cam.up)).normalize();
    let u = r.cross(&f);
    let rot = Matrix3::from_rows(&[r.transpose(), (-u).transpose(), f.transpose()]);
    let rot = Rotation3::from_matrix_unchecked(rot);
    let t = -(rot * v(cam.eye));
    let h = size as f64;
    let focal = (h / 2.0) / ((cam.fov_y_deg as f64).to_radians() / 2.0).tan();
    let c = h / 2.0 - 0.5;
    recon::camera::Camera::new(recon::camera::Intrinsics::new(focal, focal, c, c)).with_pose(rot, t)
}

/// The ground-truth performance: 10 neutral frames, then `frames` of synthetic performance.
fn performance(a: &SelftestArgs) -> FapSequence {
    let spec = learn::synth::PerformanceSpec {
        seconds: a.frames as f32 / 25.0,
        fps: 25.0,
        head_degrees: a.head_degrees,
        seed: a.seed,
        ..Default::default()
    };
    let perf = learn::synth::generate(&spec);
    let mut seq = FapSequence::new(format!("selftest seed {}", a.seed), 25.0);
    let mut neutral = FapFrame::default();
    for d in fba::fap::paper_faps() {
        neutral.set(d.number, 0.0);
    }
    seq.frames.extend(std::iter::repeat_n(neutral, 10));
    seq.frames.extend(perf.frames);
    seq
}

pub fn run_selftest(a: &SelftestArgs) -> anyhow::Result<()> {
    if !(128..=1024).contains(&a.size) || !a.size.is_multiple_of(2) {
        return Err(user(format!("--size {} must be an even number in 128..=1024", a.size)));
    }
    if a.frames == 0 || a.frames > 5000 {
        return Err(user(format!("--frames {} must be in 1..=5000", a.frames)));
    }
    let tmp = tempfile::tempdir().context("making a temporary folder")?;
    let dir = match &a.keep {
        Some(d) => {
            std::fs::create_dir_all(d).map_err(|e| user(format!("{}: {e}", d.display())))?;
            d.clone()
        }
        None => tmp.path().to_path_buf(),
    };
    let data = data_dir(a.data.as_deref());
    let (model, _) = load_model("james", &data).map_err(perr)?;
    // ground truth from the engine whose feature points move exactly as the FAPs say, so that the
    // loop measures tracking and recovery, not the player's overlapping zones
    let engine = animate::FapEngine::exact_feature_points(&model);
    let mut truth = performance(a);
    if model.eyes.is_empty() {
        // what the video shows: a model without eyeballs cannot turn its eyes
        for f in &mut truth.frames {
            for n in 23u8..=26 {
                f.set(n, 0.0);
            }
        }
    }
    fba::fapfile::write(&dir.join("truth.fap"), &truth, fba::fapfile::Dialect::Mpeg4).map_err(user)?;

    // Film the performance: the face fills about half the frame, as in a webcam close-up.
    let mut cam = animate::player::face_camera(&model, 1.0);
    for k in 0..3 {
        cam.eye[k] = cam.target[k] + (cam.eye[k] - cam.target[k]) * 1.8;
    }
    let camera = calibrated(&cam, a.size);
    camera.save(&dir.join("camera.json")).map_err(user)?;
    let video = dir.join("selftest.mp4");
    let bound = scan_landmarks(&data, &model)?;
    let exact = render_video(&model, &engine, &truth, &cam, &camera, &bound, a.size, &video)?;
    let exact_track = track::tracker::Track {
        fps: 25.0,
        width: a.size,
        height: a.size,
        method: "exact projections".into(),
        model: "menpo3d-james landmarks".into(),
        frames: exact
            .into_iter()
            .enumerate()
            .map(|(i, p)| track::tracker::TrackFrame {
                index: i,
                time: i as f64 / 25.0,
                landmarks: Some(p),
                irises: None,
                iris_radii: None,
                face_box: None,
                confidence: 1.0,
                mesh: None,
            })
            .collect(),
    };

    let mut paths = Vec::new();
    let mut failed = Vec::new();
    let sources = [
        ("camera", FapSource::Camera(dir.join("camera.json"))),
        ("learned", FapSource::Mapper(None)),
        ("fit", FapSource::Fit(None)),
    ];
    for (label, fap_source) in sources.clone() {
        let out = dir.join(format!("run-{label}"));
        let config = PipelineConfig {
            fap_source,
            model: "canonical".into(),
            neutral: Some(0),
            smooth: !a.no_smooth,
            size: 256,
            data: a.data.clone(),
            ..PipelineConfig::default()
        };
        let mut outputs = Outputs::all(&out);
        if a.keep.is_none() {
            outputs = outputs.without_videos();
        }
        let summary = match Pipeline::new(config).and_then(|p| p.run(&video, &outputs, &mut Bars::default()))
        {
            Ok(s) => s,
            Err(e) => {
                let e = perr(e);
                eprintln!("selftest: the {label} run failed: {e:#}");
                failed.push(format!("{label}: {e:#}"));
                continue;
            }
        };
        for w in &summary.warnings {
            eprintln!("warning: {w}");
        }
        print_summary(&summary, &out);
        let (pred, _) =
            fba::fapfile::read(&out.join("anim.fap"), fba::ReadOptions { lenient: false }).map_err(user)?;
        let (groups, rel, corr) = compare(&truth, &pred);
        let (gaze_rms_deg, gaze_frames) = gaze_error(&truth, &pred);
        paths.push(PathReport {
            path: summary.fap_path.clone(),
            landmarks: "tracked",
            frames: truth.frames.len(),
            tracked_frames: summary.tracked_frames,
            groups,
            overall_relative: rel,
            overall_correlation: corr,
            gaze_rms_deg,
            gaze_frames,
        });
    }
    for (label, source) in sources {
        let path = FapPath::load_in(&source, &data_dir(a.data.as_deref())).map_err(perr)?;
        let result = path
            .faps(&exact_track, Some(0))
            .map_err(perr)
            .with_context(|| format!("{label}, exact landmarks"))?;
        print_notices(&result.notices);
        let pred = result.faps;
        if a.keep.is_some() {
            let f = dir.join(format!("exact-{label}.fap"));
            fba::fapfile::write(&f, &pred, fba::fapfile::Dialect::Mpeg4).map_err(user)?;
        }
        let (groups, rel, corr) = compare(&truth, &pred);
        paths.push(PathReport {
            path: path.describe(),
            landmarks: "exact",
            frames: truth.frames.len(),
            tracked_frames: truth.frames.len(),
            groups,
            overall_relative: rel,
            overall_correlation: corr,
            gaze_rms_deg: None,
            gaze_frames: 0,
        });
    }
    let report = SelftestReport {
        model: model.mesh.name.clone(),
        frames: truth.frames.len(),
        size: a.size,
        seed: a.seed,
        head_degrees: a.head_degrees,
        camera: serde_json::from_str(&camera.to_json()).unwrap_or_default(),
        paths,
        failed: failed.clone(),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    if let Some(d) = &a.keep {
        fba::write_atomic(&d.join("selftest.json"), serde_json::to_string_pretty(&report)?.as_bytes())
            .map_err(user)?;
    }
    if !failed.is_empty() {
        return Err(anyhow::anyhow!("{} of the runs failed: {}", failed.len(), failed.join("; ")));
    }
    Ok(())
}

/// Render `seq` to `out`; returns, per frame, the true image positions of the scan's 68 landmarks.
#[allow(clippy::too_many_arguments)]
fn render_video(
    model: &animate::FaceModel,
    engine: &animate::FapEngine,
    seq: &FapSequence,
    cam: &animate::render::Camera,
    camera: &recon::camera::Camera,
    landmarks: &[animate::BoundPoint],
    size: u32,
    out: &Path,
) -> anyhow::Result<Vec<Vec<[f32; 2]>>> {
    let opts = animate::RenderOptions { width: size, height: size, ..Default::default() };
    let mut renderer = animate::Renderer::new(opts);
    let mut writer = track::video::VideoWriter::create(out, size, size, seq.fps as f64).map_err(user)?;
    let pb = crate::terminal::quieted(indicatif::ProgressBar::new(seq.frames.len() as u64));
    pb.set_prefix("render truth");
    let mut pos = Vec::new();
    let mut exact = Vec::with_capacity(seq.frames.len());
    for f in &seq.frames {
        engine.deform(f, &mut pos);
        let pts: Option<Vec<[f32; 2]>> = landmarks
            .iter()
            .map(|b| {
                let p = b.position(&model.mesh, &pos);
                let q = camera.project(&nalgebra::Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64))?;
                Some([q.x as f32, q.y as f32])
            })
            .collect();
        exact.push(pts.context("a landmark is behind the camera")?);
        let fr = renderer.render(&model.mesh, &pos, cam);
        let img = image::RgbImage::from_raw(fr.width, fr.height, fr.rgb).context("rendered frame size")?;
        writer.write(&img).map_err(user)?;
        pb.inc(1);
    }
    pb.finish_and_clear();
    writer.finish().map_err(user)?;
    Ok(exact)
}

/// The scan's own 68 landmarks, on its surface, in the model frame the renderer uses.
fn scan_landmarks(data: &Path, model: &animate::FaceModel) -> anyhow::Result<Vec<animate::BoundPoint>> {
    let lms = animate::models::read_menpo_ljson68(&data.join("models3d/menpo3d-james/james.ljson"))?;
    let t = animate::models::frontalise(&lms);
    let lms: Vec<[f32; 3]> = lms.iter().map(|p| t.apply(*p)).collect();
    Ok(model.snap_landmarks68(&lms))
}

fn print_report(r: &SelftestReport) {
    println!(
        "selftest: {} frames of a known performance on {} ({}x{}, head up to {}°, seed {})",
        r.frames, r.model, r.size, r.size, r.head_degrees, r.seed
    );
    for p in &r.paths {
        println!(
            "\n{} — {} landmarks: {}/{} frames with a face",
            p.path, p.landmarks, p.tracked_frames, p.frames
        );
        println!(
            "  {:24} {:>6} {:>10} {:>10} {:>9} {:>6}",
            "group", "FAPs", "RMS err", "RMS true", "err/true", "corr"
        );
        for g in &p.groups {
            println!(
                "  {:24} {:>6} {:>10.1} {:>10.1} {:>9.2} {:>6.2}",
                format!("{} {}", g.group, g.name),
                g.faps.len(),
                g.rms_error,
                g.rms_truth,
                g.relative,
                g.correlation
            );
        }
        println!(
            "  mean over groups: err/true {:.2}, correlation {:.2}",
            p.overall_relative, p.overall_correlation
        );
        if let Some(g) = p.gaze_rms_deg {
            println!(
                "  eyeballs: RMS {g:.1}° against the gaze the video shows, {} frames with gaze",
                p.gaze_frames
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compare_is_zero_for_identical_and_one_for_neutral() {
        let mut truth = FapSequence::new("t", 25.0);
        for k in 0..10 {
            let mut f = FapFrame::default();
            f.set(3, 100.0 * k as f32);
            f.set(48, -50.0 * k as f32);
            truth.frames.push(f);
        }
        let (g, rel, corr) = compare(&truth, &truth);
        assert_eq!(g.len(), 2);
        assert!(rel < 1e-12 && (corr - 1.0).abs() < 1e-9);
        let mut zero = truth.clone();
        for f in &mut zero.frames {
            f.set(3, 0.0);
            f.set(48, 0.0);
        }
        let (_, rel, _) = compare(&truth, &zero);
        assert!((rel - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_calibrated_camera_projects_like_the_renderer() {
        let cam = animate::render::Camera {
            eye: [10.0, 20.0, 300.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 25.0,
        };
        let c = calibrated(&cam, 400);
        // The target is on the optical axis: the image centre.
        let p = c.project(&nalgebra::Vector3::zeros()).unwrap();
        assert!((p.x - 199.5).abs() < 1e-6 && (p.y - 199.5).abs() < 1e-6, "{p}");
        // A point above the target appears above the centre (smaller y).
        let q = c.project(&nalgebra::Vector3::new(0.0, 10.0, 0.0)).unwrap();
        assert!(q.y < p.y);
    }
}
