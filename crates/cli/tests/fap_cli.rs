//! The `mpeg4face fap` subcommands as a user runs them: real Xface files in, exit codes and
//! messages checked for bad input.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mpeg4face"))
}

fn xface(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/fap/xface")).join(name)
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run mpeg4face")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn info_json_reports_dialect_frames_and_ranges() {
    let o = run(&["fap", "info", xface("anger.fap").to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 108);
    assert_eq!(v["fps"], 25.0);
    assert!(v["dialect"].as_str().unwrap().contains("MPEG-4"));
    let faps = v["faps"].as_array().unwrap();
    let jaw = faps.iter().find(|f| f["name"] == "open_jaw").unwrap();
    assert!(jaw["max"].as_f64().unwrap() >= jaw["min"].as_f64().unwrap());
}

#[test]
fn convert_round_trips_through_csv_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("joy.csv");
    let json = dir.path().join("joy.json");
    let fap = dir.path().join("joy.fap");
    let src = xface("joy.fap");
    for (i, o) in [(src.as_path(), &csv), (&csv, &json), (&json, &fap)] {
        let out = run(&["fap", "convert", i.to_str().unwrap(), "-o", o.to_str().unwrap()]);
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let a = fba::fapfile::read(&src, Default::default()).unwrap().0;
    let b = fba::fapfile::read(&fap, Default::default()).unwrap().0;
    assert_eq!(a.frames, b.frames);
}

#[test]
fn plot_writes_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("c.png");
    let o = run(&[
        "fap",
        "plot",
        xface("joy.fap").to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--faps",
        "3,open_jaw,48",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (1400, 900));
    // Not a blank canvas: the curves draw coloured pixels.
    let rgb = img.to_rgb8();
    assert!(rgb.pixels().filter(|p| p[0] != p[1] || p[1] != p[2]).count() > 500);
}

#[test]
fn bad_input_exits_1_with_a_message_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.fap");
    std::fs::write(&bad, "2.1 x 25 1\n0 0 1\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["fap".into(), "info".into(), bad.display().to_string()], "broken.fap:2:"),
        (vec!["fap".into(), "info".into(), "/no/such/file.fap".into()], "/no/such/file.fap"),
        (vec!["fap".into(), "info".into(), xface("License.txt").display().to_string()], "extension"),
        (
            vec![
                "fap".into(),
                "plot".into(),
                xface("joy.fap").display().to_string(),
                "-o".into(),
                "/tmp/x.png".into(),
                "--faps".into(),
                "99".into(),
            ],
            "not a FAP",
        ),
        (
            vec![
                "fap".into(),
                "convert".into(),
                xface("joy.fap").display().to_string(),
                "-o".into(),
                dir.path().join("x.doc").display().to_string(),
            ],
            "x.doc",
        ),
    ];
    for (args, want) in cases {
        let o = bin().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing half-written");
}

#[test]
fn lenient_reads_damaged_file_and_warns() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(xface("beg.fap")).unwrap();
    let cut = &text[..text.len() / 2];
    let p = dir.path().join("half.fap");
    std::fs::write(&p, cut).unwrap();
    let strict = run(&["fap", "info", p.to_str().unwrap()]);
    assert_eq!(strict.status.code(), Some(1));
    let o = run(&["fap", "info", p.to_str().unwrap(), "--lenient", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: "), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["frames"].as_u64().unwrap() > 40);
}

#[test]
fn help_explains_the_terms() {
    let o = run(&["--help"]);
    let s = String::from_utf8_lossy(&o.stdout);
    for term in ["FAP ", "FDP", "FAPU", ".fap"] {
        assert!(s.contains(term), "{term}");
    }
}

#[test]
fn outputs_in_a_missing_folder_are_refused_up_front_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let gone = dir.path().join("no-such-folder");
    let joy = xface("joy.fap");
    let joy = joy.to_str().unwrap();
    let out = |name: &str| gone.join(name).to_str().unwrap().to_string();
    let cases: Vec<Vec<String>> = vec![
        vec!["fap".into(), "plot".into(), joy.into(), "-o".into(), out("c.png")],
        vec!["fap".into(), "convert".into(), joy.into(), "-o".into(), out("c.json")],
        vec!["animate".into(), joy.into(), "-o".into(), out("a.mp4")],
        vec!["animate".into(), joy.into(), "--glb".into(), out("a.glb")],
        vec!["animate".into(), joy.into(), "--peak-still".into(), out("p.png")],
        vec!["animate".into(), joy.into(), "--arkit-csv".into(), out("w.csv")],
        vec!["pose".into(), "--expression".into(), "joy".into(), "-o".into(), out("p.png")],
    ];
    for args in cases {
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let o = run(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains("no-such-folder") && e.contains("does not exist"), "{args:?}: {e}");
    }
    assert!(!gone.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
    let o = run(&["animate", joy, "--peak-still", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is a folder"), "{}", stderr(&o));
}

/// Greta's `bin/1-Welcome_1.fap` (isir/greta): from the shared data when it is there, else its 169
/// bytes as published (69 mask flags, the first set, and one value for it).
fn greta_welcome(dir: &std::path::Path) -> PathBuf {
    let shared = xface("").join("../greta/1-Welcome_1.fap");
    if shared.is_file() {
        return shared;
    }
    let flags = format!("1{}", " 0".repeat(68));
    let p = dir.join("1-Welcome_1.fap");
    std::fs::write(&p, format!("2.1 1-Welcome_1.fap 25 1\n{flags} \n0 0 \n")).unwrap();
    p
}

#[test]
fn gretas_welcome_file_reads_as_greta_with_its_viseme() {
    let dir = tempfile::tempdir().unwrap();
    let f = greta_welcome(dir.path());
    assert_eq!(std::fs::metadata(&f).unwrap().len(), 169);
    let o = run(&["fap", "info", f.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["dialect"].as_str().unwrap().starts_with("Greta"), "{v}");
    assert_eq!((v["frames"].as_u64(), v["visemes"].as_u64()), (Some(1), Some(1)), "{v}");
    let o = run(&["fap", "info", f.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("dialect   Greta"), "{}", stderr(&o));
}

#[test]
fn info_flags_a_rate_xface_truncates_and_negative_one_directional_faps() {
    let dir = tempfile::tempdir().unwrap();
    let mask = |set: &[usize]| {
        (1..=68).map(|n| if set.contains(&n) { "1" } else { "0" }).collect::<Vec<_>>().join(" ")
    };
    let p = dir.path().join("ntsc.fap");
    let m = mask(&[3, 4]);
    std::fs::write(&p, format!("2.1 ntsc 29.97003 3\n{m}\n0 10 5\n{m}\n1 -12 -5\n{m}\n2 0 0\n")).unwrap();
    let o = run(&["fap", "info", p.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("Xface plays this at 29 fps"), "{out}");
    let jaw = out.lines().find(|l| l.contains("open_jaw")).unwrap();
    assert!(jaw.contains("1 frames below 0 (one-directional)"), "{jaw}");
    let lip = out.lines().find(|l| l.contains("lower_t_midlip")).unwrap();
    assert!(!lip.contains("below 0"), "FAP 4 is two-way: {lip}");
    let o = run(&["fap", "info", p.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["xface_fps"], 29);
    // Writing offers a whole rate.
    let out = dir.path().join("thirty.fap");
    let o = run(&["fap", "convert", p.to_str().unwrap(), "-o", out.to_str().unwrap(), "--fps", "30"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("2.1 ntsc 30 3\n"), "{text}");
    let o = run(&["fap", "convert", p.to_str().unwrap(), "-o", out.to_str().unwrap(), "--fps", "0"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
}

#[test]
fn an_output_under_a_file_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let afile = dir.path().join("afile");
    std::fs::write(&afile, "x").unwrap();
    let out = afile.join("t.json");
    let o = run(&["fap", "convert", xface("joy.fap").to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("afile is a file, not a folder"), "{}", stderr(&o));
}

#[test]
fn animate_writes_a_glb_with_arkit_named_targets_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let joy = xface("joy.fap");
    let glb = dir.path().join("joy.glb");
    let data = xface("../..");
    let data = data.to_str().unwrap();
    let o = run(&[
        "animate",
        joy.to_str().unwrap(),
        "--data",
        data,
        "--glb",
        glb.to_str().unwrap(),
        "--glb-names",
        "arkit",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> =
        v["glb"]["morph_targets"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    assert!(names.len() >= 52, "{names:?}");
    assert_eq!((names[0], names[17], names[51]), ("eyeBlinkLeft", "jawOpen", "tongueOut"));
    assert!(names[52..].iter().all(|n| n.contains("eyeball")), "{names:?}");
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    // FAP names by default; --glb-names needs --glb
    let o =
        run(&["animate", joy.to_str().unwrap(), "--data", data, "--glb", glb.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["glb"]["morph_targets"].as_array().unwrap().iter().any(|n| n == "open_jaw+"), "{v}");
    let o = run(&["animate", joy.to_str().unwrap(), "--peak-still", "p.png", "--glb-names", "arkit"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
}
