//! `mpeg4face eval-landmarks` on real human annotations (LFPW train, a subset to keep CI fast).

use std::path::PathBuf;
use std::process::Command;

fn lfpw() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/landmarks/lfpw-train"))
}

#[test]
fn eval_landmarks_scores_the_automatic_pipeline() {
    if !std::path::Path::new("/usr/share/dlib/shape_predictor_68_face_landmarks.dat").exists() {
        eprintln!("skipped: dlib's model is missing (apt-get install libdlib-data; scripts/install-deps.sh does it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("ced.png");
    let o = Command::new(env!("CARGO_BIN_EXE_mpeg4face"))
        .args([
            "eval-landmarks",
            lfpw().to_str().unwrap(),
            "--limit",
            "12",
            "--json",
            "--plot",
            png.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "images",
        "detected",
        "nme68_mean_pct",
        "nme68_median_pct",
        "nme51_mean_pct",
        "failure_rate_8pct",
        "mean_px",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["images"], 12);
    assert!(v["detected"].as_u64().unwrap() >= 11);
    let nme = v["nme68_mean_pct"].as_f64().unwrap();
    assert!(nme > 0.5 && nme < 5.0, "NME68 {nme}% is outside what dlib's model gives on LFPW");
    assert!(image::open(&png).is_ok());
}

#[test]
fn eval_landmarks_on_a_folder_without_annotations_is_a_user_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mpeg4face"))
        .args(["eval-landmarks", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
}
