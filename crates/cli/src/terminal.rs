//! What the CLI prints on stderr: the pipeline's progress (one indicatif bar or spinner per stage),
//! notices as they arise, and the lines a run ends with; `--quiet` keeps only warnings and errors.

use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pipeline::{Notice, Progress, Stage};

static QUIET: AtomicBool = AtomicBool::new(false);

/// `--quiet`: no progress bars, notes or summaries on stderr; warnings and errors still print.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given.
pub fn is_quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// `eprintln!` for what a command reports on success (what it wrote, how fast): nothing with
/// `--quiet`.
macro_rules! info {
    ($($arg:tt)*) => {
        if !$crate::terminal::is_quiet() {
            eprintln!($($arg)*);
        }
    };
}
pub(crate) use info;

/// `b`, drawn nowhere with `--quiet`.
pub fn quieted(b: ProgressBar) -> ProgressBar {
    if is_quiet() {
        b.set_draw_target(ProgressDrawTarget::hidden());
    }
    b
}

/// A bar of `len` steps, or a spinner when the length is unknown, labelled `prefix`.
pub fn bar(len: Option<usize>, prefix: &str) -> ProgressBar {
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
    b.set_prefix(prefix.to_string());
    quieted(b)
}

/// Progress bars on stderr for [`pipeline::Pipeline::run`].
#[derive(Default)]
pub struct Bars {
    current: Option<ProgressBar>,
}

impl Progress for Bars {
    fn start(&mut self, stage: Stage, frames: Option<usize>) {
        let b = bar(frames, &format!("{}/4 {}", stage.number(), stage.name()));
        if frames.is_none() {
            b.enable_steady_tick(std::time::Duration::from_millis(120));
        }
        self.current = Some(b);
    }

    fn frame(&mut self) {
        if let Some(b) = &self.current {
            b.inc(1);
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.current.take() {
            b.finish_and_clear();
        }
    }

    fn notice(&mut self, notice: &Notice) {
        if is_quiet() && matches!(notice, Notice::Note(_)) {
            return;
        }
        match &self.current {
            Some(b) => b.suspend(|| eprintln!("{notice}")),
            None => eprintln!("{notice}"),
        }
    }
}

/// Print notices on stderr.
pub fn print_notices(notices: &[Notice]) {
    for n in notices.iter().filter(|n| !(is_quiet() && matches!(n, Notice::Note(_)))) {
        eprintln!("{n}");
    }
}

/// The few lines `run` prints when done.
pub fn print_summary(summary: &pipeline::Summary, out: &std::path::Path) {
    info!(
        "{}: {} of {} frames tracked; FAPs by {}; neutral frame {}",
        summary.video, summary.tracked_frames, summary.frames, summary.fap_path, summary.neutral_frame
    );
    for (stage, s) in &summary.stages {
        info!("  {stage:7} {:7.2} s  {:8.1} fps", s.seconds, s.fps);
    }
    info!("wrote {} files to {} (see summary.json)", summary.outputs.len() + 1, out.display());
}
