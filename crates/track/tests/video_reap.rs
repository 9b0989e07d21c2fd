//! The ffmpeg children of a reader and a writer are gone (killed and reaped, no zombies) once they are
//! dropped mid-stream. Its own test binary, so no other test's children are counted.

use std::path::PathBuf;

use track::video::{VideoReader, VideoWriter};

/// Children of this process whose command is ffmpeg or ffprobe (any state, zombies included).
fn ffmpeg_children() -> Vec<String> {
    let me = std::process::id().to_string();
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid ...
        let Some(close) = stat.rfind(')') else { continue };
        let comm = &stat[stat.find('(').unwrap_or(0) + 1..close];
        let fields: Vec<&str> = stat[close + 1..].split_whitespace().collect();
        if fields.get(1) == Some(&me.as_str()) && comm.starts_with("ff") {
            out.push(format!("{comm} state {}", fields[0]));
        }
    }
    out
}

#[test]
fn dropped_reader_and_writer_leave_no_child_processes() {
    let clip =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/video/liveportrait/d0.mp4"));
    let mut r = VideoReader::open(&clip).unwrap();
    let f = r.next().unwrap().unwrap();
    assert!(!ffmpeg_children().is_empty(), "the decoder runs while frames are read");
    drop(r);
    assert!(ffmpeg_children().is_empty(), "{:?}", ffmpeg_children());

    let dir = tempfile::tempdir().unwrap();
    let mut w =
        VideoWriter::create(dir.path().join("x.mp4"), f.image.width(), f.image.height(), 25.0).unwrap();
    w.write(&f.image).unwrap();
    assert!(!ffmpeg_children().is_empty());
    drop(w);
    assert!(ffmpeg_children().is_empty(), "{:?}", ffmpeg_children());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no partial file left");
}
