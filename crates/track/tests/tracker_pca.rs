//! The committed shape PCA (crates/track/models/shape_pca_lfpw68.json) is what training on LFPW train
//! gives. Regenerate it with `mpeg4face train-shape-pca ../shared/data/landmarks/lfpw-train -o
//! crates/track/models/shape_pca_lfpw68.json` (or the ignored test below).

use std::path::PathBuf;

use track::tracker::ShapePca;

fn lfpw_train() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/landmarks/lfpw-train"))
}

fn model_path() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/models/shape_pca_lfpw68.json"))
}

#[test]
fn committed_model_is_the_lfpw_train_fit() {
    let committed = ShapePca::default_model().unwrap();
    let fresh = ShapePca::train_from_dir(&lfpw_train(), committed.n_modes()).unwrap();
    assert_eq!(fresh.samples, committed.samples);
    for (a, b) in fresh.mean.iter().zip(&committed.mean) {
        assert!((a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5);
    }
    for (a, b) in fresh.eigenvalues.iter().zip(&committed.eigenvalues) {
        assert!((a - b).abs() < 1e-6 * b.max(1e-3), "{a} vs {b}");
    }
    // Modes are defined up to sign.
    for (a, b) in fresh.modes.iter().zip(&committed.modes) {
        let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        assert!(dot.abs() > 1.0 - 1e-6, "{dot}");
    }
    // The kept modes describe nearly all of the variation of real faces.
    assert!(committed.explained_variance > 0.9, "{}", committed.explained_variance);
    // A training face projects with a small residual and a typical Mahalanobis distance.
    let pts = track::io::read_landmarks68(&lfpw_train().join("image_0001.pts")).unwrap();
    let p = committed.project(&pts.points).unwrap();
    assert!(p.residual < 0.05, "{}", p.residual);
    assert!(committed.mahalanobis2(&p.b) < 4.0 * committed.n_modes() as f64);
}

#[test]
fn training_refuses_an_empty_folder() {
    let dir = tempfile::tempdir().unwrap();
    let e = ShapePca::train_from_dir(dir.path(), 20).unwrap_err().to_string();
    assert!(e.contains("no .pts"), "{e}");
}

#[test]
#[ignore = "writes crates/track/models/shape_pca_lfpw68.json"]
fn write_committed_model() {
    let m = ShapePca::train_from_dir(&lfpw_train(), 20).unwrap();
    track::io::write_atomic(&model_path(), m.to_json().as_bytes()).unwrap();
    eprintln!("{} samples, {:.4} explained", m.samples, m.explained_variance);
}
