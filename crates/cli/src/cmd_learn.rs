//! `mpeg4face synth`, `add-recording`, `train-mapper` and `score-mapper` (paper §IV): write a synthetic training
//! corpus (FAP streams with exact ground truth, their 2-D landmark tracks under random cameras, Φ and
//! Ψ as CSV), and train the camera-free landmark → FAP mapper on it with a training report (Tables II
//! and III, held-out errors per FAP group for every decoder, measured in the same run).

use std::path::{Path, PathBuf};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use learn::corpus::{self, calibrated_recording, write_recording, CorpusSpec, Manifest, Recording};
use learn::mapper::MapperConfig;
use learn::scores::HeldoutScore;
use pipeline::data_dir;
use serde::Serialize;

use crate::exit::{pipeline as perr, user};

fn bar(len: u64, msg: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    if let Ok(s) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {elapsed} eta {eta}") {
        b.set_style(s.progress_chars("=> "));
    }
    b.set_message(msg.to_string());
    crate::terminal::quieted(b)
}

/// Write a synthetic training corpus for `train-mapper`.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Output folder (created).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Synthetic performances (each on the next subject, under its own random camera).
    #[arg(long, default_value_t = 24)]
    pub sequences: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seconds per synthetic performance.
    #[arg(long, default_value_t = 12.0)]
    pub seconds: f32,
    /// Subjects, comma-separated (arkit, james, canonical).
    #[arg(long, default_value = "arkit,james,canonical")]
    pub subjects: String,
    /// How many times to also play each real Xface .fap stream (0 = none).
    #[arg(long, default_value_t = 1)]
    pub xface: usize,
    /// Largest camera yaw in degrees (pitch up to 0.6 of it).
    #[arg(long, default_value_t = 30.0)]
    pub max_angle: f32,
    /// Landmark noise σ as a fraction of the outer-eye-corner distance.
    #[arg(long, default_value_t = 0.0125)]
    pub noise: f32,
    /// Also render the first recording to DIR/NAME.mp4 on its subject.
    #[arg(long)]
    pub render: bool,
    /// The shared data folder (models3d/..., fap/xface/...).
    #[arg(long)]
    pub data: Option<PathBuf>,
}

/// Add a calibrated recording to a training corpus: the paper's own route to training data (§IV:
/// 2-D tracks from a calibrated view, 3-D by recon, Ψ).
#[derive(clap::Args, Debug)]
pub struct AddRecordingArgs {
    /// A track from `mpeg4face track` of a video filmed by a calibrated camera.
    pub track: PathBuf,
    /// The camera (JSON, see `mpeg4face extract --help`).
    #[arg(long)]
    pub camera: PathBuf,
    /// The corpus folder to add to (created, with its corpus.json, if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Who is filmed (for leave-one-subject-out with `train-mapper --exclude-subject`).
    #[arg(long, default_value = "recorded")]
    pub subject: String,
    /// Name of the recording (default: the track file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// The neutral frame (0-based); the recording starts there. Default: chosen automatically.
    #[arg(long)]
    pub neutral: Option<usize>,
}

/// `mpeg4face add-recording`.
pub fn run_add_recording(a: &AddRecordingArgs) -> anyhow::Result<()> {
    let track = pipeline::read_track(&a.track).map_err(perr)?;
    let camera = recon::Camera::load(&a.camera).map_err(user)?;
    let name = a.name.clone().unwrap_or_else(|| {
        let stem = a.track.file_stem().unwrap_or_default().to_string_lossy().to_string();
        stem.trim_end_matches(".track").to_string()
    });
    if name.is_empty() || name.contains(['/', '\\']) {
        return Err(user(format!("--name {name:?}: expected a plain file name")));
    }
    let mpath = Manifest::path(&a.output);
    let mut manifest = if mpath.exists() {
        Manifest::read(&a.output).map_err(user)?
    } else {
        let spec = CorpusSpec { subjects: vec![], sequences: 0, xface_repeats: 0, ..CorpusSpec::default() };
        Manifest::new(spec)
    };
    if manifest.recordings.iter().any(|e| e.name == name) {
        return Err(user(format!(
            "{}: already has a recording named {name:?} (give --name)",
            mpath.display()
        )));
    }
    let r = calibrated_recording(&track, &camera, a.neutral, &name, &a.subject)
        .map_err(|e| user(format!("{}: {e}", a.track.display())))?;
    std::fs::create_dir_all(&a.output).with_context(|| format!("creating {}", a.output.display()))?;
    let entry = write_recording(&a.output, &r).map_err(user)?;
    if !manifest.spec.subjects.contains(&a.subject) {
        manifest.spec.subjects.push(a.subject.clone());
    }
    manifest.recordings.push(entry);
    manifest.write(&a.output).map_err(user)?;
    println!(
        "{}: added {name} ({} frames from the neutral frame on, subject {}) → {} recordings",
        mpath.display(),
        r.faps.frames.len(),
        a.subject,
        manifest.recordings.len()
    );
    Ok(())
}

