//! Learning (paper §IV): 3-D FAPs from 2-D landmarks when the camera is unknown.
//!
//! ISODATA clusters the FAP set Ψ into facial states ([`isodata`]); a hidden Markov model with one
//! Gaussian over FAP space per state is trained by EM ([`hmm`]); a multilayer perceptron per state,
//! trained by Levenberg–Marquardt, scores 2-D features against each state ([`mlp`]); Viterbi combines
//! both over a whole sequence.

pub mod dataset;
pub mod features;
pub mod hmm;
pub mod isodata;
pub mod mapper;
pub mod mlp;
pub mod synth;
