//! `mpeg4face train-asm DIR -o asm.json`: learns the enhanced ASM (paper §III-C, `track::asm`) — shape
//! PCA plus per-point grey-level / edge profile models on an image pyramid — from `.pts` annotations.

use std::path::PathBuf;

use clap::Args;
use track::asm::{AsmModel, Split};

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
    #[arg(long, default_value_t = 3)]
    pub levels: usize,
    /// Profile half-length (profiles have 2k+1 samples).
    #[arg(long, default_value_t = 8)]
    pub half_length: usize,
}

pub fn run_train(a: &TrainAsmArgs) -> anyhow::Result<()> {
    if !(1..=5).contains(&a.levels) {
        return Err(user(format!("--levels {}: expected 1 to 5", a.levels)));
    }
    let split = if a.holdout == 0 { Split::All } else { Split::Training(a.holdout) };
    let m = AsmModel::train_from_dir(&a.dir, split, a.modes, a.levels, a.half_length).map_err(user)?;
    track::io::write_atomic(&a.output, m.to_json().as_bytes()).map_err(user)?;
    eprintln!(
        "{}: {} faces, {} shape modes ({:.2}% of the variance), {} levels, profiles of {} samples",
        a.output.display(),
        m.samples,
        m.shape.n_modes(),
        100.0 * m.shape.explained_variance,
        m.levels(),
        2 * m.half_length + 1
    );
    Ok(())
}
