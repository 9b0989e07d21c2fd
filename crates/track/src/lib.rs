//! Tracking (paper §III): video in, 68 iBUG landmarks and two iris centres per frame out.
