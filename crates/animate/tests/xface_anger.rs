//! The real Xface anger stream (`fap/xface/anger.fap`: inner brows −70 ENS, mid brows −35 ENS,
//! squeeze 70 ES from frame 12 to 92) must frown on the default engine: the inner brows (FDP 4.1,
//! 4.2) come down and together by what the standard says, and the skin between them bunches up
//! (the fold of `deform::fold`) instead of merely sliding — measured on the deformed mesh of the
//! MediaPipe canonical face and of the james scan, in ES0 (≈ 65 mm on an adult face).

use std::path::PathBuf;

use animate::{FaceModel, FapEngine};
use fba::fp;

fn data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

/// Anger's peak expression frame, with head and eyeball rotations removed.
fn anger_peak() -> fba::FapFrame {
    let (seq, _) =
        fba::fapfile::read(&data().join("fap/xface/anger.fap"), fba::ReadOptions { lenient: true })
            .expect("anger.fap");
    let mut f = animate::player::held_frames(&seq)[40].clone();
    assert_eq!(f.get(31), Some(-70.0), "frame 40 of anger.fap is its full frown");
    assert_eq!(f.get(37), Some(70.0));
    for n in [23u8, 24, 25, 26, 48, 49, 50] {
        f.set(n, 0.0);
    }
    f
}

fn check(model: &FaceModel) {
    let engine = FapEngine::new(model);
    let mut pos = vec![];
    let warnings = engine.deform(&anger_peak(), &mut pos);
    assert!(warnings.is_empty(), "{warnings:?}");
    let es0 = model.fapu.es * 1024.0;
    let at = |f, q: &[[f32; 3]]| model.binding.points[&f].position(&model.mesh, q);
    let neutral = &model.mesh.positions;
    let name = &model.mesh.name;
    let (l0, r0, l1, r1) =
        (at(fp(4, 1), neutral), at(fp(4, 2), neutral), at(fp(4, 1), &pos), at(fp(4, 2), &pos));

    // the standard's motion of the inner brows: 70 ENS down (ENS0 ≈ 0.7 ES0), 70 ES inwards each
    for (p0, p1, side) in [(l0, l1, "left"), (r0, r1, "right")] {
        let down = (p0[1] - p1[1]) / es0;
        assert!(down > 0.04, "{name}: {side} inner brow down by only {down:.3} ES0");
    }
    let closer = ((l0[0] - r0[0]) - (l1[0] - r1[0])) / es0;
    assert!(closer > 0.12, "{name}: inner brows closer by only {closer:.3} ES0");

    // the glabella (the skin within 0.1 ES0 of the midpoint between the inner brows) bunches
    // forwards: the fold puts it about 0.04 ES0 ≈ 2.5 mm out; a sliding-only field leaves it flat
    let mid = [0, 1, 2].map(|k| 0.5 * (l0[k] + r0[k]));
    let near: Vec<usize> = (0..model.skin_vertices)
        .filter(|&v| {
            let d = [0, 1, 2].map(|k| neutral[v][k] - mid[k]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < 0.1 * es0
        })
        .collect();
    assert!(!near.is_empty(), "{name}: no vertex near the glabella");
    let forward = near.iter().map(|&v| pos[v][2] - neutral[v][2]).sum::<f32>() / near.len() as f32 / es0;
    assert!(
        forward > 0.02,
        "{name}: the glabella moved forwards by only {forward:.4} ES0 ({} vertices)",
        near.len()
    );
    // and no further than a fold can (a few millimetres, not a horn)
    let most = near.iter().map(|&v| pos[v][2] - neutral[v][2]).fold(0.0f32, f32::max) / es0;
    assert!(most < 0.12, "{name}: the glabella bulges {most:.3} ES0");
    eprintln!(
        "{name}: inner brows down {:.2} / {:.2} mm, closer by {:.2} mm; glabella forwards {:.2} mm (at most {:.2} mm) \
         over {} vertices (mm = ES0 / 65)",
        (l0[1] - l1[1]) / es0 * 65.0,
        (r0[1] - r1[1]) / es0 * 65.0,
        closer * 65.0,
        forward * 65.0,
        most * 65.0,
        near.len()
    );
}

#[test]
fn anger_frowns_on_the_canonical_face() {
    check(&FaceModel::canonical(&data()).expect("canonical face"));
}

#[test]
fn anger_frowns_on_the_james_scan() {
    check(&FaceModel::james(&data()).expect("james scan"));
}
