//! Real FAP streams written by another player (Xface 1.0, FBK-irst): every file reads, every file
//! writes back to text that reads to the same sequence, and damaged copies fail with line numbers.

use std::path::PathBuf;

use fba::fapfile::{self, Dialect, ReadOptions};
use fba::seqio;

fn xface_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/fap/xface"))
}

fn xface_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(xface_dir())
        .expect("shared data must sit beside the repository")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fap"))
        .collect();
    v.sort();
    v
}

#[test]
fn all_eight_xface_files_read_and_round_trip() {
    let files = xface_files();
    assert_eq!(files.len(), 8, "{files:?}");
    for path in files {
        let (seq, report) = fapfile::read(&path, ReadOptions::default()).unwrap();
        assert_eq!(report.dialect, Dialect::Mpeg4);
        assert_eq!(seq.fps, 25.0);
        assert!((107..=108).contains(&seq.frames.len()), "{}", path.display());
        assert_eq!(seq.frames.len(), report.header_frames);
        assert!(report.renumbered.is_empty());
        assert!(seq.animated().len() > 20, "{}: {:?}", path.display(), seq.animated());
        let text = fapfile::to_string(&seq, Dialect::Mpeg4).unwrap();
        let (back, _) = fapfile::parse(&text, ReadOptions::default()).unwrap();
        assert_eq!(back, seq, "{}", path.display());
        // And through the other forms.
        assert_eq!(seqio::from_json(&seqio::to_json(&seq)).unwrap(), seq);
        assert_eq!(seqio::from_csv(&seqio::to_csv(&seq)).unwrap(), seq);
    }
}

#[test]
fn joy_smiles_and_anger_frowns() {
    let (joy, _) = fapfile::read(&xface_dir().join("joy.fap"), ReadOptions::default()).unwrap();
    // stretch_l_cornerlip_o (53) and raise_l_cornerlip_o (59) go positive: a smile.
    assert!(joy.range_of(53).unwrap().1 > 0.0);
    assert!(joy.range_of(59).unwrap().1 > 0.0);
    let (anger, _) = fapfile::read(&xface_dir().join("anger.fap"), ReadOptions::default()).unwrap();
    // squeeze_l_eyebrow (37) pulls the inner brows together in anger.
    let (lo, hi) = anger.range_of(37).unwrap_or((0.0, 0.0));
    let (blo, bhi) = anger.range_of(31).unwrap_or((0.0, 0.0));
    assert!(hi > 0.0 || lo < 0.0 || blo < 0.0 || bhi > 0.0, "anger moves the brows");
}

#[test]
fn damaged_copies_fail_with_line_numbers_and_lenient_keeps_good_frames() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(xface_dir().join("joy.fap")).unwrap();
    let lines: Vec<&str> = text.split("\r\n").collect();

    // Truncated in the middle of frame 50's value line.
    let cut: String = lines[..102].join("\r\n") + "\r\n" + &lines[102][..10];
    let p = dir.path().join("truncated.fap");
    std::fs::write(&p, &cut).unwrap();
    let e = fapfile::read(&p, ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("truncated.fap:103:"), "{e}");
    let (seq, rep) = fapfile::read(&p, ReadOptions { lenient: true }).unwrap();
    assert_eq!(seq.frames.len(), 50);
    assert_eq!(rep.problems.len(), 2, "{:?}", rep.problems);

    // A non-number in frame 10.
    let mut bad: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    bad[22] = bad[22].replacen(" 0 ", " x ", 1);
    let p = dir.path().join("nan.fap");
    std::fs::write(&p, bad.join("\r\n")).unwrap();
    let e = fapfile::read(&p, ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("nan.fap:23:") && e.contains("\"x\""), "{e}");

    // Header lying about the frame count.
    let lying = text.replacen(" 25 108", " 25 200", 1);
    let p = dir.path().join("lying.fap");
    std::fs::write(&p, lying).unwrap();
    let e = fapfile::read(&p, ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("promises 200 frames") && e.contains("holds 108"), "{e}");

    // Not a text file.
    let p = dir.path().join("binary.fap");
    std::fs::write(&p, [0xff, 0xfe, 0x00, 0x81]).unwrap();
    let e = fapfile::read(&p, ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("binary.fap") && e.contains("UTF-8"), "{e}");

    // Missing file.
    let e = fapfile::read(&dir.path().join("none.fap"), ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("none.fap"), "{e}");
}

#[test]
fn write_any_is_atomic_and_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let (seq, _) = fapfile::read(&xface_dir().join("fear.fap"), ReadOptions::default()).unwrap();
    for ext in ["fap", "json", "csv"] {
        let p = dir.path().join(format!("fear.{ext}"));
        seqio::write_any(&p, &seq).unwrap();
        let (back, _) = seqio::read_any(&p, ReadOptions::default()).unwrap();
        assert_eq!(back.frames, seq.frames, "{ext}");
    }
    assert!(seqio::write_any(&dir.path().join("fear.txt"), &seq).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3, "no temp files left behind");
}
