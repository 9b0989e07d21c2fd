//! `mpeg4face track VIDEO -o track.json`: 68 landmarks per frame by the Kalman-PCA tracker (paper
//! §III-D, `track::tracker`), with an optional overlay video, CSV and a jitter/speed report; and
//! `mpeg4face train-shape-pca DIR`, which learns the tracker's shape model from `.pts` annotations.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use track::asm::AsmModel;
use track::tracker::{
    iris_jitter, jitter, Jitter, LandmarkMethod, ShapePca, Track, Tracker, TrackerConfig, TrackerStats,
};
use track::video::{OpenOptions, RawSpec, VideoReader, VideoWriter};

use crate::exit::user;

/// Which landmark model measures each frame (`--landmarker`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TrackMethod {
    /// dlib's 68-point ERT (our exact reimplementation), the default: 68 points, the fastest;
    /// eyelids close only part way and the lips have 20 points.
    Ert,
    /// MediaPipe's face mesh with irises: 468 points in 3-D and 10 iris points per frame (the
    /// "mesh" key of track.json) and the 68 iBUG points taken from them; eyelids that close fully
    /// (blinks), dense lip contours, iris centres from a model. Slower per frame than ert.
    Mesh,
    /// The enhanced active shape model (paper §III-C), for comparing with the paper.
    Asm,
    /// The paper's coarse-to-fine organ locator refined by the ASM (§III-A–C), for comparing with
    /// the paper.
    C2f,
}

impl TrackMethod {
    /// The tracker's landmarker for this choice (the ASM and C2F run in the ERT tracker's loop).
    pub fn landmarker(self) -> track::tracker::Landmarker {
        match self {
            TrackMethod::Mesh => track::tracker::Landmarker::Mesh,
            TrackMethod::Ert | TrackMethod::Asm | TrackMethod::C2f => track::tracker::Landmarker::Ert,
        }
    }
}

/// The layout of `track --csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CsvFormat {
    /// One row per frame: index, time_s, then x, y of each of the 68 landmarks.
    Wide,
    /// OpenFace 2's per-frame CSV: gaze, head pose and the 68 landmarks in its column names.
    Openface,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PixFmt {
    Rgb24,
    Gray,
}

#[derive(Args)]
pub struct TrackArgs {
    /// Input video (any file ffmpeg reads, .y4m, or a folder of images); omit with --stdin.
    #[arg(required_unless_present = "stdin")]
    pub video: Option<PathBuf>,
    /// Read raw frames of this size (WxH) from stdin instead of a file, for live input, e.g.
    /// `ffmpeg -f v4l2 -i /dev/video0 -f rawvideo -pix_fmt rgb24 - | mpeg4face track --stdin 640x480 -o t.json`.
    #[arg(long, value_name = "WxH", conflicts_with = "video")]
    pub stdin: Option<String>,
    /// Pixel format of the --stdin frames.
    #[arg(long, value_enum, default_value = "rgb24", requires = "stdin")]
    pub pix_fmt: PixFmt,
    /// Frame rate of the --stdin frames (raw frames carry none).
    #[arg(long, default_value_t = 25.0, requires = "stdin")]
    pub fps: f64,
    /// The landmark model: `ert` (68 points, fastest) or `mesh` (MediaPipe's 478-point face mesh
    /// with eye contours and irises: full blinks, dense lips, depth; track.json gains "mesh");
    /// `asm` and `c2f` are the paper's own locators. `--method` is the same option.
    #[arg(long = "landmarker", alias = "method", value_enum, default_value = "ert")]
    pub landmarker: TrackMethod,
    /// Output track JSON.
    #[arg(short, long, required_unless_present = "jitter_report")]
    pub output: Option<PathBuf>,
    /// Also write an MP4 with the landmarks and box drawn on every frame.
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Also write a CSV beside the JSON (same name, .csv): `--csv` or `--csv wide` the landmarks as
    /// one row per frame (index,time_s,x0,y0,...); `--csv openface` the columns OpenFace 2's
    /// FeatureExtraction writes (frame, face_id, timestamp, confidence, success, gaze_*, pose_T*,
    /// pose_R*, x_0..x_67, y_0..y_67), for tools that read OpenFace output.
    #[arg(long, value_enum, value_name = "FORMAT", num_args = 0..=1, default_missing_value = "wide")]
    pub csv: Option<CsvFormat>,
    /// Detect and fit every frame independently (no Kalman filter, no tracking).
    #[arg(long)]
    pub no_kalman: bool,
    /// Output the causal (forward) Kalman filter's landmarks instead of the offline smoothed ones. On
    /// a file the default is the fixed-interval RTS smoother over the whole track: it uses the later
    /// frames too, so it has no lag and 0.55–0.87× the forward filter's jitter; --stdin input is always
    /// forward-filtered. The overlay then shows the smoothed landmarks (the file is decoded twice).
    #[arg(long)]
    pub no_smooth: bool,
    /// Which face to follow when (re)detecting: 0 = the largest, 1 = the second largest, ...
    #[arg(long, default_value_t = 0)]
    pub face: usize,
    /// Skip the iris locator (no irises in the output, no eyeball FAPs downstream): about 3× faster
    /// tracking (`mpeg4face bench track` prints both).
    #[arg(long)]
    pub no_irises: bool,
    /// Track the video both ways (Kalman and per-frame), print jitter, frames tracked and speed.
    #[arg(long)]
    pub jitter_report: bool,
    /// With --jitter-report: print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// With --jitter-report: another tool's track of the same video (track.json format, e.g. dlib's
    /// own per-frame pipeline from `bench/dlib_video_pipeline.py VIDEO --landmarks dlib.json`): its
    /// jitter is reported beside ours, with the ratios and our distance from its landmarks.
    #[arg(long, requires = "jitter_report")]
    pub peer_track: Option<PathBuf>,
}

