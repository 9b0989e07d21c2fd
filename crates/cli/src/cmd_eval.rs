//! `mpeg4face eval-landmarks DIR`: the whole automatic pipeline (detect → box adapter → ERT) on every
//! image with a `.pts` annotation, scored against the human landmarks (NME68/51, failure rate, mean
//! pixel error, the paper's E), with the cumulative error distribution drawn as a PNG.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use track::asm::AsmModel;
use track::detect::hog::HogDetector;
use track::detect::{BoxAdapter, Detection, FaceDetector, FallbackDetector, SeetaDetector};
use track::ert::ShapePredictor;
use track::metrics::{evaluate_folder_with, BoxSource};
use track::{FaceBox, Point2};

use crate::exit::user;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Method {
    /// dlib's 68-point ERT model (Kazemi & Sullivan 2014), our exact reimplementation.
    Ert,
    /// MediaPipe's face mesh: BlazeFace (instead of --detector), the 468-point mesh on its crop,
    /// and the 68 iBUG points taken from the mesh (`track::mesh::ibug`).
    Mesh,
    /// The enhanced active shape model (paper §III-C), started from the detector box's mean shape.
    Asm,
    /// The paper's coarse-to-fine organ locator (irises, nose, mouth, lips; §III-A–B) refined by the ASM.
    C2f,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum DetectorChoice {
    /// dlib's HOG frontal detector (the boxes dlib's ERT model was trained on), pure Rust.
    Hog,
    /// dlib's HOG, then SeetaFace where HOG finds nothing.
    HogSeeta,
    /// SeetaFace, then OpenCV's Haar cascade where Seeta finds nothing.
    SeetaHaar,
    /// SeetaFace alone.
    Seeta,
    /// SeetaFace, then HOG, then Haar; where all find nothing, the rescue search (lower thresholds on
    /// padded, upsampled and rotated views, gated by the landmark fit; `track::detect::rescue`).
    Rescue,
}

/// Any detector behind one type, so each worker thread can build its own.
struct AnyDetector(Box<dyn FaceDetector>);

impl FaceDetector for AnyDetector {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn detect(&mut self, image: &image::GrayImage) -> Vec<Detection> {
        self.0.detect(image)
    }
    fn dlib_adapter(&self) -> BoxAdapter {
        self.0.dlib_adapter()
    }
}

fn make(choice: DetectorChoice) -> Result<AnyDetector, track::Error> {
    let hog = || HogDetector::new().map_err(track::Error::from);
    let seeta = || SeetaDetector::new().map_err(track::Error::Seeta);
    Ok(AnyDetector(match choice {
        DetectorChoice::Hog => Box::new(hog()?),
        DetectorChoice::HogSeeta => {
            Box::new(FallbackDetector { primary: Box::new(hog()?), fallback: Box::new(seeta()?) })
        }
        DetectorChoice::SeetaHaar => Box::new(FallbackDetector::seeta_then_haar()?),
        DetectorChoice::Seeta => Box::new(seeta()?),
        DetectorChoice::Rescue => Box::new(track::detect::rescue::RescueDetector::standard()?),
    }))
}

#[derive(Args)]
pub struct EvalArgs {
    /// A folder of images, each with a 68-point iBUG `.pts` file of the same name.
    pub dir: PathBuf,
    /// The landmark model scored (`mpeg4face track --help` says what each is for); `--method` is
    /// the same option.
    #[arg(long = "landmarker", alias = "method", value_enum, default_value = "ert")]
    pub method: Method,
    /// Face detector (with --landmarker mesh, BlazeFace is used instead).
    #[arg(long, value_enum, default_value = "hog-seeta")]
    pub detector: DetectorChoice,
    /// Give the ERT the detector's raw box instead of the box mapped to dlib's convention.
    #[arg(long)]
    pub raw_box: bool,
    /// Evaluate only the first N images (sorted by name).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Evaluate only every K-th image (index multiple of K): the images `train-asm --holdout K` left out.
    #[arg(long)]
    pub holdout: Option<usize>,
    /// ASM model for --method asm|c2f (default: the committed LFPW model).
    #[arg(long)]
    pub asm_model: Option<PathBuf>,
    /// dlib's model file (Debian libdlib-data).
    #[arg(long, default_value_os_t = ShapePredictor::default_path())]
    pub model: PathBuf,
    /// Write the cumulative error distribution (CED) curve to this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let predictor = ShapePredictor::load(&args.model).map_err(user)?;
    make(args.detector).map_err(user)?;
    let bar = crate::terminal::quieted(ProgressBar::new(0));
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {eta}").expect("valid template"),
    );
    bar.set_message("detect + landmarks");
    let n_all = std::fs::read_dir(&args.dir)
        .map_err(|e| user(format!("{}: {e}", args.dir.display())))?
        .filter(|e| e.as_ref().is_ok_and(|e| e.path().extension().is_some_and(|x| x == "pts")))
        .count();
    let n = args.holdout.filter(|&k| k > 0).map_or(n_all, |k| n_all.div_ceil(k));
    bar.set_length(args.limit.map_or(n as u64, |l| l.min(n) as u64));
    let source = if args.raw_box { BoxSource::DetectorRaw } else { BoxSource::Detector };
    let holdout = args.holdout;
    if holdout == Some(0) {
        return Err(user("--holdout 0: expected K ≥ 1"));
    }
    if let Method::Mesh = args.method {
        let mesh = track::mesh::MeshLandmarker::load_default().map_err(user)?;
        let report = track::metrics::evaluate_folder_mesh(
            &args.dir,
            &mesh,
            args.limit,
            |i| holdout.is_none_or(|k| i % k == 0),
            || bar.inc(1),
        )
        .map_err(user)?;
        bar.finish_and_clear();
        return print_report(args, &report);
    }
    let asm = match args.method {
        Method::Ert | Method::Mesh => None,
        Method::Asm | Method::C2f => Some(match &args.asm_model {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| user(format!("{}: {e}", p.display())))?;
                AsmModel::from_json(&text).map_err(|e| user(format!("{}: {e}", p.display())))?
            }
            None => AsmModel::default_model().map_err(user)?,
        }),
    };
    let fit = |rgb: &image::RgbImage, grey: &image::GrayImage, b: &FaceBox| -> Vec<Point2> {
        match (args.method, &asm) {
            (Method::Asm, Some(m)) => m.fit_in_box(grey, b),
            (Method::C2f, Some(m)) => track::c2f::locate(rgb, grey, b, m).points,
            _ => predictor.predict(grey, b).points,
        }
    };
    let method = format!("{:?}", args.method).to_lowercase();
    let report = evaluate_folder_with(
        &args.dir,
        &method,
        &fit,
        || make(args.detector).expect("built once above"),
        source,
        args.limit,
        |i| holdout.is_none_or(|k| i % k == 0),
        || bar.inc(1),
    )
    .map_err(user)?;
    bar.finish_and_clear();
    print_report(args, &report)
}

fn print_report(args: &EvalArgs, report: &track::metrics::LandmarkReport) -> anyhow::Result<()> {
    if let Some(p) = &args.plot {
        pipeline::plot::ced(report, p).map_err(crate::exit::pipeline)?;
    }
    if args.json {
        let mut v = serde_json::to_value(report)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("nme68_sorted");
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{} — {} images, method {:?}, detector {}",
        report.folder, report.images, args.method, report.detector
    );
    println!(
        "  detected        {} ({:.2}%)",
        report.detected,
        100.0 * report.detected as f64 / report.images.max(1) as f64
    );
    println!("  NME68 mean      {:.3}%   median {:.3}%", report.nme68_mean_pct, report.nme68_median_pct);
    println!("  NME51 mean      {:.3}%", report.nme51_mean_pct);
    println!("  failures >8%    {:.2}%", 100.0 * report.failure_rate_8pct);
    println!(
        "  mean error      {:.2} px (E, eq. 1), inter-ocular {:.1} px",
        report.e_px, report.mean_inter_ocular_px
    );
    if let Some(p) = &args.plot {
        println!("  CED curve       {}", p.display());
    }
    Ok(())
}
