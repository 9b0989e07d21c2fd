//! `mpeg4face animate` and `mpeg4face pose`: play a FAP stream (or show one expression / viseme) on a
//! 3-D face model, rendered headless to MP4 / GIF / PNG and optionally exported as glTF (paper §VII).

use crate::exit::user;
use animate::{highlevel, player, FaceModel, FapEngine, RenderOptions};
use std::path::{Path, PathBuf};

fn data_dir(arg: &Option<PathBuf>) -> PathBuf {
    pipeline::data_dir(arg.as_deref())
}

/// An output that could not be written (ffmpeg's failure, a full disk, a folder that refuses the
/// file) is the user's to fix, not a defect: exit code 1, with the file and the cause named.
fn output_error(e: animate::AnimateError) -> anyhow::Error {
    match e {
        animate::AnimateError::Encoder(_) | animate::AnimateError::Io { .. } => user(e),
        other => other.into(),
    }
}

fn load_model(name: &str, data: &Path) -> anyhow::Result<(FaceModel, FapEngine)> {
    pipeline::load_model(name, data).map_err(crate::exit::pipeline)
}

/// Play a FAP file on a face.
#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// FAP stream (.fap, .json or .csv).
    pub input: PathBuf,
    /// Face model: canonical (MediaPipe generic face), candide, james (textured scan), arkit, or an
    /// OBJ with a `<name>.fdp.json` binding beside it.
    #[arg(long, default_value = "canonical")]
    pub model: String,
    /// Output video (.mp4 through ffmpeg, or .gif); optional if --glb or --stills is given.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also export a glTF 2.0 binary with one morph target per animated FAP.
    #[arg(long)]
    pub glb: Option<PathBuf>,
    /// The morph targets of --glb: `fap`, one per sign of each animated FAP (`open_jaw+`);
    /// `arkit`, the 52 ARKit blendshapes (`jawOpen`, ...) weighted as --arkit-csv gives them, for
    /// ARKit rigs.
    #[arg(long, value_enum, default_value = "fap", requires = "glb")]
    pub glb_names: crate::cmd_run::GlbNamesChoice,
    /// Also write every frame as PNG into this folder.
    #[arg(long)]
    pub stills: Option<PathBuf>,
    /// Also write the stream's expression peak (`animate::player::expression_peak`: the expression
    /// at its height, the mouth as closed as the speech allows, eyes open) as one PNG.
    #[arg(long)]
    pub peak_still: Option<PathBuf>,
    /// Also write ARKit-52 blendshape weights (Live Link Face CSV layout), fitted on the ARKit mesh.
    #[arg(long)]
    pub arkit_csv: Option<PathBuf>,
    /// Frame width and height in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Supersampling per axis for anti-aliasing (1 = off).
    #[arg(long, default_value_t = 2)]
    pub supersample: u32,
    /// The shared data folder (models3d/...).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: crate::cmd_fap::ReadArgs,
}

