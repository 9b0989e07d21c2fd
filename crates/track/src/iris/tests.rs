use super::synthetic::render_scene;
use super::*;
use crate::ert::grey_like_dlib;

struct Figures {
    open: usize,
    found: usize,
    closed: usize,
    closed_rejected: usize,
    /// Centre errors in % of the eye width, ours and the eye-landmark centroid's.
    err_pct: Vec<f32>,
    base_pct: Vec<f32>,
    err_px: Vec<f32>,
    radius_err_pct: Vec<f32>,
}

fn run_scenes(scenes: u64, noise: f32) -> Figures {
    let mut f = Figures {
        open: 0,
        found: 0,
        closed: 0,
        closed_rejected: 0,
        err_pct: vec![],
        base_pct: vec![],
        err_px: vec![],
        radius_err_pct: vec![],
    };
    for seed in 0..scenes {
        let s = render_scene(seed, noise);
        let grey = grey_like_dlib(&s.image);
        let got = locate_irises(&grey, &s.landmarks, &IrisParams::default());
        #[allow(clippy::needless_range_loop)]
        for k in 0..2 {
            let idx = if k == 0 { LEFT_EYE } else { RIGHT_EYE };
            match (s.truth[k], got[k]) {
                (None, g) => {
                    f.closed += 1;
                    f.closed_rejected += g.is_none() as usize;
                }
                (Some(t), g) => {
                    f.open += 1;
                    let w = s.eye_widths[k];
                    let c = idx.iter().fold([0.0f32; 2], |a, &i| {
                        [a[0] + s.landmarks[i][0] / 6.0, a[1] + s.landmarks[i][1] / 6.0]
                    });
                    f.base_pct.push(100.0 * (c[0] - t.centre[0]).hypot(c[1] - t.centre[1]) / w);
                    if let Some(g) = g {
                        f.found += 1;
                        let e = (g.centre[0] - t.centre[0]).hypot(g.centre[1] - t.centre[1]);
                        f.err_px.push(e);
                        f.err_pct.push(100.0 * e / w);
                        f.radius_err_pct.push(100.0 * (g.radius - t.radius).abs() / t.radius);
                    }
                }
            }
        }
    }
    f
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

fn median(v: &[f32]) -> f32 {
    let mut s = v.to_vec();
    s.sort_by(f32::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(f32::NAN)
}

fn print(label: &str, f: &Figures) {
    println!(
        "{label}: open eyes {} found {} ({:.1}%); closed {} rejected {} | centre error mean {:.2}% median {:.2}% of eye width ({:.2} px mean), \
         within 10%: {:.1}% | eye-landmark centroid: mean {:.2}% median {:.2}% | radius error mean {:.1}%",
        f.open,
        f.found,
        100.0 * f.found as f32 / f.open.max(1) as f32,
        f.closed,
        f.closed_rejected,
        mean(&f.err_pct),
        median(&f.err_pct),
        mean(&f.err_px),
        100.0 * f.err_pct.iter().filter(|&&e| e < 10.0).count() as f32 / f.open.max(1) as f32,
        mean(&f.base_pct),
        median(&f.base_pct),
        mean(&f.radius_err_pct),
    );
}

#[test]
fn finds_rendered_irises_better_than_the_landmark_centroid() {
    let f = run_scenes(120, 0.015);
    print("synthetic, ERT-like landmark noise", &f);
    assert!(f.found as f32 >= 0.95 * f.open as f32, "found {} of {}", f.found, f.open);
    assert!(median(&f.err_pct) < 5.0, "median error {}", median(&f.err_pct));
    assert!(mean(&f.err_pct) < 0.5 * mean(&f.base_pct));
    assert!(
        f.closed_rejected as f32 >= 0.85 * f.closed as f32,
        "closed {} rejected {}",
        f.closed,
        f.closed_rejected
    );
    let exact = run_scenes(40, 0.0);
    assert_eq!(exact.closed_rejected, exact.closed);
    assert!(mean(&f.radius_err_pct) < 15.0);
}

#[test]
#[ignore = "prints the README figures (about 1000 scenes; a few seconds in release)"]
fn measure() {
    for noise in [0.0, 0.015, 0.03] {
        print(&format!("synthetic, landmark noise {noise} IOD"), &run_scenes(1000, noise));
    }
}

#[test]
fn closed_small_and_degenerate_eyes_give_none() {
    let grey = GrayImage::from_pixel(50, 50, image::Luma([128]));
    let flat = [[10.0, 20.0], [15.0, 20.0], [20.0, 20.0], [25.0, 20.0], [20.0, 20.0], [15.0, 20.0]];
    assert!(locate_iris(&grey, &flat, &IrisParams::default()).is_none());
    let tiny = [[10.0, 20.0], [11.0, 19.0], [12.0, 19.0], [13.0, 20.0], [12.0, 21.0], [11.0, 21.0]];
    assert!(locate_iris(&grey, &tiny, &IrisParams::default()).is_none());
    let nan = [[f32::NAN, 20.0]; 6];
    assert!(locate_iris(&grey, &nan, &IrisParams::default()).is_none());
    assert_eq!(locate_irises(&grey, &[[0.0, 0.0]; 10], &IrisParams::default()), [None, None]);
    // An open eye on a flat grey image has no dark disc.
    let open = [[10.0, 25.0], [18.0, 20.0], [26.0, 20.0], [34.0, 25.0], [26.0, 30.0], [18.0, 30.0]];
    assert!(locate_iris(&grey, &open, &IrisParams::default()).is_none());
}
