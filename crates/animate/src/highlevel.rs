//! High-level FAPs (ISO/IEC 14496-2 Annex C, Tables C-2 and C-3) as low-level FAP vectors.
//!
//! The standard describes the six expressions and fifteen visemes in words only (e.g. joy: "the
//! eyebrows are relaxed, the mouth is open and the mouth corners pulled back toward the ears";
//! surprise: "the eyebrows are raised, the upper eyelids are wide open, the lower relaxed, the jaw is
//! opened") and leaves their FAP realisation to the decoder. The vectors below are this engine's
//! realisation of those descriptions, in FAP units at full intensity (63). They are blended as the
//! standard says: FAP 2 adds `intensity1/63 · E(select1) + intensity2/63 · E(select2)`; FAP 1 adds
//! `blend/63 · V(select1) + (1 − blend/63) · V(select2)`. Low-level FAPs of the same frame are added
//! on top. Symmetric FAPs are listed for the left side and mirrored to the right by the frame's
//! left/right pairs.

use fba::fap::{mirror_of, INNER_OUTER_PAIRS};
use fba::{FapFrame, FAP_COUNT};

/// Full-intensity FAP vector of expression `n` (1 joy, 2 sadness, 3 anger, 4 fear, 5 disgust,
/// 6 surprise); empty for 0 (neutral) and unknown numbers. Left-side FAPs only (mirrored on use).
pub fn expression_faps(n: u8) -> &'static [(u8, f32)] {
    match n {
        // joy: open smile, corners up and back, cheeks lifted, lower lids pushed up
        1 => &[
            (3, 180.0),
            (4, -80.0),
            (5, -120.0),
            (6, 160.0),
            (12, 280.0),
            (53, 160.0),
            (59, 280.0),
            (41, 200.0),
            (21, 200.0),
            (33, 30.0),
        ],
        // sadness: inner brows up, outer brows down, upper lids lowered, corners down, chin raised
        2 => &[
            (31, 200.0),
            (33, 60.0),
            (35, -80.0),
            (19, 350.0),
            (12, -200.0),
            (59, -200.0),
            (5, 80.0),
            (52, 60.0),
        ],
        // anger: brows down and together, eyes wide, lips pressed and narrowed
        3 => &[
            (31, -220.0),
            (33, -150.0),
            (35, -60.0),
            (37, 70.0),
            (19, -250.0),
            (21, 150.0),
            (4, 60.0),
            (5, 80.0),
            (6, -50.0),
            (12, -80.0),
            (59, -80.0),
        ],
        // fear: brows raised and together, eyes wide open, mouth open and stretched
        4 => &[
            (31, 250.0),
            (33, 180.0),
            (35, 60.0),
            (37, 75.0),
            (19, -350.0),
            (3, 250.0),
            (6, 140.0),
            (53, 140.0),
            (12, -80.0),
            (59, -80.0),
        ],
        // disgust: upper lip raised, nose wrinkled, lower lids up, brows lowered
        5 => &[
            (4, -220.0),
            (8, -180.0),
            (51, -200.0),
            (55, -160.0),
            (61, 120.0),
            (12, -100.0),
            (59, -100.0),
            (21, 200.0),
            (31, -100.0),
            (33, -60.0),
            (5, -40.0),
            (41, 120.0),
        ],
        // surprise: brows raised, upper lids wide open, jaw dropped
        6 => &[(31, 300.0), (33, 350.0), (35, 250.0), (19, -400.0), (3, 550.0), (5, -60.0), (6, -40.0)],
        _ => &[],
    }
}

