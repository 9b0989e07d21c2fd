//! What the binary says about itself: shell completions that bash completes with, manual pages that
//! groff typesets, and `--quiet`, which keeps a command's stderr to warnings and errors.

mod common;
use common::{mpeg4face, stderr};

use std::path::Path;
use std::process::Command;

fn sample() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../samples/xface-joy.fap").to_string()
}

/// The bash script, loaded into a real bash, completes subcommands and their options.
#[test]
fn bash_completes_subcommands_and_options() {
    let o = mpeg4face(&["completions", "bash"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("mpeg4face.bash");
    std::fs::write(&script, &o.stdout).unwrap();
    let complete = |words: &str| {
        let cmd = format!(
            "source {}; COMP_WORDS=({words}); COMP_CWORD=$((${{#COMP_WORDS[@]}} - 1)); \
             COMP_LINE=\"{words}\"; COMP_POINT=${{#COMP_LINE}}; _mpeg4face mpeg4face \"${{COMP_WORDS[-1]}}\" \
             \"${{COMP_WORDS[-2]}}\"; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
            script.display()
        );
        let o = Command::new("bash").arg("-c").arg(cmd).output().expect("running bash");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).lines().map(str::to_string).collect::<Vec<_>>()
    };
    let subs = complete("mpeg4face tr");
    assert!(subs.contains(&"track".to_string()) && subs.contains(&"train-mapper".to_string()), "{subs:?}");
    assert!(!subs.contains(&"run".to_string()), "{subs:?}");
    let opts = complete("mpeg4face track --land");
    assert_eq!(opts, ["--landmarker"], "{opts:?}");
    let o = mpeg4face(&["completions", "zsh"]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("#compdef mpeg4face"));
    let o = mpeg4face(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(1), "an unknown shell is a usage error");
}

/// `man -o DIR` writes the main page and one per subcommand; groff typesets each with its name
/// and options, and the main page on stdout is the same as the one in the folder.
#[test]
fn manual_pages_typeset_with_their_options() {
    let dir = tempfile::tempdir().unwrap();
    let o = mpeg4face(&["man", "-o", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pages: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    for want in ["mpeg4face.1", "mpeg4face-run.1", "mpeg4face-track.1", "mpeg4face-man.1"] {
        assert!(pages.contains(&want.to_string()), "{want} missing from {pages:?}");
    }
    assert!(pages.len() > 20, "{pages:?}");
    common::no_temp_files(dir.path());
    let stdout = mpeg4face(&["man"]);
    assert_eq!(stdout.stdout, std::fs::read(dir.path().join("mpeg4face.1")).unwrap());
    if Command::new("groff").arg("--version").output().is_err() {
        assert!(std::env::var_os("MPEG4FACE_REQUIRE_VIEWERS").is_none(), "groff is missing");
        eprintln!("skipped: groff is not installed (scripts/install-deps.sh installs groff-base)");
        return;
    }
    let typeset = |p: &Path| {
        let o = Command::new("groff").args(["-k", "-man", "-Tutf8", "-P-cbou"]).arg(p).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let run = typeset(&dir.path().join("mpeg4face-run.1"));
    assert!(run.contains("NAME") && run.contains("mpeg4face-run"), "{run}");
    assert!(run.contains("--landmarker") && run.contains("--quiet"), "{run}");
    // the UTF-8 of the help texts reaches the page (preconv, as man runs it)
    assert!(run.contains("§III-E"), "{run}");
}

/// `--quiet` leaves stderr empty on success, where the same command otherwise says what it wrote;
/// a warning still prints.
#[test]
fn quiet_keeps_only_warnings_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("joy.json");
    let (input, output) = (sample(), out.to_str().unwrap().to_string());
    let loud = mpeg4face(&["fap", "convert", &input, "-o", &output]);
    assert!(loud.status.success() && stderr(&loud).contains("wrote"), "{}", stderr(&loud));
    let quiet = mpeg4face(&["fap", "convert", &input, "-o", &output, "--quiet"]);
    assert!(quiet.status.success());
    assert_eq!(stderr(&quiet), "");
    // a damaged frame read leniently is still a warning
    let text = std::fs::read_to_string(&input).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let damaged = format!("{} abc", lines[4]);
    lines[4] = &damaged;
    let bad = dir.path().join("bad.fap");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let o = mpeg4face(&["-q", "fap", "convert", bad.to_str().unwrap(), "-o", &output, "--lenient"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("warning:"), "{}", stderr(&o));
}