pub fn run_synth(a: &SynthArgs) -> anyhow::Result<()> {
    let data = data_dir(a.data.as_deref());
    let spec = CorpusSpec {
        subjects: a.subjects.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect(),
        sequences: a.sequences,
        seconds: a.seconds,
        xface_repeats: a.xface,
        max_angle_deg: a.max_angle,
        noise_iod: a.noise,
        seed: a.seed,
    };
    if !(a.noise >= 0.0 && a.max_angle >= 0.0 && a.seconds > 0.0) {
        return Err(user("--noise and --max-angle must be ≥ 0 and --seconds > 0"));
    }
    std::fs::create_dir_all(&a.output).with_context(|| format!("creating {}", a.output.display()))?;
    let total = spec.sequences + 8 * spec.xface_repeats;
    let pb = bar(total as u64, "synthesising");
    let recs = corpus::build_corpus(&spec, &data, &|d, _| pb.set_position(d as u64))
        .map_err(|e| user(format!("data folder {}: {e}", data.display())))?;
    pb.finish_and_clear();
    let mut manifest = Manifest::new(spec);
    for r in &recs {
        manifest.recordings.push(write_recording(&a.output, r).map_err(user)?);
    }
    manifest.write(&a.output).map_err(user)?;
    let frames: usize = recs.iter().map(|r| r.faps.frames.len()).sum();
    println!("{} recordings, {frames} frames → {}", recs.len(), a.output.display());
    if a.render {
        if let Some(r) = recs.first() {
            let model = animate::FaceModel::load(&r.subject.parse().map_err(user)?, &data)?;
            let engine = animate::FapEngine::new(&model);
            let out = a.output.join(format!("{}.mp4", r.name));
            let opts = animate::RenderOptions { width: 384, height: 384, ..Default::default() };
            animate::player::play_to_video(&model, &engine, &r.faps, opts, &out)
                .with_context(|| format!("rendering {}", out.display()))?;
            println!("rendered {}", out.display());
        }
    }
    Ok(())
}