#[derive(Args)]
pub struct TrainShapePcaArgs {
    /// Folder of iBUG 68-point `.pts` files (e.g. LFPW train).
    pub dir: PathBuf,
    /// Output model JSON.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of principal modes to keep.
    #[arg(long, default_value_t = 20)]
    pub modes: usize,
}

pub fn run_train(a: &TrainShapePcaArgs) -> anyhow::Result<()> {
    let m = ShapePca::train_from_dir(&a.dir, a.modes).map_err(user)?;
    track::io::write_atomic(&a.output, m.to_json().as_bytes()).map_err(user)?;
    crate::terminal::info!(
        "{}: {} shapes, {} modes explain {:.2}% of the aligned shape variance",
        a.output.display(),
        m.samples,
        m.n_modes(),
        100.0 * m.explained_variance
    );
    Ok(())
}

fn open(video: &Path) -> anyhow::Result<VideoReader> {
    VideoReader::open(video).map_err(user)
}

/// The input: a file or folder, or raw frames on stdin.
fn open_input(a: &TrackArgs) -> anyhow::Result<(VideoReader, String)> {
    if let Some(size) = &a.stdin {
        let fmt = match a.pix_fmt {
            PixFmt::Rgb24 => "rgb24",
            PixFmt::Gray => "gray",
        };
        let spec: RawSpec = format!("{size}:{fmt}").parse().map_err(|_: track::video::RawSpecError| {
            user(format!("--stdin {size:?}: expected the frame size as WxH, e.g. 640x480"))
        })?;
        if !(a.fps.is_finite() && a.fps > 0.0) {
            return Err(user(format!("--fps {}: expected a positive frame rate", a.fps)));
        }
        let opts = OpenOptions { fps: a.fps, ..OpenOptions::default() };
        return Ok((VideoReader::stdin(spec, &opts).map_err(user)?, "<stdin>".into()));
    }
    let video = a.video.as_ref().context("a video or --stdin is required")?;
    Ok((open(video)?, video.display().to_string()))
}

fn new_tracker_with(config: TrackerConfig, method: TrackMethod) -> anyhow::Result<Tracker> {
    let config = TrackerConfig { landmarker: method.landmarker(), ..config };
    let mut t = pipeline::new_tracker(config).map_err(crate::exit::pipeline)?;
    let asm = || AsmModel::default_model().map_err(|e| user(format!("loading the ASM model: {e}")));
    match method {
        TrackMethod::Ert | TrackMethod::Mesh => {}
        TrackMethod::Asm => t.set_method(LandmarkMethod::Asm(asm()?)),
        TrackMethod::C2f => t.set_method(LandmarkMethod::C2f(asm()?)),
    }
    Ok(t)
}

