//! What a run did, as `summary.json` holds it: the input, how many frames had a face, which FAP
//! path and decoder, the time and rate of every stage, the files written and the warnings.

use std::collections::BTreeMap;

use serde::Serialize;

/// Time and rate of one stage.
#[derive(Serialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTime {
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Frames processed.
    pub frames: usize,
    /// Frames per second (0 when no time passed).
    pub fps: f64,
}

impl StageTime {
    /// The time of `frames` frames in `seconds`.
    pub fn new(seconds: f64, frames: usize) -> StageTime {
        StageTime { seconds, frames, fps: if seconds > 0.0 { frames as f64 / seconds } else { 0.0 } }
    }
}

/// The summary of one run of [`crate::Pipeline::run`] (written as `summary.json`).
#[derive(Serialize, Clone, Debug)]
pub struct Summary {
    /// The input video.
    pub video: String,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frame rate.
    pub fps: f64,
    /// Frames decoded.
    pub frames: usize,
    /// Frames with a face.
    pub tracked_frames: usize,
    /// Runs of frames without a face, `[first, last]` inclusive.
    pub untracked: Vec<[usize; 2]>,
    /// The tracker's method and model.
    pub tracker: String,
    /// Which FAP path made the FAPs ([`crate::FapPath::describe`]).
    pub fap_path: String,
    /// The decoder's name.
    pub decoder: String,
    /// The frame taken as the neutral face.
    pub neutral_frame: usize,
    /// The face model's name.
    pub model: String,
    /// Time and rate of every stage run, by [`crate::Stage::name`].
    pub stages: BTreeMap<String, StageTime>,
    /// The files written, in order (`summary.json` itself not included).
    pub outputs: Vec<String>,
    /// Things the user should know: decoding problems, files that could not be written.
    pub warnings: Vec<String>,
    /// How the source's expressions reached the avatar ([`mod@crate::transfer`]), when `avatar.json`
    /// was made.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transfer: Option<crate::transfer::TransferReport>,
    /// How the filmed person's own face was made, with `model = "self"`
    /// ([`mod@crate::self_model`]); absent otherwise (and when the clip could not give one: the
    /// warnings say why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub self_model: Option<crate::self_model::SelfReport>,
}
