//! Learning (paper §IV): 3-D FAPs from 2-D landmarks when the camera is unknown.
//!
//! ISODATA clusters the FAP set Ψ into facial states ([`isodata`]); a hidden Markov model with one
//! Gaussian over FAP space per state is trained by EM ([`hmm`]); a multilayer perceptron per state,
//! trained by Levenberg–Marquardt, scores 2-D features against each state ([`mlp`]); Viterbi combines
//! both over a whole sequence ([`mapper`]). [`apply::TrackMapper`] is the versioned, shippable form
//! the rest of the system calls (landmark track in, FAPs out); [`corpus`] builds the synthetic
//! training and evaluation data and trains it.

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