pub fn run(args: &AnimateArgs) -> anyhow::Result<()> {
    if args.output.is_none()
        && args.glb.is_none()
        && args.stills.is_none()
        && args.arkit_csv.is_none()
        && args.peak_still.is_none()
    {
        return Err(user(
            "nothing to write: give -o VIDEO, --glb FILE, --stills DIR, --peak-still PNG or --arkit-csv FILE",
        ));
    }
    if args.size < 16 || args.size > 4096 || !args.size.is_multiple_of(2) {
        return Err(user(format!("--size {} must be an even number in 16..=4096", args.size)));
    }
    crate::exit::check_output_folders(
        [&args.output, &args.glb, &args.arkit_csv, &args.peak_still]
            .into_iter()
            .flatten()
            .map(|p| p.as_path()),
    )?;
    let (seq, report) = crate::cmd_fap::load(&args.input, &args.read)?;
    if seq.frames.is_empty() {
        return Err(user(format!("{}: no frames", args.input.display())));
    }
    let data = data_dir(&args.data);
    let (model, engine) = load_model(&args.model, &data)?;
    let opts = RenderOptions {
        width: args.size,
        height: args.size,
        supersample: args.supersample,
        ..Default::default()
    };
    let mut summary = serde_json::json!({"input": args.input, "model": model.mesh.name, "frames": seq.frames.len(), "fps": seq.fps});
    if let Some(r) = &report {
        summary["dropped_frames"] = serde_json::json!(crate::cmd_fap::dropped_frames(r));
    }
    if let Some(dir) = &args.stills {
        std::fs::create_dir_all(dir).map_err(|e| user(format!("{}: {e}", dir.display())))?;
    }
    if args.output.is_some() || args.stills.is_some() {
        let mut video = match &args.output {
            Some(p) => {
                Some(animate::video::open_sink(p, opts.width, opts.height, seq.fps).map_err(output_error)?)
            }
            None => None,
        };
        let bar = crate::terminal::quieted(indicatif::ProgressBar::new(seq.frames.len() as u64));
        let report = player::play(&model, &engine, &seq, opts, |k, f| {
            if let Some(v) = video.as_mut() {
                v.push(f)?;
            }
            if let Some(dir) = &args.stills {
                f.save_png(&dir.join(format!("frame{k:05}.png")))?;
            }
            bar.inc(1);
            Ok(())
        })
        .map_err(output_error)?;
        bar.finish_and_clear();
        if let Some(v) = video {
            v.finish().map_err(output_error)?;
        }
        let mut shown = std::collections::BTreeSet::new();
        for (k, w) in &report.warnings {
            if shown.insert(w.to_string()) {
                eprintln!("warning: frame {k}: {w}");
            }
        }
        summary["render_ms_per_frame"] = serde_json::json!(report.render_ms);
        summary["deform_us_per_frame"] = serde_json::json!(report.deform_us);
        summary["warnings"] = serde_json::json!(report.warnings.len());
        if let Some(p) = &args.output {
            summary["video"] = serde_json::json!(p);
        }
    }
    if let Some(p) = &args.peak_still {
        let k = player::expression_peak(&seq).unwrap_or(0);
        let frame = &player::held_frames(&seq)[k];
        let mut pos = vec![];
        engine.deform(frame, &mut pos);
        let camera = player::face_camera(&model, 1.0);
        let still = animate::Renderer::new(opts).render(&model.mesh, &pos, &camera);
        still.save_png(p)?;
        summary["peak_still"] = serde_json::json!({"path": p, "frame": k});
        if !args.json {
            crate::terminal::info!("{}: expression peak at frame {k}", p.display());
        }
    }
    if let Some(p) = &args.glb {
        let mapping = match args.glb_names {
            crate::cmd_run::GlbNamesChoice::Fap => None,
            crate::cmd_run::GlbNamesChoice::Arkit => {
                Some(animate::arkit::ArkitMapping::load(&data).map_err(user)?)
            }
        };
        let names = match &mapping {
            Some(m) => animate::gltf::MorphNames::Arkit(m),
            None => animate::gltf::MorphNames::Fap,
        };
        let s = animate::gltf::export_glb_with(&model, &engine, &seq, names, p).map_err(output_error)?;
        summary["glb"] = serde_json::json!({"path": p, "bytes": s.bytes, "morph_targets": s.morph_names, "vertices": s.vertices});
    }
    if let Some(p) = &args.arkit_csv {
        let rig = animate::arkit::ArkitRig::load(&data).map_err(user)?;
        let (am, ae) = if model.mesh.name == "arkit-neutral" {
            (model.clone(), engine.clone())
        } else {
            load_model("arkit", &data)?
        };
        let csv = animate::arkit::live_link_csv(&rig, &am, &ae, &seq)?;
        animate::video::write_atomic(p, |tmp| {
            std::fs::write(tmp, &csv)
                .map_err(|e| animate::AnimateError::Io { path: tmp.to_path_buf(), source: e })
        })?;
        summary["arkit_csv"] = serde_json::json!(p);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        crate::terminal::info!(
            "{} frames of {} on {}",
            seq.frames.len(),
            args.input.display(),
            model.mesh.name
        );
    }
    Ok(())
}

/// Render one still: an expression (FAP 2) or a viseme (FAP 1).
#[derive(clap::Args, Debug)]
pub struct PoseArgs {
    /// Expression: joy, sadness, anger, fear, disgust, surprise (or 0..6).
    #[arg(long, conflicts_with = "viseme")]
    pub expression: Option<String>,
    /// Expression intensity 0..1.
    #[arg(long, default_value_t = 1.0)]
    pub intensity: f32,
    /// Viseme number 0..14 (ISO/IEC 14496-2 Table C-2).
    #[arg(long)]
    pub viseme: Option<u8>,
    /// Face model (see `animate --help`).
    #[arg(long, default_value = "canonical")]
    pub model: String,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    #[arg(long)]
    pub data: Option<PathBuf>,
}

pub fn run_pose(args: &PoseArgs) -> anyhow::Result<()> {
    crate::exit::check_output_folders([args.output.as_path()])?;
    let frame = match (&args.expression, args.viseme) {
        (Some(e), _) => {
            let n = e
                .parse::<u8>()
                .ok()
                .or_else(|| fba::frame::expression_by_name(e))
                .filter(|n| *n <= 6)
                .ok_or_else(|| {
                    user(format!(
                        "unknown expression {e:?}: use joy, sadness, anger, fear, disgust, surprise"
                    ))
                })?;
            if !(0.0..=1.0).contains(&args.intensity) {
                return Err(user(format!("--intensity {} must be in 0..1", args.intensity)));
            }
            highlevel::expression_frame(n, args.intensity)
        }
        (None, Some(v)) if v <= 14 => highlevel::viseme_frame(v),
        (None, Some(v)) => return Err(user(format!("viseme {v} does not exist (0..14)"))),
        (None, None) => fba::FapFrame::default(),
    };
    if args.size < 16 || args.size > 4096 {
        return Err(user(format!("--size {} must be in 16..=4096", args.size)));
    }
    let data = data_dir(&args.data);
    let (model, engine) = load_model(&args.model, &data)?;
    let mut pos = vec![];
    for w in engine.deform(&frame, &mut pos) {
        eprintln!("warning: {w}");
    }
    let opts = RenderOptions { width: args.size, height: args.size, ..Default::default() };
    let mut r = animate::Renderer::new(opts);
    let img = r.render(&model.mesh, &pos, &player::face_camera(&model, 1.0));
    img.save_png(&args.output)?;
    Ok(())
}
