//! `mpeg4face extract` and `mpeg4face sfm`: FAPs from a 2-D landmark track with a calibrated camera
//! (paper §III-E), and the two-view reconstruction of the neutral face.
//!
//! - `extract TRACK --camera cam.json -o out.fap`: one view; head pose by PnP, depth of the moving
//!   points from the subject's neutral shape.
//! - `extract --stereo LEFT RIGHT --cameras rig.json -o out.fap`: two synchronised views, per-frame
//!   triangulation.
//! - `sfm TRACK --camera cam.json --frames A B -o face.json`: the face's 3-D landmarks from two frames
//!   with different head poses, scaled by six known points of the 3-D landmark model.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use recon::pipeline::{extract_single_view, extract_stereo, sfm_neutral, Track2d};
use recon::two_view::TwoViewOptions;
use recon::{Camera, FaceModel3d, StereoRig};
use serde::Serialize;

use crate::exit::user;

#[derive(Args)]
pub struct ExtractArgs {
    /// 2-D landmark track of one view (JSON, or the CSV that `track` writes).
    pub track: Option<PathBuf>,
    /// JSON camera file of that view (intrinsics, optional k1/k2 and extrinsics).
    #[arg(long, conflicts_with = "stereo")]
    pub camera: Option<PathBuf>,
    /// Two synchronised tracks, left view then right view.
    #[arg(long, num_args = 2, value_names = ["LEFT", "RIGHT"], requires = "cameras")]
    pub stereo: Option<Vec<PathBuf>>,
    /// JSON stereo-rig file: { "left": CAMERA, "right": CAMERA }.
    #[arg(long)]
    pub cameras: Option<PathBuf>,
    /// Output FAP stream (.fap, .json or .csv by extension).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The neutral frame (0-based); by default the most typical closed-mouth, eyes-open frame.
    #[arg(long)]
    pub neutral: Option<usize>,
    /// 3-D landmark model (menpo .ljson, 68 points); default: the built-in neutral face.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct SfmArgs {
    /// 2-D landmark track (JSON or CSV).
    pub track: PathBuf,
    /// JSON camera file.
    #[arg(long)]
    pub camera: PathBuf,
    /// The two frames to reconstruct from (0-based), with different head poses.
    #[arg(long, num_args = 2, value_names = ["A", "B"])]
    pub frames: Vec<usize>,
    /// 3-D landmark model whose eye corners, nose tip, mouth corners and chin fix the scale.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// RANSAC inlier threshold in pixels.
    #[arg(long, default_value_t = 2.0)]
    pub threshold_px: f64,
    /// Output JSON with the 3-D landmarks.
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

fn load_model(path: &Option<PathBuf>) -> anyhow::Result<FaceModel3d> {
    match path {
        Some(p) => FaceModel3d::from_ljson(p).map_err(user),
        None => Ok(FaceModel3d::default_face()),
    }
}

#[derive(Serialize)]
struct ExtractSummary {
    output: String,
    frames: usize,
    neutral_frame: usize,
    skipped: Vec<(usize, String)>,
    fapu: fba::Fapu,
    /// What the eyeball FAPs' re-centring and gating did (`recon::gaze`).
    gaze: String,
}

pub fn run(args: &ExtractArgs) -> anyhow::Result<()> {
    let model = load_model(&args.model)?;
    let mut out = match (&args.stereo, &args.track, &args.camera) {
        (Some(pair), None, _) => {
            let rig_path = args.cameras.as_ref().ok_or_else(|| user("--stereo needs --cameras rig.json"))?;
            let rig = StereoRig::load(rig_path).map_err(user)?;
            let left = Track2d::load(&pair[0]).map_err(user)?;
            let right = Track2d::load(&pair[1]).map_err(user)?;
            extract_stereo(&rig, &left, &right, args.neutral, &model).map_err(user)?
        }
        (None, Some(track), Some(camera)) => {
            let cam = Camera::load(camera).map_err(user)?;
            let track = Track2d::load(track).map_err(user)?;
            extract_single_view(&cam, &track, args.neutral, &model).map_err(user)?
        }
        (Some(_), Some(_), _) => {
            return Err(user("give either TRACK --camera or --stereo LEFT RIGHT, not both"))
        }
        (None, None, _) => {
            return Err(user(
                "no input: give TRACK --camera cam.json, or --stereo LEFT RIGHT --cameras rig.json",
            ))
        }
        (None, Some(_), None) => return Err(user("TRACK needs --camera cam.json")),
    };
    let gaze = out.stabilise_gaze(&recon::GazeOptions::default());
    fba::seqio::write_any(&args.output, &out.faps)
        .with_context(|| format!("writing {}", args.output.display()))?;
    let summary = ExtractSummary {
        output: args.output.display().to_string(),
        frames: out.faps.frames.len(),
        neutral_frame: out.neutral_frame,
        skipped: out.skipped.clone(),
        fapu: out.neutral.fapu,
        gaze: gaze.describe(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {} frames, neutral frame {}{}",
            summary.output,
            summary.frames,
            summary.neutral_frame,
            if args.neutral.is_none() { " (chosen automatically)" } else { "" }
        );
        for (i, why) in &summary.skipped {
            println!("  frame {i} skipped: {why}");
        }
        if gaze.frames_with_gaze > 0 || !gaze.rejected.is_empty() {
            println!("  {}", summary.gaze);
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct SfmOutput {
    landmarks: Vec<Option<[f64; 3]>>,
    rotation_deg: f64,
    reprojection_rms_px: f64,
    scale_fit_rms: f64,
    inliers: usize,
}

pub fn run_sfm(args: &SfmArgs) -> anyhow::Result<()> {
    let [a, b] = args.frames[..] else {
        return Err(user("--frames takes two frame numbers"));
    };
    let cam = Camera::load(&args.camera).map_err(user)?;
    let track = Track2d::load(&args.track).map_err(user)?;
    let model = load_model(&args.model)?;
    let mut opts = TwoViewOptions::default();
    opts.ransac.threshold = args.threshold_px / cam.intrinsics.fx;
    let r = sfm_neutral(&cam, &track, a, b, &model, &opts).map_err(user)?;
    let out = SfmOutput {
        landmarks: r.landmarks.iter().map(|p| p.map(|p| [p.x, p.y, p.z])).collect(),
        rotation_deg: r.rotation_deg,
        reprojection_rms_px: r.reprojection_rms_px,
        scale_fit_rms: r.scale_fit_rms,
        inliers: r.inliers,
    };
    let text = serde_json::to_string_pretty(&out)?;
    fba::write_atomic(&args.output, text.as_bytes())
        .with_context(|| format!("writing {}", args.output.display()))?;
    if args.json {
        println!("{text}");
    } else {
        println!(
            "{}: {} of 68 landmarks, head turned {:.1}° between frames {a} and {b}, reprojection RMS {:.2} px, scale fit RMS {:.2}",
            args.output.display(),
            out.landmarks.iter().filter(|p| p.is_some()).count(),
            out.rotation_deg,
            out.reprojection_rms_px,
            out.scale_fit_rms
        );
    }
    Ok(())
}