fn progress(reader: &VideoReader, what: &str) -> ProgressBar {
    let bar = match reader.info().frames {
        Some(n) => ProgressBar::new(n as u64),
        None => ProgressBar::new_spinner(),
    };
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames {per_sec} eta {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    crate::terminal::quieted(bar)
}

pub fn run(a: &TrackArgs) -> anyhow::Result<()> {
    if a.jitter_report {
        return report(a);
    }
    let output = a.output.as_ref().context("--output is required")?;
    crate::exit::check_output_folders(
        [Some(output), a.overlay.as_ref()].into_iter().flatten().map(|p| p.as_path()),
    )?;
    let (mut reader, name) = open_input(a)?;
    let smooth = !a.no_kalman && !a.no_smooth && a.stdin.is_none();
    let config = TrackerConfig {
        kalman: !a.no_kalman,
        face: a.face,
        irises: !a.no_irises,
        smooth,
        ..TrackerConfig::default()
    };
    let mut tracker = new_tracker_with(config, a.landmarker)?;
    let info = reader.info().clone();
    let mut writer = match &a.overlay {
        Some(p) => Some(VideoWriter::create(p, info.width, info.height, info.fps).map_err(user)?),
        None => None,
    };
    let bar = progress(&reader, &name);
    let track = tracker
        .track_video(&mut reader, |f, t| {
            bar.inc(1);
            // smoothed landmarks exist only once the whole track is in: the overlay is drawn after
            if let Some(w) = writer.as_mut().filter(|_| !smooth) {
                let mut img = f.image.clone();
                track::tracker::draw_overlay(&mut img, t);
                w.write(&img)?;
            }
            Ok::<(), track::video::VideoError>(())
        })
        .map_err(|e| user(format!("{name}: {e}")))?;
    bar.finish_and_clear();
    for w in reader.warnings() {
        eprintln!("warning: {name}: {w}");
    }
    if let (Some(w), true) = (writer.as_mut(), smooth) {
        let video = a.video.as_ref().context("smoothing needs a file")?;
        let mut again = open(video)?;
        for (f, t) in again.by_ref().zip(&track.frames) {
            let f = f.map_err(|e| user(format!("{name}: frame {}: {e}", t.index)))?;
            let mut img = f.image;
            track::tracker::draw_overlay(&mut img, t);
            w.write(&img).map_err(user)?;
        }
    }
    track::io::write_atomic(output, track.to_json().as_bytes()).map_err(user)?;
    if let Some(format) = a.csv {
        let csv_path = output.with_extension("csv");
        let text = match format {
            CsvFormat::Wide => track::io::format_sequence_csv(&track.csv_rows(), 68),
            CsvFormat::Openface => {
                let eyes = pipeline::openface::openface_eyeballs(&track);
                pipeline::openface::openface_csv(&track, &eyes).map_err(user)?
            }
        };
        track::io::write_atomic(&csv_path, text.as_bytes()).map_err(user)?;
    }
    if let Some(w) = writer {
        w.finish().map_err(user)?;
    }
    if let Some(e) = &tracker.stats.first_error {
        eprintln!(
            "warning: {name}: the landmark model failed on {} frames (counted as no face): {e}",
            tracker.stats.landmark_errors
        );
    }
    crate::terminal::info!(
        "{}: {} of {} frames tracked ({}), {} detections, {} losses",
        output.display(),
        track.tracked_frames(),
        track.frames.len(),
        track.method,
        tracker.stats.detections,
        tracker.stats.losses
    );
    Ok(())
}

/// One way of tracking in the report.
#[derive(Serialize)]
struct ModeReport {
    method: String,
    frames: usize,
    tracked: usize,
    jitter: Option<Jitter>,
    /// Jitter of the two iris centres (frames with both irises).
    iris_jitter: Option<Jitter>,
    detections: usize,
    losses: usize,
    detect_ms: f64,
    landmark_ms: f64,
    fps_end_to_end: f64,
}

#[derive(Serialize)]
struct Report {
    video: String,
    width: u32,
    height: u32,
    decode_fps: f64,
    /// The offline RTS-smoothed Kalman track (`track`'s default on a file).
    kalman: ModeReport,
    /// The causal forward Kalman filter's output of the same run (`--no-smooth`, live input).
    kalman_forward: ModeReport,
    per_frame: ModeReport,
    /// Smoothed Kalman jitter / per-frame jitter.
    jitter_ratio: Option<f64>,
    /// Forward Kalman jitter / per-frame jitter.
    forward_jitter_ratio: Option<f64>,
    /// Mean distance of the smoothed and of the forward Kalman landmarks from the per-frame ones, in %
    /// of the inter-ocular distance, over frames both have.
    distance_from_per_frame_pct: Option<f64>,
    forward_distance_from_per_frame_pct: Option<f64>,
    /// The same for the iris centres.
    iris_jitter_ratio: Option<f64>,
    /// With `--peer-track`: the peer track's jitter and frames, our three modes' jitter over its, and
    /// the mean distance of our smoothed and per-frame landmarks from its (% IOD).
    #[serde(skip_serializing_if = "Option::is_none")]
    peer: Option<PeerReport>,
}

#[derive(Serialize)]
struct PeerReport {
    track: String,
    method: String,
    frames: usize,
    tracked: usize,
    jitter: Option<Jitter>,
    kalman_over_peer: Option<f64>,
    forward_over_peer: Option<f64>,
    per_frame_over_peer: Option<f64>,
    kalman_distance_pct: Option<f64>,
    per_frame_distance_pct: Option<f64>,
}

/// `a`'s jitter over `b`'s, when both exist and `b`'s is positive.
fn ratio_of(a: Option<Jitter>, b: Option<Jitter>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b.mean_pct > 0.0 => Some(a.mean_pct / b.mean_pct),
        _ => None,
    }
}

