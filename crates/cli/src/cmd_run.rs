//! `mpeg4face run VIDEO -o OUTDIR`: the integrated system of paper §VII — video in, animated MPEG-4
//! face out — and `mpeg4face demo`, the same on the bundled sample clip.
//!
//! Stages, each with its own progress bar and its own time in `summary.json`:
//! 1. **track** (§III): detection, dlib's ERT and the Kalman-PCA tracker on every frame, then the
//!    offline RTS smoother over the whole track (`--no-smooth`: the causal filter's output) →
//!    `track.json`;
//! 2. **faps**: with `--camera`, 3-D recovery with a known camera (§III-E: PnP head pose, the subject's
//!    neutral shape, feature-point displacements over FAPUs); without one, the learned 2-D → FAP mapper
//!    (§IV) → `anim.fap`, `faps.png`;
//! 3. **export**: the FAPs on the chosen face model as glTF morph targets → `anim.glb`, and ARKit-52
//!    blendshape weights → `arkit.csv`;
//! 4. **render**: the source with its (smoothed) landmarks → `overlay.mp4`, and beside the animated
//!    face, frame by frame → `side_by_side.mp4`.
//!
//! Frames without a face are marked in `track.json` (`"landmarks": null`), carry no FAP values in
//! `anim.fap` (an MPEG-4 decoder holds the previous values), get a red border in `side_by_side.mp4` and
//! are listed in `summary.json`; nothing is invented for them. Every file is written to a temporary
//! name and renamed, so a failure part-way leaves the finished files and no half-written ones.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use fba::FapSequence;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use track::tracker::{draw_overlay, Track, TrackFrame, Tracker, TrackerConfig};
use track::video::{OpenOptions, RawSpec, VideoReader, VideoWriter};

use crate::cmd_animate::{data_dir, load_model};
use crate::exit::user;

/// Run the whole chain on one video.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Input video: any file ffmpeg reads (mp4, avi, mov, mkv, ...), .y4m, or a folder of images.
    #[arg(required_unless_present = "live")]
    pub video: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long, required_unless_present = "live")]
    pub output: Option<PathBuf>,
    /// A calibrated camera (JSON, see `mpeg4face extract --help`): FAPs by 3-D recovery (§III-E).
    /// Without it the learned mapper (§IV) is used.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// The learned mapper to use without a camera (default: the one built into mpeg4face).
    #[arg(long, conflicts_with = "camera")]
    pub mapper: Option<PathBuf>,
    /// Face model for anim.glb and side_by_side.mp4: canonical, candide, james, arkit, or a file.
    #[arg(long, default_value = "canonical")]
    pub model: String,
    /// The neutral frame (0-based); default: chosen automatically and reported.
    #[arg(long)]
    pub neutral: Option<usize>,
    /// Which face to follow: 0 = the largest, 1 = the second largest, ...
    #[arg(long, default_value_t = 0)]
    pub face: usize,
    /// Skip the iris locator: no eyeball FAPs (23–26), about 3× faster tracking.
    #[arg(long)]
    pub no_irises: bool,
    /// Use the causal (forward) Kalman filter's landmarks. By default a file's track is smoothed
    /// over the whole clip by the fixed-interval RTS smoother (`mpeg4face track --help`): steadier,
    /// no lag. Live input (`--live`, `--stdin`) is always causal.
    #[arg(long)]
    pub no_smooth: bool,
    /// Height in pixels of the rendered face (and of side_by_side.mp4).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Skip the two videos (overlay.mp4, side_by_side.mp4): tracking and FAPs only.
    #[arg(long)]
    pub no_video: bool,
    /// Live mode: read frames as they come and print one JSON line of FAPs per frame on stdout
    /// (with its latency); with -o, also write track.json and anim.fap at the end of the stream.
    #[arg(long)]
    pub live: bool,
    /// Raw frames on stdin instead of a file: WxH (rgb24), WxH:rgb24 or WxH:gray, e.g.
    /// `ffmpeg -i clip.mp4 -f rawvideo -pix_fmt rgb24 - | mpeg4face run --live --stdin 640x480`.
    /// Needs --live: a pipe cannot be read twice, as the overlay and side-by-side videos need.
    #[arg(long, value_name = "WxH", requires = "live")]
    pub stdin: Option<String>,
    /// Frame rate of raw stdin frames.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// The shared data folder (models3d/...).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Print summary.json on stdout when done.
    #[arg(long)]
    pub json: bool,
}

