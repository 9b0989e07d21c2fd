//! `mpeg4face train-asm DIR -o asm.json`: learns the enhanced ASM (paper §III-C, `track::asm`) — shape
//! PCA plus per-point grey-level / edge profile models on an image pyramid — from `.pts` annotations.

use std::path::PathBuf;

use clap::Args;
use track::asm::{AsmModel, AsmSearch, Split};

use crate::exit::user;

#[derive(Args)]
pub struct TrainAsmArgs {
    /// Folder of images with iBUG 68-point `.pts` files (e.g. LFPW train).
    pub dir: PathBuf,
    /// Output model JSON.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Hold out every K-th image (index multiple of K, name order) for `eval-landmarks --holdout K`;
    /// 0 trains on all.
    #[arg(long, default_value_t = 4)]
    pub holdout: usize,
    /// Principal shape modes.
    #[arg(long, default_value_t = 24)]
    pub modes: usize,
    /// Pyramid levels.
    #[arg(long, default_value_t = 2)]
    pub levels: usize,
    /// Profile half-length (profiles have 2k+1 samples).
    #[arg(long, default_value_t = 5)]
    pub half_length: usize,
    /// Half-side r of the inner points' 2-D profiles (patches of (2r+1)² gradients); 0: 1-D
    /// profiles along the normal for every point.
    #[arg(long, default_value_t = 5)]
    pub patch_half: usize,
    /// Search: offsets tried either side of each point along its normal, pyramid-level pixels.
    #[arg(long, default_value_t = 2)]
    pub range: usize,
    /// Search: iterations per pyramid level.
    #[arg(long, default_value_t = 10)]
    pub iterations: usize,
    /// Search: shape coefficients clamped to ± this many standard deviations.
    #[arg(long, default_value_t = 3.0)]
    pub clamp_sd: f64,
    /// Search: iterations at the coarsest level that fit the pose alone.
    #[arg(long, default_value_t = 0)]
    pub pose_iterations: usize,
    /// Search: shape modes used above the finest level (0: all).
    #[arg(long, default_value_t = 0)]
    pub coarse_modes: usize,
    /// Search: shifts (± level pixels) of the global pose search on the coarsest level; 0: off.
    #[arg(long, default_value_t = 6)]
    pub pose_search: usize,
    /// Search: weight of the contour points in the shape fit (inner points 1), in (0, 1].
    #[arg(long, default_value_t = 0.2)]
    pub contour_weight: f64,
    /// After training, print where the error comes from on the held-out images (per start, pyramid
    /// level, iteration and face region; the coarse organs' errors).
    #[arg(long)]
    pub report: bool,
    /// With --report: at most this many held-out images.
    #[arg(long)]
    pub report_limit: Option<usize>,
}

pub fn run_train(a: &TrainAsmArgs) -> anyhow::Result<()> {
    if a.patch_half > 6 {
        return Err(user(format!("--patch-half {}: expected 0 to 6", a.patch_half)));
    }
    if !(1..=5).contains(&a.levels) {
        return Err(user(format!("--levels {}: expected 1 to 5", a.levels)));
    }
    let split = if a.holdout == 0 { Split::All } else { Split::Training(a.holdout) };
    let mut m = AsmModel::train_from_dir(&a.dir, split, a.modes, a.levels, a.half_length, a.patch_half)
        .map_err(user)?;
    m.search = AsmSearch {
        range: a.range,
        iterations: a.iterations,
        clamp_sd: a.clamp_sd,
        pose_iterations: a.pose_iterations,
        coarse_modes: a.coarse_modes,
        pose_search: a.pose_search,
        contour_weight: a.contour_weight,
    };
    m.validate().map_err(user)?;
    track::io::write_atomic(&a.output, m.to_json().as_bytes()).map_err(user)?;
    crate::terminal::info!(
        "{}: {} faces, {} shape modes ({:.2}% of the variance), {} levels, profiles of {} samples",
        a.output.display(),
        m.samples,
        m.shape.n_modes(),
        100.0 * m.shape.explained_variance,
        m.levels(),
        2 * m.half_length + 1
    );
    if a.report {
        let held = if a.holdout == 0 { Split::All } else { Split::HeldOut(a.holdout) };
        let text = track::diagnose::report(&m, &a.dir, held, a.report_limit).map_err(user)?;
        println!("{text}");
    }
    Ok(())
}