fn mode_report(track: &Track, stats: &TrackerStats, secs: f64) -> ModeReport {
    let per = |d: std::time::Duration, n: usize| if n == 0 { 0.0 } else { d.as_secs_f64() * 1e3 / n as f64 };
    ModeReport {
        method: track.method.clone(),
        frames: track.frames.len(),
        tracked: track.tracked_frames(),
        jitter: jitter(&track.frames),
        iris_jitter: iris_jitter(&track.frames),
        detections: stats.detections,
        losses: stats.losses,
        detect_ms: per(stats.detect_time, stats.detections),
        landmark_ms: per(stats.landmark_time, stats.landmark_calls),
        fps_end_to_end: if secs > 0.0 { track.frames.len() as f64 / secs } else { 0.0 },
    }
}

fn report(a: &TrackArgs) -> anyhow::Result<()> {
    let video = a.video.as_ref().context("--jitter-report needs a video file")?;
    let mut reader = open(video)?;
    let info = reader.info().clone();
    let t = Instant::now();
    let mut n = 0usize;
    for f in reader.by_ref() {
        f.map_err(|e| user(format!("{}: frame {n}: {e}", video.display())))?;
        n += 1;
    }
    let decode_fps = n as f64 / t.elapsed().as_secs_f64().max(1e-9);
    // The peer track is checked before the two tracking runs, so a wrong file fails at once.
    let peer_track = match &a.peer_track {
        None => None,
        Some(p) => {
            let t = pipeline::read_track(p).map_err(crate::exit::pipeline)?;
            if t.frames.len() != n {
                return Err(user(format!(
                    "{}: {} frames, but {} has {n}: a peer track must cover the same frames",
                    p.display(),
                    t.frames.len(),
                    video.display()
                )));
            }
            Some((p, t))
        }
    };
    let mut modes = Vec::new();
    let mut tracks = Vec::new();
    for kalman in [true, false] {
        let config = TrackerConfig {
            kalman,
            face: a.face,
            irises: !a.no_irises,
            smooth: kalman,
            ..TrackerConfig::default()
        };
        let mut tracker = new_tracker_with(config, a.landmarker)?;
        let mut reader = open(video)?;
        let t = Instant::now();
        let mut forward = Vec::new();
        let track = tracker
            .track_video(&mut reader, |_, t| {
                forward.push(t.clone());
                Ok::<(), std::convert::Infallible>(())
            })
            .map_err(|e| user(format!("{}: {e}", video.display())))?;
        let secs = t.elapsed().as_secs_f64();
        modes.push(mode_report(&track, &tracker.stats, secs));
        if kalman {
            let fwd = Track { frames: forward, method: tracker.method().to_string(), ..track.clone() };
            modes.push(mode_report(&fwd, &tracker.stats, secs));
            tracks.push(fwd);
        }
        tracks.push(track);
    }
    let per_frame = modes.pop().context("three modes")?;
    let kalman_forward = modes.pop().context("three modes")?;
    let kalman = modes.pop().context("three modes")?;
    let ratio = |k: Option<Jitter>| ratio_of(k, per_frame.jitter);
    let jitter_ratio = ratio(kalman.jitter);
    let forward_jitter_ratio = ratio(kalman_forward.jitter);
    let distance_from_per_frame_pct = track::tracker::mean_distance_pct(&tracks[1].frames, &tracks[2].frames);
    let forward_distance_from_per_frame_pct =
        track::tracker::mean_distance_pct(&tracks[0].frames, &tracks[2].frames);
    let iris_jitter_ratio = ratio_of(kalman.iris_jitter, per_frame.iris_jitter);
    let peer = match peer_track {
        None => None,
        Some((p, t)) => {
            let pj = jitter(&t.frames);
            let over = |k: Option<Jitter>| ratio_of(k, pj);
            Some(PeerReport {
                track: p.display().to_string(),
                method: t.method.clone(),
                frames: t.frames.len(),
                tracked: t.tracked_frames(),
                jitter: pj,
                kalman_over_peer: over(kalman.jitter),
                forward_over_peer: over(kalman_forward.jitter),
                per_frame_over_peer: over(per_frame.jitter),
                kalman_distance_pct: track::tracker::mean_distance_pct(&tracks[1].frames, &t.frames),
                per_frame_distance_pct: track::tracker::mean_distance_pct(&tracks[2].frames, &t.frames),
            })
        }
    };
    let r = Report {
        peer,
        video: video.display().to_string(),
        width: info.width,
        height: info.height,
        decode_fps,
        kalman,
        kalman_forward,
        per_frame,
        jitter_ratio,
        forward_jitter_ratio,
        distance_from_per_frame_pct,
        forward_distance_from_per_frame_pct,
        iris_jitter_ratio,
    };
    if a.json {
        println!("{}", serde_json::to_string(&r).context("serialising the report")?);
        return Ok(());
    }
    println!("{} ({}x{}), decode {:.0} fps", r.video, r.width, r.height, r.decode_fps);
    for m in [&r.kalman, &r.kalman_forward, &r.per_frame] {
        let j = m
            .jitter
            .map_or("n/a".to_string(), |j| format!("{:.3}% IOD over {} triples", j.mean_pct, j.triples));
        let ij = m.iris_jitter.map_or("n/a".to_string(), |j| format!("{:.3}%", j.mean_pct));
        println!(
            "  {:15} tracked {}/{}  jitter {}  iris jitter {}  detections {} ({:.2} ms)  losses {}  landmarks {:.3} ms  end-to-end {:.1} fps",
            m.method, m.tracked, m.frames, j, ij, m.detections, m.detect_ms, m.losses, m.landmark_ms, m.fps_end_to_end
        );
    }
    if let Some(x) = r.jitter_ratio {
        println!("  jitter kalman (smoothed) / per-frame = {x:.3}");
    }
    if let Some(x) = r.forward_jitter_ratio {
        println!("  jitter kalman (forward) / per-frame = {x:.3}");
    }
    if let (Some(s), Some(f)) = (r.distance_from_per_frame_pct, r.forward_distance_from_per_frame_pct) {
        println!("  distance from per-frame: smoothed {s:.2}% IOD, forward {f:.2}% IOD");
    }
    if let Some(x) = r.iris_jitter_ratio {
        println!("  iris jitter kalman / per-frame = {x:.3}");
    }
    if let Some(p) = &r.peer {
        let f = |x: Option<f64>| x.map_or("n/a".to_string(), |x| format!("{x:.3}"));
        println!(
            "  peer {} ({}): tracked {}/{}  jitter {}",
            p.track,
            p.method,
            p.tracked,
            p.frames,
            p.jitter.map_or("n/a".to_string(), |j| format!("{:.3}% IOD", j.mean_pct))
        );
        println!(
            "  jitter / peer's: kalman (smoothed) {}, forward {}, our per-frame {}; distance from the peer's landmarks: smoothed {}% IOD, our per-frame {}% IOD",
            f(p.kalman_over_peer),
            f(p.forward_over_peer),
            f(p.per_frame_over_peer),
            f(p.kalman_distance_pct),
            f(p.per_frame_distance_pct)
        );
    }
    Ok(())
}