/// How FAPs are made from the 2-D track.
pub enum FapPath {
    /// §III-E: a calibrated camera and the 3-D landmark model of the default face.
    Camera { camera: recon::camera::Camera, model: Box<recon::model::FaceModel3d>, source: String },
    /// §IV: the learned mapper.
    Mapper { mapper: Box<learn::TrackMapper>, source: String },
}

impl FapPath {
    pub fn from_args(camera: Option<&Path>, mapper: Option<&Path>) -> anyhow::Result<FapPath> {
        if let Some(c) = camera {
            let camera = recon::camera::Camera::load(c).map_err(user)?;
            let model = Box::new(recon::model::FaceModel3d::default_face());
            return Ok(FapPath::Camera { camera, model, source: c.display().to_string() });
        }
        let (m, source) = crate::cmd_map::load_mapper(mapper)?;
        Ok(FapPath::Mapper { mapper: Box::new(m), source })
    }

    /// For frame-by-frame use: the mapper's temporal smoothing would blend each frame with the
    /// neutral frame it is paired with, so it is switched off (live output is per frame, unsmoothed).
    pub fn per_frame(mut self) -> FapPath {
        if let FapPath::Mapper { mapper, .. } = &mut self {
            mapper.post.smooth_sigma_frames = 0.0;
        }
        self
    }

    pub fn describe(&self) -> String {
        match self {
            FapPath::Camera { source, .. } => {
                format!("camera {source}: 3-D recovery, PnP head pose + neutral 3-D shape (paper §III-E)")
            }
            FapPath::Mapper { source, .. } => format!("learned mapper ({source}, paper §IV)"),
        }
    }

    /// FAPs for every frame of `track`, the neutral frame used, and the decoder's name.
    pub fn faps(
        &self,
        track: &Track,
        neutral: Option<usize>,
    ) -> anyhow::Result<(FapSequence, usize, String)> {
        match self {
            FapPath::Camera { camera, model, .. } => {
                let t2 = recon::pipeline::Track2d::from_track(track);
                let mut ex =
                    recon::pipeline::extract_single_view(camera, &t2, neutral, model).map_err(user)?;
                for (i, why) in ex.skipped.iter().take(5) {
                    eprintln!("warning: frame {i}: no FAPs: {why}");
                }
                let gaze = ex.stabilise_gaze(&recon::GazeOptions::default());
                if !gaze.rejected.is_empty() {
                    eprintln!("note: {}", gaze.describe());
                }
                Ok((ex.faps, ex.neutral_frame, "pnp+neutral-shape".to_string()))
            }
            FapPath::Mapper { mapper, .. } => {
                let mut m = mapper.map_track(track, neutral).map_err(user)?;
                add_eyeballs(track, &mut m.faps, m.neutral_frame);
                Ok((m.faps, m.neutral_frame, m.decoder))
            }
        }
    }
}

/// The camera-free path's eyeball FAPs (23–26): the learned mapper models expression, not gaze, so
/// the eyeballs come from the tracked irises by geometry with a nominal camera
/// (`recon::pipeline::eyeballs_nominal_camera`), re-centred and gated (`recon::gaze`). Frames
/// without trustworthy irises keep no eyeball FAPs; what was removed is printed as a note.
pub fn add_eyeballs(track: &Track, faps: &mut FapSequence, neutral_frame: usize) {
    let t2 = recon::pipeline::Track2d::from_track(track);
    if !t2.frames.iter().flatten().any(|f| f.irises.is_some()) {
        return;
    }
    let model = recon::FaceModel3d::default_face();
    match recon::pipeline::eyeballs_nominal_camera(&t2, track.width, track.height, neutral_frame, &model) {
        Ok(mut eyes) => {
            let gaze = eyes.stabilise_gaze(&recon::GazeOptions::default());
            for (out, e) in faps.frames.iter_mut().zip(&eyes.faps.frames) {
                for (n, v) in e.present() {
                    out.set(n, v);
                }
            }
            if !gaze.rejected.is_empty() {
                eprintln!("note: {}", gaze.describe());
            }
        }
        Err(e) => eprintln!("warning: no eyeball FAPs: {e}"),
    }
}