/// Train the camera-free landmark → FAP mapper on a corpus from `synth`.
#[derive(clap::Args, Debug)]
pub struct TrainMapperArgs {
    /// Folder written by `mpeg4face synth`.
    pub data_dir: PathBuf,
    /// Output mapper: JSON, or binary (CBOR, about half the size) when the name ends in .bin.
    #[arg(short, long)]
    pub output: PathBuf,
    /// ISODATA's C (expected number of states).
    #[arg(long, default_value_t = 29)]
    pub states: usize,
    /// Hidden units of each state's MLP.
    #[arg(long, default_value_t = 30)]
    pub hidden: usize,
    /// Hold out every k-th recording for the held-out scores (decoder choice and report).
    #[arg(long, default_value_t = 5)]
    pub holdout_every: usize,
    /// Hold out every recording of this subject instead (leave-one-subject-out).
    #[arg(long)]
    pub holdout_subject: Option<String>,
    /// Leave this subject out of training and validation altogether (leave-one-subject-out: score
    /// it with --test on a corpus that has it).
    #[arg(long)]
    pub exclude_subject: Option<String>,
    /// Corpora (from `mpeg4face synth` with another seed) to score the trained mapper on, never used
    /// for any choice: every decoder, the shipped post-processing and "stay neutral", on all their
    /// recordings, on the synthetic performances (other sequences), on the Xface streams (the same
    /// sequences as in training, other cameras and shapes) and per subject. Repeatable.
    #[arg(long)]
    pub test: Vec<PathBuf>,
    /// After choosing the decoder on the held-out part, retrain on every recording.
    #[arg(long)]
    pub final_all: bool,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Model head pose (48–50) and eyeball rotations in the states too, as the paper does, instead
    /// of regressing them globally.
    #[arg(long)]
    pub pose_in_states: bool,
    /// Also write the full report as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Read a corpus folder with a progress bar.
fn load_corpus(dir: &Path) -> anyhow::Result<Vec<Recording>> {
    let mut pb: Option<ProgressBar> = None;
    let recs = corpus::load_corpus(dir, &mut |done, total| {
        let b = pb.get_or_insert_with(|| bar(total as u64, "reading corpus"));
        b.set_position(done as u64);
    })
    .map_err(user)?;
    if let Some(b) = pb {
        b.finish_and_clear();
    }
    Ok(recs)
}

/// The FAP groups of the score tables, in column order.
const GROUPS: [u8; 6] = [2, 3, 4, 5, 8, 7];

fn print_scores(scores: &[(String, HeldoutScore)]) {
    print!("{:<22}{:>9}{:>12}{:>7}", "decoder", "err/true", "transl MAE", "nMAE");
    for g in GROUPS {
        print!("{:>22}", fba::fap_group(g).map_or("other", |g| g.short));
    }
    println!();
    for (name, s) in scores {
        print!("{:<22}{:>9.3}{:>12.1}{:>7.3}", name, s.rel_rms, s.mae_translation, s.nmae);
        for g in GROUPS {
            let v = s.mae_by_group.iter().find(|x| x.0 == g).map_or(f64::NAN, |x| x.1);
            let r = s.rel_rms_by_group.iter().find(|x| x.0 == g).map_or(f64::NAN, |x| x.1);
            if g == 7 {
                print!("{:>22}", format!("{:.2}° ({r:.2})", s.head_degrees));
            } else {
                print!("{:>22}", format!("{v:.1} ({r:.2})"));
            }
        }
        println!();
    }
}

/// One test split's scores: every decoder with its best held-out post-processing (no gains), the
/// shipped mapper, and "stay neutral".
#[derive(Serialize, Debug)]
struct TestSplit {
    corpus: String,
    split: String,
    recordings: usize,
    frames: usize,
    scores: Vec<(String, HeldoutScore)>,
}

fn test_splits(
    tm: &learn::TrackMapper,
    variants: &[(learn::mapper::Decoder, learn::postprocess::PostProcess, HeldoutScore)],
    dir: &Path,
) -> anyhow::Result<Vec<TestSplit>> {
    let recs = load_corpus(dir)?;
    let mut splits: Vec<(String, Vec<Recording>)> = vec![
        ("all".into(), recs.clone()),
        (
            "other sequences (synthetic)".into(),
            recs.iter().filter(|r| r.name.starts_with("synth")).cloned().collect(),
        ),
        (
            "same Xface sequences, other cameras".into(),
            recs.iter().filter(|r| r.name.starts_with("xface")).cloned().collect(),
        ),
    ];
    let mut subjects: Vec<String> = recs.iter().map(|r| r.subject.clone()).collect();
    subjects.sort();
    subjects.dedup();
    for s in subjects {
        splits.push((format!("subject {s}"), recs.iter().filter(|r| r.subject == s).cloned().collect()));
    }
    let mut out = Vec::new();
    for (name, rs) in splits.into_iter().filter(|s| !s.1.is_empty()) {
        let mut scores = Vec::new();
        for d in learn::mapper::Decoder::ALL {
            let Some(best) =
                variants.iter().filter(|v| v.0 == d).min_by(|a, b| a.2.rel_rms.total_cmp(&b.2.rel_rms))
            else {
                continue;
            };
            let mut t = tm.clone();
            t.decoder = d;
            t.post = best.1.clone();
            scores.push((d.name().to_string(), corpus::evaluate(&t, &rs)?));
        }
        scores.push((format!("shipped: {} + dead zones, gains", tm.decoder), corpus::evaluate(tm, &rs)?));
        let zero: Vec<_> = rs
            .iter()
            .map(|r| (nalgebra::DMatrix::zeros(r.faps.frames.len(), r.psi().ncols()), r.psi()))
            .collect();
        scores.push(("all-zero (neutral)".into(), corpus::score(tm.decoder, &zero)));
        out.push(TestSplit {
            corpus: dir.display().to_string(),
            split: name,
            recordings: rs.len(),
            frames: rs.iter().map(|r| r.faps.frames.len()).sum(),
            scores,
        });
    }
    Ok(out)
}

/// Score an existing mapper on corpora, split as `train-mapper --test` splits them: to compare two
/// mappers on the same recordings (e.g. the built-in one against a retrained one).
#[derive(clap::Args, Debug)]
pub struct ScoreMapperArgs {
    /// Corpus folders (from `mpeg4face synth` or `add-recording`).
    #[arg(required = true)]
    pub corpora: Vec<PathBuf>,
    /// The mapper to score (`.json` or `.bin` from `train-mapper`); default: the built-in one.
    #[arg(long)]
    pub mapper: Option<PathBuf>,
}

pub fn run_score(a: &ScoreMapperArgs) -> anyhow::Result<()> {
    let (tm, name) = pipeline::load_mapper(a.mapper.as_deref()).map_err(perr)?;
    for dir in &a.corpora {
        for t in test_splits(&tm, &[], dir)? {
            println!(
                "\nmapper {name} on {} — {}: {} recordings, {} frames:",
                t.corpus, t.split, t.recordings, t.frames
            );
            print_scores(&t.scores);
        }
    }
    Ok(())
}

pub fn run_train(a: &TrainMapperArgs) -> anyhow::Result<()> {
    let mut recs = load_corpus(&a.data_dir)?;
    if let Some(s) = &a.exclude_subject {
        recs.retain(|r| &r.subject != s);
    }
    let (train, held): (Vec<Recording>, Vec<Recording>) = match &a.holdout_subject {
        Some(s) => recs.into_iter().partition(|r| &r.subject != s),
        None => {
            let k = a.holdout_every.max(2);
            let (tr, ho): (Vec<_>, Vec<_>) = recs.into_iter().enumerate().partition(|(i, _)| i % k != k - 1);
            (tr.into_iter().map(|x| x.1).collect(), ho.into_iter().map(|x| x.1).collect())
        }
    };
    if train.is_empty() || held.is_empty() {
        return Err(user(format!(
            "{}: need recordings both to train on and to hold out ({} / {})",
            a.data_dir.display(),
            train.len(),
            held.len()
        )));
    }
    let mut cfg = MapperConfig { hidden: a.hidden, seed: a.seed, ..Default::default() };
    if !a.pose_in_states {
        cfg.global_columns = corpus::pose_and_gaze_columns();
    }
    cfg.isodata.expected = a.states;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let stages = ["features", "training", "held-out", "tables"];
    let pb = bar(stages.len() as u64, "training");
    let t0 = std::time::Instant::now();
    let cs: Vec<usize> = [5, 10, 15, 20, 29, 40].into_iter().collect();
    let (mut tm, rep) = learn::corpus::train_track_mapper(&train, &held, &cfg, &cs, &command, &|s| {
        pb.set_message(s.to_string());
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    println!(
        "trained on {} recordings ({} frames, subjects {}), held out {}, in {:.1} s",
        train.len(),
        rep.summary.frames,
        rep.summary.subjects.join(", "),
        held.len(),
        t0.elapsed().as_secs_f64()
    );
    println!(
        "ISODATA C={} → {} states; ErrorSquare {:.4}; perplexity train {:.3}, held-out {:.3}; PCA keeps {:.1}% of Φ variance",
        a.states,
        rep.summary.states,
        rep.summary.error_square,
        rep.summary.perplexity_train,
        rep.summary.perplexity_heldout,
        100.0 * rep.pca_variance_kept
    );
    println!("\nTable II / III (ISODATA on training Ψ; HMM perplexity, eq. 11, on held-out Ψ):");
    println!("{:>6}{:>10}{:>14}{:>14}", "C", "clusters", "ErrorSquare", "perplexity");
    for r in &rep.table {
        println!("{:>6}{:>10}{:>14.4}{:>14.3}", r.expected, r.clusters, r.error_square, r.perplexity_heldout);
    }
    println!(
        "\nValidation error per decoder (err/true: RMS error / RMS of the true FAPs per group, mean over \
         groups, all-zero = 1; transl MAE: mean absolute error over the translational FAPs, FAP units; per group: MAE in FAP \
         units = FAPU/1024, head in degrees, (err/true); eyeball rotations 23–26 are not output):"
    );
    let named: Vec<(String, HeldoutScore)> = rep
        .summary
        .heldout
        .iter()
        .map(|s| (s.decoder.name().to_string(), s.clone()))
        .chain(rep.summary.heldout_all_zero.clone().map(|z| ("all-zero (neutral)".to_string(), z)))
        .collect();
    print_scores(&named);
    println!(
        "\nchosen: {} (smoothing σ = {} frames, neutral anchoring {}, ridge λ per FAP, mean {:.0}); with per-FAP dead zones \
         and gains (chosen on the same held-out recordings, {} of {} FAPs shrunk to 0, {} with a dead zone):",
        tm.decoder,
        rep.post.smooth_sigma_frames,
        rep.post.anchor_neutral,
        tm.config.ridge_lambda,
        rep.post.gains.iter().filter(|g| **g == 0.0).count(),
        rep.post.gains.len(),
        rep.post.dead_zones.iter().filter(|t| **t > 0.0).count()
    );
    print_scores(&[(format!("{} + dead zones, gains", tm.decoder), rep.chosen.clone())]);
    if a.final_all {
        let all: Vec<Recording> = train.iter().chain(&held).cloned().collect();
        let tr: Vec<_> = all.iter().map(|r| r.training_sequence()).collect::<Result<_, _>>()?;
        let (m, r2) = learn::mapper::Mapper::train(&tr, &cfg).context("retraining on every recording")?;
        tm.mapper = m;
        tm.summary.sequences = all.len();
        tm.summary.frames = r2.frames;
        tm.summary.states = r2.states;
        tm.summary.error_square = r2.error_square;
        tm.summary.perplexity_train = r2.perplexity_train;
        println!("retrained on all {} recordings: {} states", all.len(), r2.states);
    }
    let mut tests = Vec::new();
    for dir in &a.test {
        for t in test_splits(&tm, &rep.variants, dir)? {
            println!(
                "\ntest corpus {} — {}: {} recordings, {} frames (never used for any choice):",
                t.corpus, t.split, t.recordings, t.frames
            );
            print_scores(&t.scores);
            tests.push(t);
        }
    }
    tm.save(&a.output)?;
    println!("wrote {}", a.output.display());
    if let Some(p) = &a.report {
        let v = serde_json::json!({ "training": rep, "test": tests });
        fba::write_atomic(p, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synth_writes_a_corpus_that_train_mapper_reads_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
        let a = SynthArgs {
            output: dir.path().to_path_buf(),
            sequences: 2,
            seed: 5,
            seconds: 1.0,
            subjects: "arkit".into(),
            xface: 0,
            max_angle: 30.0,
            noise: 0.0125,
            render: false,
            data: Some(data),
        };
        run_synth(&a).unwrap();
        let recs = load_corpus(dir.path()).unwrap();
        assert_eq!(recs.len(), 2);
        assert_eq!(recs[0].faps.frames.len(), 26, "a neutral frame, then 1 s at 25 fps");
        let ts = recs[0].training_sequence().unwrap();
        assert!(ts.phi.row(0).iter().all(|v| v.abs() < 1e-9), "frame 0 is the neutral");
        let written = std::fs::read_to_string(dir.path().join(format!("{}.psi.csv", recs[0].name))).unwrap();
        assert_eq!(written.lines().count(), 27);
        let e = load_corpus(&dir.path().join("nope")).unwrap_err().to_string();
        assert!(e.contains("corpus.json"), "{e}");
    }
}
