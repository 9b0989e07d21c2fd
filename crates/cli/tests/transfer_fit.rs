//! Expression transfer of `run --fit` on the 12 shared LivePortrait clips (the figures of
//! docs/BENCHMARKS.md, "Expression transfer on the LivePortrait clips"): how many clip × measure
//! cells of the five target measures meet r ≥ 0.9 and amplitude 0.8–1.25, and how many source eye
//! closures reach the avatar's lids. A long measurement: `#[ignore]`, run by `scripts/measure.sh
//! transfer_fit`.

mod common;
use common::{data, mpeg4face, stderr};

const TARGET_MEASURES: [&str; 5] = ["mouth_open", "mouth_width", "smile", "brow_inner", "brow_outer"];
/// Published: 42 of 60 cells, 47 of 140 closures (2026-12-20).
const PUBLISHED_CELLS: usize = 42;
const PUBLISHED_BLINKS: usize = 47;

fn verdict(ok: bool) -> &'static str {
    if ok {
        "ok"
    } else {
        "REGRESSED"
    }
}

#[test]
#[ignore = "runs the fit on 12 clips (a few minutes); scripts/measure.sh transfer_fit"]
fn measure_fit_transfer_on_liveportrait() {
    if !common::have_dlib_model() {
        return;
    }
    let mut clips: Vec<_> = std::fs::read_dir(data().join("video/liveportrait"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mp4"))
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('d')))
        .collect();
    clips.sort();
    assert_eq!(clips.len(), 12, "{clips:?}");
    let dir = tempfile::tempdir().unwrap();
    let (mut cells, mut total, mut reached, mut events) = (0, 0, 0, 0);
    for clip in &clips {
        let out = dir.path().join(clip.file_stem().unwrap());
        let o =
            mpeg4face(&["run", clip.to_str().unwrap(), "-o", out.to_str().unwrap(), "--no-video", "--fit"]);
        assert!(o.status.success(), "{}: {}", clip.display(), stderr(&o));
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let t = &s["transfer"];
        for m in t["measures"].as_array().unwrap() {
            if TARGET_MEASURES.contains(&m["measure"].as_str().unwrap()) {
                total += 1;
                let (r, a) = (m["r"].as_f64().unwrap(), m["amplitude"].as_f64().unwrap());
                cells += usize::from(r >= 0.9 && (0.8..=1.25).contains(&a));
            }
        }
        reached += t["blinks"]["reached"].as_u64().unwrap() as usize;
        events += t["blinks"]["events"].as_u64().unwrap() as usize;
    }
    // loose bounds: two thirds of the published figures
    let (least_cells, least_blinks) = (PUBLISHED_CELLS * 2 / 3, PUBLISHED_BLINKS * 2 / 3);
    println!(
        "FIGURE\ttransfer --fit: target cells (r ≥ 0.9, amplitude 0.8–1.25)\t{cells}/{total}\t{PUBLISHED_CELLS}\t>= {least_cells}\t{}",
        verdict(cells >= least_cells)
    );
    println!(
        "FIGURE\ttransfer --fit: source eye closures reaching the avatar\t{reached}/{events}\t{PUBLISHED_BLINKS}\t>= {least_blinks}\t{}",
        verdict(reached >= least_blinks)
    );
    assert_eq!(total, 60);
    assert!(cells >= least_cells, "{cells} of {total} cells");
    assert!(reached >= least_blinks, "{reached} of {events} closures");
}