/// Time and rate of one stage.
#[derive(Serialize, Clone, Copy, Debug, Default)]
pub struct StageTime {
    pub seconds: f64,
    pub frames: usize,
    pub fps: f64,
}

impl StageTime {
    pub fn new(seconds: f64, frames: usize) -> StageTime {
        StageTime { seconds, frames, fps: if seconds > 0.0 { frames as f64 / seconds } else { 0.0 } }
    }
}

#[derive(Serialize, Debug)]
struct Summary {
    video: String,
    width: u32,
    height: u32,
    fps: f64,
    frames: usize,
    tracked_frames: usize,
    /// Runs of frames without a face, `[first, last]` inclusive.
    untracked: Vec<[usize; 2]>,
    tracker: String,
    fap_path: String,
    decoder: String,
    neutral_frame: usize,
    model: String,
    stages: std::collections::BTreeMap<&'static str, StageTime>,
    outputs: Vec<String>,
    warnings: Vec<String>,
}

fn bar(len: Option<usize>, stage: &str) -> ProgressBar {
    let b = match len {
        Some(n) => ProgressBar::new(n as u64),
        None => ProgressBar::new_spinner(),
    };
    let template = if len.is_some() {
        "{prefix:>12} [{bar:40}] {pos}/{len} {per_sec} eta {eta}"
    } else {
        "{prefix:>12} {spinner} {pos} {per_sec}"
    };
    if let Ok(style) = ProgressStyle::with_template(template) {
        b.set_style(style.progress_chars("=> "));
    }
    b.set_prefix(stage.to_string());
    b
}

fn untracked_runs(frames: &[TrackFrame]) -> Vec<[usize; 2]> {
    let mut runs: Vec<[usize; 2]> = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        if f.landmarks.is_some() {
            continue;
        }
        match runs.last_mut() {
            Some(r) if r[1] + 1 == i => r[1] = i,
            _ => runs.push([i, i]),
        }
    }
    runs
}

pub fn open_video(args: &RunArgs) -> anyhow::Result<(VideoReader, String)> {
    let opts = OpenOptions { fps: args.fps, ..OpenOptions::default() };
    if let Some(spec) = &args.stdin {
        let spec: RawSpec = spec.parse().map_err(|e| user(format!("--stdin: {e}")))?;
        return Ok((VideoReader::stdin(spec, &opts).map_err(user)?, "stdin".to_string()));
    }
    let v = args.video.as_ref().context("a video or --stdin WxH is required")?;
    Ok((VideoReader::open_with(v, &opts).map_err(user)?, v.display().to_string()))
}

/// The Kalman-PCA tracker with the default models, following face number `face`; causal (each
/// frame's output final when it is made).
pub fn new_tracker(face: usize, irises: bool) -> anyhow::Result<Tracker> {
    crate::cmd_track::new_tracker(true, face, irises)
}

/// The tracker for a whole file: as [`new_tracker`], recording the track for the offline smoother
/// unless `smooth` is false.
fn new_file_tracker(face: usize, irises: bool, smooth: bool) -> anyhow::Result<Tracker> {
    crate::cmd_track::new_tracker_config(TrackerConfig { face, irises, smooth, ..TrackerConfig::default() })
}

