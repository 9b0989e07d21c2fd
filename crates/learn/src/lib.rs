//! Learning (paper §IV): 3-D FAPs from 2-D landmarks when the camera is unknown.
//!
//! ISODATA clusters the FAP set Ψ into facial states ([`isodata`]); a hidden Markov model with one
//! Gaussian over FAP space per state is trained by EM ([`hmm`]); a multilayer perceptron per state,
//! trained by Levenberg–Marquardt, scores 2-D features against each state ([`mlp`]); Viterbi combines
//! both over a whole sequence ([`mapper`]). [`apply::TrackMapper`] is the versioned, shippable form
//! the rest of the system calls (landmark track in, FAPs out); [`corpus`] builds the synthetic
//! training and evaluation data and trains it.
//!
//! The built-in model (`models/track-mapper.json`, format 3, [`TrackMapper::builtin`]) is
//! reproduced by
//! ```text
//! mpeg4face synth -o /tmp/lc3 --sequences 30 --seed 1 --xface 2
//! mpeg4face train-mapper /tmp/lc3 -o crates/learn/models/track-mapper.json
//! ```
//! (30 synthetic 12-s performances and the 8 Xface streams twice, cycling over the ARKit, james and
//! MediaPipe-canonical faces with ±10 % shape scaling, random cameras up to ±30° yaw / ±18° pitch,
//! landmark noise σ = 1.25 % of the outer-eye-corner distance; every 5th recording held out to pick
//! the decoder, smoothing, ridge λ per FAP and per-FAP gains on squared error). Add `--test DIR`
//! (a corpus from `synth --seed 2`) for figures no choice has seen, `--exclude-subject S` for
//! leave-one-subject-out. See `README.md` for what it measures and why err/true replaced nMAE.

pub mod apply;
pub mod corpus;
pub mod dataset;
pub mod error;
pub mod features;
pub mod hmm;
pub mod isodata;
pub mod mapper;
pub mod mlp;
pub mod synth;

pub use apply::{Mapped, TrackMapper};
pub use error::LearnError;
