//! The FAP engine (`animate`) and the FAP extractor (`recon`) must agree on what a FAP means: a face
//! deformed by one FAP alone, read back by the extractor from its feature points, gives that FAP
//! and no other (ISO/IEC 14496-2 Annex C: a FAP is the displacement of its feature point along its
//! direction, in FAPUs; the lower lip is measured relative to the jaw, [`fba::fap::jaw_carry`]).
//!
//! The player's default engine ([`animate::FapEngine::new`]) has overlapping smooth zones and does
//! not pass this; [`animate::FapEngine::exact_feature_points`] must. The test also prints the
//! default engine's worst cross-talk, for reference.
//!
//! This is the cross-talk matrix `J[h][f]` = FAP `h` read off a face deformed by FAP `f` alone; it
//! should be the identity. Checked on the MediaPipe canonical face (hand binding) and the james
//! scan (automatic binding from its 68 landmarks).

use std::collections::BTreeMap;
use std::path::PathBuf;

use fba::{FapFrame, FeaturePoint};
use nalgebra::Vector3;
use recon::faps::{extract_faps, FeaturePoints3d, NeutralFace, IBUG_TO_FDP, UNOBSERVABLE_FAPS};

fn data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

/// Feature points of `positions` that the extractor reads.
fn feature_points(model: &animate::FaceModel, positions: &[[f32; 3]]) -> FeaturePoints3d {
    let observed: Vec<FeaturePoint> =
        IBUG_TO_FDP.iter().filter(|(p, _)| model.binding.points.contains_key(p)).map(|(p, _)| *p).collect();
    observed
        .into_iter()
        .map(|p| {
            let q = model.binding.points[&p].position(&model.mesh, positions);
            (p, Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64))
        })
        .collect()
}

/// Translational FAPs of the paper's set that the extractor computes and the model can show.
fn faps_under_test(engine: &animate::FapEngine) -> Vec<u8> {
    fba::fap::paper_faps()
        .filter(|d| d.direction().is_some() && !UNOBSERVABLE_FAPS.contains(&d.number))
        .map(|d| d.number)
        .filter(|&n| engine.basis[n as usize].is_some())
        .collect()
}

/// `J[f] = (h, value)` for every FAP `h` read back from the face deformed by `value_of(f)` alone.
fn crosstalk(model: &animate::FaceModel, engine: &animate::FapEngine) -> BTreeMap<u8, (f32, FapFrame)> {
    let neutral_pts = feature_points(model, &model.mesh.positions);
    let neutral = NeutralFace::from_face_frame(neutral_pts).expect("neutral FAPUs");
    let to_camera = recon::pnp::frontal();
    let mut out = BTreeMap::new();
    let mut mesh = Vec::new();
    for f in faps_under_test(engine) {
        // a modest value, within every FAP's range, positive for the unidirectional ones
        let value = 60.0;
        let mut frame = FapFrame::default();
        frame.set(f, value);
        let v = {
            let mut v = [0.0f32; fba::FAP_COUNT + 1];
            v[f as usize] = value;
            v
        };
        engine.deform_values(&v, &mut mesh);
        let observed: FeaturePoints3d =
            feature_points(model, &mesh).into_iter().map(|(k, p)| (k, to_camera * p)).collect();
        let read = extract_faps(&neutral, &observed).expect("extraction");
        out.insert(f, (value, read));
    }
    out
}

/// Largest |J - I| entry per applied FAP, as (applied, read, error in FAP units).
fn worst(j: &BTreeMap<u8, (f32, FapFrame)>) -> Vec<(u8, u8, f32)> {
    let mut rows = Vec::new();
    for (&f, (value, read)) in j {
        let mut worst = (f, f, 0.0f32);
        for h in 3..=fba::FAP_COUNT as u8 {
            // head pose, and eyeballs (read from pupils, which the mesh binds to the eye contour)
            if (48..=50).contains(&h) || (23..=26).contains(&h) {
                continue;
            }
            let Some(x) = read.get(h) else { continue };
            let want = if h == f { *value } else { 0.0 };
            let e = (x - want).abs();
            if e > worst.2 {
                worst = (f, h, e);
            }
        }
        rows.push(worst);
    }
    rows
}

fn check(model: &animate::FaceModel, tolerance: f32) {
    let smooth = worst(&crosstalk(model, &animate::FapEngine::new(model)));
    let (f, h, e) = smooth.iter().fold((0, 0, 0.0f32), |a, b| if b.2 > a.2 { *b } else { a });
    eprintln!("{}: default engine, worst: FAP {f} alone (60) reads FAP {h} off by {e:.1}", model.mesh.name);
    let j = crosstalk(model, &animate::FapEngine::exact_feature_points(model));
    let rows = worst(&j);
    let mut bad = Vec::new();
    for (f, h, e) in &rows {
        eprintln!("{}: FAP {f:2} alone (60) → worst FAP {h:2} off by {e:6.2}", model.mesh.name);
        if *e > tolerance {
            bad.push(format!("FAP {f} → FAP {h} off by {e:.2}"));
        }
    }
    assert!(rows.len() >= 30, "{}: only {} FAPs tested", model.mesh.name, rows.len());
    assert!(bad.is_empty(), "{}: engine and extractor disagree: {}", model.mesh.name, bad.join("; "));
}

#[test]
fn one_fap_in_gives_the_same_fap_out_on_the_canonical_face() {
    let model = animate::FaceModel::canonical(&data()).expect("canonical face");
    check(&model, 0.05);
}

#[test]
fn one_fap_in_gives_the_same_fap_out_on_the_james_scan() {
    let model = animate::FaceModel::james(&data()).expect("james scan");
    check(&model, 0.05);
}