/// Track every frame, then smooth the track if the tracker was configured to; a decoding error ends
/// the track at the last good frame with a warning.
fn track_all(
    reader: &mut VideoReader,
    name: &str,
    tracker: &mut Tracker,
    warnings: &mut Vec<String>,
) -> anyhow::Result<Track> {
    let info = reader.info().clone();
    let pb = bar(info.frames, "1/4 track");
    let mut frames = Vec::new();
    for f in reader.by_ref() {
        let f = match f {
            Ok(f) => f,
            Err(e) => {
                warnings.push(format!("{name}: frame {}: {e}; stopped at the last good frame", frames.len()));
                break;
            }
        };
        frames.push(tracker.process(&f.image, f.index, f.time_s));
        pb.inc(1);
    }
    pb.finish_and_clear();
    let mut method = tracker.method().to_string();
    if tracker.config.smooth {
        frames = tracker.smooth(&frames);
        method.push_str("+rts");
    }
    warnings.extend(reader.warnings().iter().map(|w| format!("{name}: {w}")));
    if frames.is_empty() {
        return Err(user(format!("{name}: no frame could be decoded")));
    }
    Ok(Track {
        fps: info.fps,
        width: info.width,
        height: info.height,
        method,
        model: tracker.model().to_string(),
        frames,
    })
}

fn scale_to_height(img: &image::RgbImage, height: u32) -> image::RgbImage {
    let (w, h) = img.dimensions();
    let width = ((w as f64 * height as f64 / h.max(1) as f64).round() as u32).max(2) & !1;
    image::imageops::resize(img, width, height, image::imageops::FilterType::Triangle)
}

fn red_border(img: &mut image::RgbImage) {
    let (w, h) = img.dimensions();
    let t = (w.min(h) / 40).max(2);
    for (x, y, p) in img.enumerate_pixels_mut() {
        if x < t || y < t || x + t >= w || y + t >= h {
            *p = image::Rgb([220, 30, 30]);
        }
    }
}

/// Decode the video again and write the overlay (the source with its landmarks: the final, smoothed
/// ones exist only once the whole track is in) and source-with-landmarks | animated face, frame by
/// frame.
#[allow(clippy::too_many_arguments)]
fn side_by_side(
    args: &RunArgs,
    track: &Track,
    faps: &FapSequence,
    model: &animate::FaceModel,
    engine: &animate::FapEngine,
    overlay_path: &Path,
    out: &Path,
) -> anyhow::Result<StageTime> {
    let t0 = Instant::now();
    let (mut reader, name) = open_video(args)?;
    let info = reader.info().clone();
    let mut overlay = VideoWriter::create(overlay_path, info.width, info.height, track.fps).map_err(user)?;
    let size = args.size;
    let opts = animate::RenderOptions { width: size, height: size, ..Default::default() };
    let mut renderer = animate::Renderer::new(opts);
    let camera = animate::player::face_camera(model, 1.0);
    let held = animate::player::held_frames(faps);
    let pb = bar(Some(track.frames.len()), "4/4 render");
    let mut writer: Option<VideoWriter> = None;
    let mut pos = Vec::new();
    let mut n = 0;
    for (k, tf) in track.frames.iter().enumerate() {
        let Some(Ok(f)) = reader.next() else { break };
        let mut src = f.image;
        draw_overlay(&mut src, tf);
        overlay.write(&src).map_err(|e| user(format!("{}: frame {k}: {e}", overlay_path.display())))?;
        let mut src = scale_to_height(&src, size);
        if tf.landmarks.is_none() {
            red_border(&mut src);
        }
        let fap = held.get(k).cloned().unwrap_or_default();
        engine.deform(&fap, &mut pos);
        let face = renderer.render(&model.mesh, &pos, &camera);
        let face = image::RgbImage::from_raw(face.width, face.height, face.rgb)
            .context("rendered frame has the wrong size")?;
        let (sw, fw) = (src.width(), face.width());
        let mut canvas = image::RgbImage::new(sw + fw, size);
        image::imageops::replace(&mut canvas, &src, 0, 0);
        image::imageops::replace(&mut canvas, &face, sw as i64, 0);
        if writer.is_none() {
            writer =
                Some(VideoWriter::create(out, canvas.width(), canvas.height(), track.fps).map_err(user)?);
        }
        if let Some(w) = writer.as_mut() {
            w.write(&canvas).map_err(|e| user(format!("{}: frame {k}: {e}", out.display())))?;
        }
        n += 1;
        pb.inc(1);
    }
    pb.finish_and_clear();
    let _ = name;
    overlay.finish().map_err(user)?;
    if let Some(w) = writer {
        w.finish().map_err(user)?;
    }
    Ok(StageTime::new(t0.elapsed().as_secs_f64(), n))
}

