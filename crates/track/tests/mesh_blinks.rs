//! Blink depth of the mesh landmarker against frames labelled by looking
//! (`fixtures/blinks.json`: shut and open eyes on the shared clips): the eye aspect ratio of a shut
//! eye from the iris model's eye contour is below half of the same eye's open ratio on the same clip,
//! and a shut eye's iris is reported as not seen ([`track::mesh::eyes::iris_visibility`] below the
//! tracker's iris threshold) while an open eye's is seen. The face mesh's own eye contour (the 68
//! points' lid pairs) and dlib's ERT on the same frames are printed beside it (`--nocapture`); neither
//! closes that far.

use std::collections::BTreeSet;
use std::path::PathBuf;

use image::RgbImage;
use serde::Deserialize;
use track::mesh::eyes::{
    contour_eye_aspect_ratio, ibug_eye_aspect_ratio, iris_radius, iris_visibility, CONTOUR_LID_PAIRS,
};
use track::mesh::{roi_from_detection, MeshLandmarker, IRIS_POINTS, MESH_POINTS};
use track::tracker::{IrisFilterConfig, Tracker, TrackerConfig};
use track::video::VideoReader;

#[derive(Deserialize)]
struct Fixture {
    clips: Vec<Clip>,
}

#[derive(Deserialize)]
struct Clip {
    video: String,
    closed: Vec<usize>,
    open: Vec<usize>,
}

fn data() -> PathBuf {
    std::env::var_os("MPEG4FACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")))
}

fn fixture() -> Fixture {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/blinks.json");
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// The frames `wanted` of a clip, in order.
fn frames(video: &str, wanted: &BTreeSet<usize>) -> Vec<(usize, RgbImage)> {
    let mut r = VideoReader::open(data().join(video)).unwrap();
    let last = *wanted.last().unwrap();
    let mut out = Vec::new();
    for f in r.by_ref() {
        let f = f.unwrap();
        if wanted.contains(&f.index) {
            out.push((f.index, f.image));
        }
        if f.index >= last {
            break;
        }
    }
    assert_eq!(out.len(), wanted.len(), "{video}: frames missing");
    out
}

/// Per eye (subject's right, left) of one frame: EAR of the mesh's eye contour (its 68-point pairs),
/// EAR of the iris model's contour, iris visibility and the lid opening over the iris diameter it is
/// made from, and EAR of dlib's ERT.
#[derive(Clone, Copy, Debug)]
struct Eye {
    mesh: f32,
    contour: f32,
    visibility: f32,
    opening: f32,
    ert: f32,
}

fn measure(lm: &MeshLandmarker, ert: &mut Tracker, index: usize, img: &RgbImage) -> [Eye; 2] {
    let faces = lm.detect(img).unwrap();
    let face = faces.iter().max_by(|a, b| (a.width * a.height).total_cmp(&(b.width * b.height)));
    let roi = roi_from_detection(face.unwrap_or_else(|| panic!("frame {index}: no face found")));
    let m = lm.landmarks(img, &roi).unwrap().unwrap_or_else(|| panic!("frame {index}: no mesh"));
    ert.reset();
    let e = ert.process(img, index, 0.0);
    let ert_points = e.landmarks.unwrap_or_else(|| panic!("frame {index}: no ERT landmarks"));
    [0, 1].map(|eye| {
        let iris = &m.points[MESH_POINTS + eye * IRIS_POINTS..MESH_POINTS + (eye + 1) * IRIS_POINTS];
        Eye {
            mesh: ibug_eye_aspect_ratio(&m.ibug68.points, eye == 0).unwrap(),
            contour: contour_eye_aspect_ratio(&m.eye_contours[eye]).unwrap(),
            visibility: iris_visibility(&m.eye_contours[eye], iris),
            opening: {
                let c = &m.eye_contours[eye];
                let (lo, up) = CONTOUR_LID_PAIRS[1];
                (c[lo][0] - c[up][0]).hypot(c[lo][1] - c[up][1]) / (2.0 * iris_radius(iris))
            },
            ert: ibug_eye_aspect_ratio(&ert_points, eye == 0).unwrap(),
        }
    })
}

/// A named eye measure.
type Measure = (&'static str, fn(&Eye) -> f32);

fn mean(v: impl Iterator<Item = f32>) -> f32 {
    let v: Vec<f32> = v.collect();
    v.iter().sum::<f32>() / v.len() as f32
}

#[test]
fn a_shut_eye_measures_below_half_the_open_eye() {
    let lm = MeshLandmarker::load_default().unwrap();
    let mut ert = Tracker::with_default_models(TrackerConfig::per_frame()).unwrap();
    let min_visibility = IrisFilterConfig::default().min_confidence;
    let mut failures = Vec::new();
    for clip in fixture().clips {
        let wanted: BTreeSet<usize> = clip.closed.iter().chain(&clip.open).copied().collect();
        let measured: Vec<(usize, [Eye; 2])> = frames(&clip.video, &wanted)
            .iter()
            .map(|(i, img)| (*i, measure(&lm, &mut ert, *i, img)))
            .collect();
        let of = |frames: &[usize]| -> Vec<[Eye; 2]> {
            measured.iter().filter(|(i, _)| frames.contains(i)).map(|(_, e)| *e).collect()
        };
        let (closed, open) = (of(&clip.closed), of(&clip.open));
        for (eye, name) in [(0, "right"), (1, "left")] {
            let rows: [Measure; 3] = [
                ("iris-model contour", |e| e.contour),
                ("mesh contour", |e| e.mesh),
                ("dlib ERT", |e| e.ert),
            ];
            for (what, f) in rows {
                let o = mean(open.iter().map(|e| f(&e[eye])));
                let c = mean(closed.iter().map(|e| f(&e[eye])));
                let worst = closed.iter().map(|e| f(&e[eye])).fold(0.0, f32::max);
                println!(
                    "{} {name} eye, {what}: open EAR {o:.3} (mean of {}), closed EAR {c:.3} (mean of {}, \
                     largest {worst:.3}), closed/open {:.2} (largest {:.2})",
                    clip.video,
                    open.len(),
                    closed.len(),
                    c / o,
                    worst / o
                );
                if what == "iris-model contour" && worst >= 0.5 * o {
                    failures.push(format!("{} {name} eye: closed EAR {worst:.3} vs open {o:.3}", clip.video));
                }
            }
            let vis_closed = closed.iter().map(|e| e[eye].visibility).fold(0.0, f32::max);
            let vis_open = open.iter().map(|e| e[eye].visibility).fold(1.0, f32::min);
            let open_closed = closed.iter().map(|e| e[eye].opening).fold(0.0, f32::max);
            let open_open = open.iter().map(|e| e[eye].opening).fold(f32::MAX, f32::min);
            println!(
                "{} {name} eye: lid opening / iris diameter closed <= {open_closed:.3}, open >= {open_open:.3}; \
                 iris visibility closed <= {vis_closed:.2}, open >= {vis_open:.2}",
                clip.video
            );
            if vis_closed >= min_visibility {
                failures
                    .push(format!("{} {name} eye: a shut eye's iris seen at {vis_closed:.2}", clip.video));
            }
            if vis_open < min_visibility {
                failures
                    .push(format!("{} {name} eye: an open eye's iris hidden ({vis_open:.2})", clip.video));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
