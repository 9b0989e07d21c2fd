//! What the CLI integration tests share: where the real data is, running the built binary on it, and
//! the checks every command's outputs get. Each test file compiles this module on its own and uses
//! part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `../shared/data` beside the repository (read-only).
pub fn data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

/// Runs `mpeg4face ARGS` with the shared data folder, to completion.
pub fn mpeg4face(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mpeg4face"))
        .args(args)
        .env("MPEG4FACE_DATA", data())
        .output()
        .expect("running mpeg4face")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Whether dlib's landmark model (Debian `libdlib-data`) is installed; says so when it is not.
pub fn have_dlib_model() -> bool {
    let ok = Path::new("/usr/share/dlib/shape_predictor_68_face_landmarks.dat").exists();
    if !ok {
        eprintln!("skipped: dlib's model is missing (scripts/install-deps.sh installs libdlib-data)");
    }
    ok
}

/// No temporary or hidden file left in `dir` (outputs are written atomically).
pub fn no_temp_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.ends_with(".tmp") && !name.starts_with('.'), "left behind: {name}");
    }
}