fn check_size(size: u32) -> anyhow::Result<()> {
    if !(64..=2048).contains(&size) || !size.is_multiple_of(2) {
        return Err(user(format!("--size {size} must be an even number in 64..=2048")));
    }
    Ok(())
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    if args.live {
        return run_live(args);
    }
    check_size(args.size)?;
    let out = args.output.as_ref().context("-o OUTDIR is required")?;
    std::fs::create_dir_all(out)
        .map_err(|e| user(format!("{}: cannot create the folder: {e}", out.display())))?;
    // Everything that can fail on a bad argument fails before the long work starts.
    let path = FapPath::from_args(args.camera.as_deref(), args.mapper.as_deref())?;
    let data = data_dir(&args.data);
    let (model, engine) = load_model(&args.model, &data)?;
    let mut tracker = new_file_tracker(args.face, !args.no_irises, !args.no_smooth)?;
    let (mut reader, name) = open_video(args)?;
    let info = reader.info().clone();
    let mut warnings = Vec::new();
    let mut outputs = Vec::new();
    let mut stages = std::collections::BTreeMap::new();

    // 1. track
    let t = Instant::now();
    let track = track_all(&mut reader, &name, &mut tracker, &mut warnings)?;
    stages.insert("track", StageTime::new(t.elapsed().as_secs_f64(), track.frames.len()));
    let track_path = out.join("track.json");
    let json = serde_json::to_string(&track).context("serialising the track")?;
    fba::write_atomic(&track_path, json.as_bytes()).map_err(user)?;
    outputs.push(track_path.display().to_string());
    if track.tracked_frames() == 0 {
        let summary_path = out.join("summary.json");
        let s = serde_json::json!({"video": name, "frames": track.frames.len(), "tracked_frames": 0,
            "outputs": outputs, "warnings": warnings});
        fba::write_atomic(&summary_path, serde_json::to_string_pretty(&s)?.as_bytes()).map_err(user)?;
        return Err(user(format!(
            "{name}: no face in any of its {} frames; wrote {} and {} (every frame marked as without a face)",
            track.frames.len(),
            track_path.display(),
            summary_path.display()
        )));
    }

    // 2. faps
    let pb = bar(None, "2/4 faps");
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    let t = Instant::now();
    let (mut faps, neutral, decoder) = path.faps(&track, args.neutral)?;
    pb.finish_and_clear();
    stages.insert("faps", StageTime::new(t.elapsed().as_secs_f64(), track.frames.len()));
    faps.name = format!("mpeg4face run {name}");
    faps.fps = track.fps as f32;
    let fap_path = out.join("anim.fap");
    fba::fapfile::write(&fap_path, &faps, fba::fapfile::Dialect::Mpeg4).map_err(user)?;
    outputs.push(fap_path.display().to_string());
    let png = out.join("faps.png");
    let animated = faps.animated();
    if !animated.is_empty() {
        crate::plot::fap_curves(&faps, &format!("FAPs of {name}"), &animated, &png, (1400, 1000))?;
        outputs.push(png.display().to_string());
    }

    // 3. export
    let pb = bar(None, "3/4 export");
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    let t = Instant::now();
    let glb = out.join("anim.glb");
    animate::gltf::export_glb(&model, &engine, &faps, &glb)?;
    outputs.push(glb.display().to_string());
    match arkit_csv(&data, &model, &engine, &faps, &out.join("arkit.csv")) {
        Ok(p) => outputs.push(p.display().to_string()),
        Err(e) => warnings.push(format!("arkit.csv not written: {e:#}")),
    }
    pb.finish_and_clear();
    stages.insert("export", StageTime::new(t.elapsed().as_secs_f64(), faps.frames.len()));

    // 4. render
    if !args.no_video {
        let sbs = out.join("side_by_side.mp4");
        let overlay_path = out.join("overlay.mp4");
        let st = side_by_side(args, &track, &faps, &model, &engine, &overlay_path, &sbs)?;
        stages.insert("render", st);
        outputs.push(overlay_path.display().to_string());
        outputs.push(sbs.display().to_string());
    }

    let summary = Summary {
        video: name.clone(),
        width: info.width,
        height: info.height,
        fps: track.fps,
        frames: track.frames.len(),
        tracked_frames: track.tracked_frames(),
        untracked: untracked_runs(&track.frames),
        tracker: format!("{} ({})", track.method, track.model),
        fap_path: path.describe(),
        decoder,
        neutral_frame: neutral,
        model: model.mesh.name.clone(),
        stages,
        outputs: outputs.clone(),
        warnings: warnings.clone(),
    };
    let summary_path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary)?;
    fba::write_atomic(&summary_path, text.as_bytes()).map_err(user)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if args.json {
        println!("{text}");
    } else {
        eprintln!(
            "{name}: {} of {} frames tracked; FAPs by {}; neutral frame {neutral}",
            summary.tracked_frames,
            summary.frames,
            path.describe()
        );
        for (stage, s) in &summary.stages {
            eprintln!("  {stage:7} {:7.2} s  {:8.1} fps", s.seconds, s.fps);
        }
        eprintln!("wrote {} files to {} (see summary.json)", outputs.len() + 1, out.display());
    }
    Ok(())
}

