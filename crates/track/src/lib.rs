//! Tracking (paper §III): video in, 68 iBUG landmarks and two iris centres per frame out.

pub mod landmarks;

pub use landmarks::{FaceBox, Irises, Landmarks68, Point2};
