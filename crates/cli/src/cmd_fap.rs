//! `mpeg4face fap info|convert|plot`: look inside MPEG-4 FAP streams, convert between .fap, .json
//! and .csv, and draw FAP curves.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use fba::fapfile::ReadOptions;
use fba::seqio::{read_any, write_any};
use fba::{fap_def, FapSequence, ReadReport};
use serde::Serialize;

use crate::exit::user;

#[derive(Subcommand)]
pub enum FapCommand {
    /// Dialect, frame rate, frames, which FAPs move and their ranges, values outside the standard.
    Info(InfoArgs),
    /// Convert between .fap, .json and .csv (chosen by each file's extension).
    Convert(ConvertArgs),
    /// Draw FAP curves over time to a PNG, one panel per FAP group.
    Plot(PlotArgs),
}

#[derive(Args, Debug)]
pub struct ReadArgs {
    /// Keep the good frames of a damaged .fap file and list the bad ones instead of failing.
    #[arg(long)]
    pub lenient: bool,
}

#[derive(Args)]
pub struct InfoArgs {
    /// A .fap, .json or .csv FAP stream.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: ReadArgs,
}

#[derive(Args)]
pub struct ConvertArgs {
    /// Input stream (.fap, .json or .csv).
    pub input: PathBuf,
    /// Output file; its extension (.fap, .json, .csv) picks the format.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frame rate to write instead of the input's. The frames are kept as they are, so the stream
    /// plays input-fps / F times as long: `--fps 30` on a 29.97 fps stream makes it 0.1 % faster,
    /// where Xface, which reads the rate as a whole number, plays 29.97 as 29 (3.2 % slower).
    #[arg(long, value_parser = parse_fps)]
    pub fps: Option<f32>,
    #[command(flatten)]
    pub read: ReadArgs,
}

fn parse_fps(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(f) if f.is_finite() && f > 0.0 && f <= 1000.0 => Ok(f),
        _ => Err(format!("expected a frame rate in (0, 1000], got {s:?}")),
    }
}

#[derive(Args)]
pub struct PlotArgs {
    /// Input stream (.fap, .json or .csv).
    pub file: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Which FAPs to draw, by number or name (e.g. 3,4,5 or open_jaw,head_yaw); default: all animated.
    #[arg(long, value_delimiter = ',')]
    pub faps: Vec<String>,
    /// Image width and height in pixels.
    #[arg(long, default_value = "1400x900", value_parser = parse_size)]
    pub size: (u32, u32),
    #[command(flatten)]
    pub read: ReadArgs,
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) =
        s.split_once('x').ok_or_else(|| format!("expected WIDTHxHEIGHT such as 1400x900, got {s:?}"))?;
    let w: u32 = w.parse().map_err(|_| format!("width must be a whole number, got {w:?}"))?;
    let h: u32 = h.parse().map_err(|_| format!("height must be a whole number, got {h:?}"))?;
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        return Err(format!("size must be between 64 and 8192 pixels each way, got {w}x{h}"));
    }
    Ok((w, h))
}

/// Read a FAP stream by extension: strictly (a damaged file is an error naming its line), or with
/// `--lenient` keeping the good frames and printing what was skipped and which frames were dropped.
pub fn load(path: &Path, read: &ReadArgs) -> anyhow::Result<(FapSequence, Option<ReadReport>)> {
    let (seq, report) = read_any(path, ReadOptions { lenient: read.lenient })?;
    if let Some(r) = &report {
        for p in &r.problems {
            eprintln!("warning: {}:{}: {} (skipped)", path.display(), p.line, p.message);
        }
        let dropped = dropped_frames(r);
        if !dropped.is_empty() {
            eprintln!(
                "warning: {}: dropped {} damaged frame(s) of the file (0-based, in file order): {} (--lenient)",
                path.display(),
                dropped.len(),
                dropped.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", ")
            );
        }
    }
    Ok((seq, report))
}

/// The places in the file (0-based) of the frames a lenient read dropped.
pub fn dropped_frames(r: &ReadReport) -> Vec<usize> {
    let mut v: Vec<usize> = r.problems.iter().filter_map(|p| p.frame).collect();
    v.dedup();
    v
}

/// Resolve "3" or "open_jaw" to a FAP number.
pub fn parse_fap(s: &str) -> anyhow::Result<u8> {
    let s = s.trim();
    if let Ok(n) = s.parse::<u8>() {
        if fap_def(n).is_some() {
            return Ok(n);
        }
    } else if let Some(d) = fba::fap_by_name(s) {
        return Ok(d.number);
    }
    Err(user(format!("--faps: {s:?} is not a FAP (expected a number 1..=68 or a name such as open_jaw)")))
}

#[derive(Serialize)]
struct FapStat {
    fap: u8,
    name: &'static str,
    unit: &'static str,
    min: f32,
    max: f32,
    out_of_range_frames: usize,
    /// Frames with a negative value of a one-directional FAP (the standard defines only >= 0).
    negative_frames: usize,
}

#[derive(Serialize)]
struct Info {
    file: String,
    name: String,
    dialect: Option<String>,
    fps: f32,
    /// The frame rate Xface plays the file at: it reads the header's rate as a whole number.
    xface_fps: i32,
    frames: usize,
    duration_s: f32,
    visemes: usize,
    expressions: usize,
    animated: Vec<u8>,
    faps: Vec<FapStat>,
    problems: Vec<fba::fapfile::Problem>,
}