fn arkit_csv(
    data: &Path,
    model: &animate::FaceModel,
    engine: &animate::FapEngine,
    faps: &FapSequence,
    out: &Path,
) -> anyhow::Result<PathBuf> {
    let rig = animate::arkit::ArkitRig::load(data).map_err(user)?;
    let csv = if model.mesh.name == "arkit-neutral" {
        animate::arkit::live_link_csv(&rig, model, engine, faps)?
    } else {
        let (am, ae) = load_model("arkit", data)?;
        animate::arkit::live_link_csv(&rig, &am, &ae, faps)?
    };
    fba::write_atomic(out, csv.as_bytes()).map_err(user)?;
    Ok(out.to_path_buf())
}

/// One line of live output.
#[derive(Serialize)]
struct LiveLine {
    frame: usize,
    time: f64,
    face: bool,
    /// FAP number → value (FAP units), only the FAPs computed for this frame.
    faps: std::collections::BTreeMap<u8, f32>,
    latency_ms: f64,
}

/// Live mode: FAPs frame by frame as frames arrive. The neutral face is the first tracked frame (or
/// `--neutral N`); each frame is mapped against it alone, so a frame's FAPs never wait for later ones.
fn run_live(args: &RunArgs) -> anyhow::Result<()> {
    use std::io::Write;
    let path = FapPath::from_args(args.camera.as_deref(), args.mapper.as_deref())?.per_frame();
    let mut tracker = new_tracker(args.face, !args.no_irises)?;
    let (mut reader, name) = open_video(args)?;
    let info = reader.info().clone();
    // The neutral frame and the current one, as a two-frame track that is reused every frame.
    let mut pair: Option<Track> = None;
    let mut all = Vec::new();
    let mut faps = FapSequence::new(format!("mpeg4face run --live {name}"), info.fps as f32);
    let stdout = std::io::stdout();
    let mut lat = Vec::new();
    for f in reader.by_ref() {
        let f = match f {
            Ok(f) => f,
            Err(e) => {
                eprintln!("warning: {name}: frame {}: {e}; stopped at the last good frame", all.len());
                break;
            }
        };
        let t0 = Instant::now();
        let tf = tracker.process(&f.image, f.index, f.time_s);
        let want_neutral = args.neutral.is_none_or(|n| f.index >= n);
        if pair.is_none() && tf.landmarks.is_some() && want_neutral {
            pair = Some(Track {
                fps: info.fps,
                width: info.width,
                height: info.height,
                method: tracker.method().to_string(),
                model: String::new(),
                frames: vec![tf.clone(), tf.clone()],
            });
        }
        let frame = match (pair.as_mut(), &tf.landmarks) {
            (Some(p), Some(_)) => {
                p.frames[1].clone_from(&tf);
                path.faps(p, Some(0))?.0.frames.pop().unwrap_or_default()
            }
            _ => fba::FapFrame::default(),
        };
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        lat.push(ms);
        let line = LiveLine {
            frame: f.index,
            time: f.time_s,
            face: tf.landmarks.is_some(),
            faps: frame.present().map(|(n, v)| (n, v.round())).collect(),
            latency_ms: (ms * 1000.0).round() / 1000.0,
        };
        let mut lock = stdout.lock();
        serde_json::to_writer(&mut lock, &line)?;
        writeln!(lock)?;
        lock.flush()?;
        faps.frames.push(frame);
        all.push(tf);
    }
    for w in reader.warnings() {
        eprintln!("warning: {name}: {w}");
    }
    if let Some(out) = &args.output {
        std::fs::create_dir_all(out).map_err(|e| user(format!("{}: {e}", out.display())))?;
        let track = Track {
            fps: info.fps,
            width: info.width,
            height: info.height,
            method: tracker.method().to_string(),
            model: tracker.model().to_string(),
            frames: all.clone(),
        };
        fba::write_atomic(&out.join("track.json"), serde_json::to_string(&track)?.as_bytes())
            .map_err(user)?;
        fba::fapfile::write(&out.join("anim.fap"), &faps, fba::fapfile::Dialect::Mpeg4).map_err(user)?;
    }
    if !lat.is_empty() {
        let mut s = lat.clone();
        s.sort_by(f64::total_cmp);
        eprintln!(
            "{name}: {} frames, {} with a face; latency per frame median {:.2} ms, p95 {:.2} ms, max {:.2} ms",
            lat.len(),
            all.iter().filter(|f| f.landmarks.is_some()).count(),
            s[s.len() / 2],
            s[(s.len() * 95 / 100).min(s.len() - 1)],
            s[s.len() - 1]
        );
    }
    Ok(())
}

