//! Files in and out of the tracker (paper §III): landmark point files ([`points`]: iBUG `.pts`,
//! menpo `.ljson`, JSON, CSV, the landmark-sequence CSV) and the track file ([`track_file`]: a whole
//! tracked video, read by [`read_track`]).

pub mod points;
pub mod track_file;

pub use points::*;
pub use track_file::{
    parse_track, read_track, write_track, IrisDetail, Track, TrackFrame, DEFAULT_FPS, MESH_TRACK_POINTS,
    TRACK_FORMAT, TRACK_FORMAT_VERSION,
};