/// Full-weight FAP vector of viseme `n` (Table C-2 numbering, 1..=14); empty for 0 and unknown.
pub fn viseme_faps(n: u8) -> &'static [(u8, f32)] {
    match n {
        1 => &[(4, 80.0), (5, 90.0), (51, 60.0), (52, 60.0)], // p b m: lips pressed
        2 => &[(3, 60.0), (5, 160.0), (16, -80.0), (4, -60.0)], // f v: lower lip to upper teeth
        3 => &[(3, 140.0), (5, -40.0)],                       // T D
        4 => &[(3, 160.0), (6, 40.0)],                        // t d
        5 => &[(3, 220.0), (6, 30.0)],                        // k g
        6 => &[(3, 130.0), (16, 160.0), (17, 160.0), (6, -90.0), (4, -40.0)], // tS dZ S: lips rounded forward
        7 => &[(3, 70.0), (6, 80.0), (12, 40.0)],             // s z: teeth together, lips spread
        8 => &[(3, 160.0), (4, -20.0)],                       // n l
        9 => &[(3, 130.0), (16, 110.0), (17, 110.0), (6, -70.0)], // r
        10 => &[(3, 520.0), (5, -120.0), (4, -60.0), (6, 30.0)], // A: wide open
        11 => &[(3, 280.0), (6, 110.0), (12, 40.0)],          // e
        12 => &[(3, 160.0), (6, 160.0), (12, 60.0)],          // I: spread
        13 => &[(3, 420.0), (6, -130.0), (16, 100.0), (17, 100.0)], // Q: rounded open
        14 => &[(3, 160.0), (6, -220.0), (16, 220.0), (17, 220.0)], // U: rounded, protruded
        _ => &[],
    }
}

fn add_scaled(vec: &[(u8, f32)], w: f32, out: &mut [f32; FAP_COUNT + 1]) {
    if w == 0.0 {
        return;
    }
    // a FAP listed without its inner/outer partner drives the partner too (as a decoder's copying
    // rule would), then every FAP is mirrored to the right side
    let mut full: Vec<(u8, f32)> = vec.to_vec();
    for &(n, v) in vec {
        for &(i, o) in INNER_OUTER_PAIRS.iter() {
            let partner = if n == i {
                Some(o)
            } else if n == o {
                Some(i)
            } else {
                None
            };
            if let Some(p) = partner {
                if !vec.iter().any(|&(k, _)| k == p) {
                    full.push((p, v));
                }
            }
        }
    }
    for &(n, v) in &full {
        out[n as usize] += w * v;
        if let Some(m) = mirror_of(n) {
            out[m as usize] += w * v;
        }
    }
}

/// Add the low-level expansion of the frame's FAP 1 (viseme) and FAP 2 (expression) to `out`.
pub fn add_high_level(frame: &FapFrame, out: &mut [f32; FAP_COUNT + 1]) {
    if let Some(v) = &frame.viseme {
        let b = (v.blend.min(63)) as f32 / 63.0;
        add_scaled(viseme_faps(v.select1), b, out);
        add_scaled(viseme_faps(v.select2), 1.0 - b, out);
    }
    if let Some(e) = &frame.expression {
        add_scaled(expression_faps(e.select1), e.intensity1.min(63) as f32 / 63.0, out);
        add_scaled(expression_faps(e.select2), e.intensity2.min(63) as f32 / 63.0, out);
    }
}

/// A frame showing expression `n` at `intensity` (0..=1).
pub fn expression_frame(n: u8, intensity: f32) -> FapFrame {
    FapFrame {
        expression: Some(fba::Expression {
            select1: n,
            intensity1: (intensity.clamp(0.0, 1.0) * 63.0).round() as u8,
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// A frame showing viseme `n` at full weight.
pub fn viseme_frame(n: u8) -> FapFrame {
    FapFrame {
        viseme: Some(fba::Viseme { select1: n, select2: 0, blend: 63, def: false }),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intensity_and_blend_scale_linearly_and_mirror() {
        let mut a = [0.0; FAP_COUNT + 1];
        add_high_level(&expression_frame(1, 1.0), &mut a);
        let mut b = [0.0; FAP_COUNT + 1];
        let mut f = expression_frame(1, 0.0);
        f.expression.as_mut().unwrap().intensity1 = 21; // one third
        add_high_level(&f, &mut b);
        assert!((a[12] - 280.0).abs() < 1e-3 && (a[13] - 280.0).abs() < 1e-3);
        assert!((b[12] - 280.0 / 3.0).abs() < 1e-3);
        let mut v = [0.0; FAP_COUNT + 1];
        let mut vf = viseme_frame(10);
        vf.viseme.as_mut().unwrap().select2 = 1;
        vf.viseme.as_mut().unwrap().blend = 0; // all of select2 (p b m)
        add_high_level(&vf, &mut v);
        assert_eq!(v[3], 0.0);
        assert!(v[5] > 0.0);
        for n in 1..=6 {
            assert!(!expression_faps(n).is_empty());
        }
        for n in 1..=14 {
            assert!(!viseme_faps(n).is_empty());
        }
    }
}