/// Run the whole system on the sample clip (`video/carphone.mp4` of the shared data folder).
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "out/demo")]
    pub output: PathBuf,
    /// Face model (see `run --help`).
    #[arg(long, default_value = "canonical")]
    pub model: String,
    /// The shared data folder (models3d/...).
    #[arg(long)]
    pub data: Option<PathBuf>,
}

pub fn run_demo(a: &DemoArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.output).map_err(|e| user(format!("{}: {e}", a.output.display())))?;
    // The clip stays in the shared data folder beside the models: its footage is not ours to copy.
    let clip = data_dir(&a.data).join("video/carphone.mp4");
    if !clip.is_file() {
        return Err(user(format!(
            "{}: the sample clip is missing (give the shared data folder with --data or $MPEG4FACE_DATA)",
            clip.display()
        )));
    }
    eprintln!("demo: the sample clip {} (\"carphone\", 176x144, 120 frames, 30 fps)", clip.display());
    let args = RunArgs {
        video: Some(clip),
        output: Some(a.output.clone()),
        camera: None,
        mapper: None,
        model: a.model.clone(),
        neutral: None,
        face: 0,
        no_irises: false,
        no_smooth: false,
        size: 512,
        no_video: false,
        live: false,
        stdin: None,
        fps: 25.0,
        data: a.data.clone(),
        json: false,
    };
    run(&args)?;
    eprintln!("demo: open {}/side_by_side.mp4 to see it", a.output.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(i: usize, face: bool) -> TrackFrame {
        TrackFrame {
            index: i,
            time: i as f64 / 25.0,
            landmarks: face.then(|| vec![[0.0, 0.0]; 68]),
            irises: None,
            iris_radii: None,
            face_box: None,
            confidence: 0.0,
        }
    }

    #[test]
    fn untracked_runs_are_inclusive_ranges() {
        let fs: Vec<TrackFrame> =
            [true, false, false, true, false].iter().enumerate().map(|(i, &f)| frame(i, f)).collect();
        assert_eq!(untracked_runs(&fs), vec![[1, 2], [4, 4]]);
        assert!(untracked_runs(&[frame(0, true)]).is_empty());
    }
}
