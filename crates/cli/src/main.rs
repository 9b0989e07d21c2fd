//! `mpeg4face`: video of a face in, MPEG-4 facial animation out.
fn main() {}