fn info(args: InfoArgs) -> anyhow::Result<()> {
    let (seq, report) = load(&args.file, &args.read)?;
    let faps: Vec<FapStat> = seq
        .sent()
        .into_iter()
        .map(|n| {
            let d = fap_def(n).expect("sent FAPs are valid");
            let (min, max) = seq.range_of(n).unwrap_or((0.0, 0.0));
            let out = seq.frames.iter().filter(|f| f.get(n).is_some_and(|v| !d.in_range(v))).count();
            let negative = if d.bidirectional == Some(false) {
                seq.frames.iter().filter(|f| f.get(n).is_some_and(|v| v < 0.0)).count()
            } else {
                0
            };
            FapStat {
                fap: n,
                name: d.name,
                unit: d.unit.as_str(),
                min,
                max,
                out_of_range_frames: out,
                negative_frames: negative,
            }
        })
        .collect();
    let info = Info {
        file: args.file.display().to_string(),
        name: seq.name.clone(),
        dialect: report.as_ref().map(|r| r.dialect.as_str().to_string()),
        fps: seq.fps,
        xface_fps: seq.fps as i32,
        frames: seq.frames.len(),
        duration_s: seq.duration_s(),
        visemes: seq.frames.iter().filter(|f| f.viseme.is_some()).count(),
        expressions: seq.frames.iter().filter(|f| f.expression.is_some()).count(),
        animated: seq.animated(),
        faps,
        problems: report.map(|r| r.problems).unwrap_or_default(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
        return Ok(());
    }
    println!("{}", info.file);
    println!("  name      {}", info.name);
    if let Some(d) = &info.dialect {
        println!("  dialect   {d}");
    }
    println!("  fps       {}", info.fps);
    if info.fps.fract() != 0.0 {
        println!(
            "            Xface plays this at {} fps (it reads the rate as a whole number), {:.1} % slower; \
             `fap convert --fps {}` writes a whole rate",
            info.xface_fps,
            100.0 * (1.0 - info.xface_fps as f32 / info.fps),
            info.fps.round()
        );
    }
    println!("  frames    {} ({:.2} s)", info.frames, info.duration_s);
    println!(
        "  visemes   {} frames with FAP 1, expressions {} frames with FAP 2",
        info.visemes, info.expressions
    );
    println!("  animated  {} of 66 low-level FAPs", info.animated.len());
    println!(
        "  {:>3}  {:<24} {:>5} {:>9} {:>9}  outside standard range",
        "FAP", "name", "unit", "min", "max"
    );
    for s in &info.faps {
        let mut flags = Vec::new();
        if s.out_of_range_frames > 0 {
            flags.push(format!("{} frames", s.out_of_range_frames));
        }
        if s.negative_frames > 0 {
            flags.push(format!("{} frames below 0 (one-directional)", s.negative_frames));
        }
        let flag = flags.join("; ");
        println!("  {:>3}  {:<24} {:>5} {:>9} {:>9}  {flag}", s.fap, s.name, s.unit, s.min, s.max);
    }
    if !info.problems.is_empty() {
        println!("  {} damaged places skipped (--lenient)", info.problems.len());
    }
    Ok(())
}

fn convert(args: ConvertArgs) -> anyhow::Result<()> {
    crate::exit::check_output_folders([args.output.as_path()])?;
    let (mut seq, _) = load(&args.input, &args.read)?;
    if let Some(f) = args.fps {
        seq.fps = f;
    } else if seq.fps.fract() != 0.0
        && fba::seqio::SeqFormat::from_path(&args.output).ok() == Some(fba::seqio::SeqFormat::Fap)
    {
        crate::terminal::info!(
            "note: {} fps is not a whole number: Xface plays it at {} fps (--fps sets the rate written)",
            seq.fps,
            seq.fps as i32
        );
    }
    write_any(&args.output, &seq).with_context(|| format!("converting {}", args.input.display()))?;
    crate::terminal::info!("wrote {} ({} frames)", args.output.display(), seq.frames.len());
    Ok(())
}

fn plot(args: PlotArgs) -> anyhow::Result<()> {
    crate::exit::check_output_folders([args.output.as_path()])?;
    let (seq, _) = load(&args.file, &args.read)?;
    let faps: Vec<u8> = if args.faps.is_empty() {
        seq.animated()
    } else {
        args.faps.iter().map(|s| parse_fap(s)).collect::<anyhow::Result<_>>()?
    };
    if faps.is_empty() {
        return Err(user(format!(
            "{}: no FAP moves in this stream, so there is nothing to plot",
            args.file.display()
        )));
    }
    for (k, f) in seq.frames.iter().enumerate() {
        if let Some((n, v)) = f.present().find(|(_, v)| !v.is_finite()) {
            return Err(user(format!(
                "{}: frame {k}: FAP {n} is {v}, which cannot be plotted (expected a finite number)",
                args.file.display()
            )));
        }
    }
    let title = args.file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    pipeline::plot::fap_curves(&seq, &title, &faps, &args.output, args.size)
        .map_err(crate::exit::pipeline)?;
    crate::terminal::info!(
        "wrote {} ({} FAPs, {} frames)",
        args.output.display(),
        faps.len(),
        seq.frames.len()
    );
    Ok(())
}

pub fn run(cmd: FapCommand) -> anyhow::Result<()> {
    match cmd {
        FapCommand::Info(a) => info(a),
        FapCommand::Convert(a) => convert(a),
        FapCommand::Plot(a) => plot(a),
    }
}
