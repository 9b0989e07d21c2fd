//! What the animation shows where nothing was measured: a frame without a face, or an eye whose
//! gaze the gate removed ([`recon::gaze`]), is shown neutral — each FAP the stream sends elsewhere
//! is 0 there (the face at rest, the eyes centred, the head straight), and `anim.fap` sends that 0
//! explicitly. ISO/IEC 14496-2 §6.1.5.2 lets a decoder keep the last value of a FAP a frame does not
//! send, while Xface resets it to 0; sending every value makes the `.fap` play the same in both, and
//! `anim.glb`, `arkit.csv`, `side_by_side.mp4` and the FAP JSON/CSV of the stream show the same
//! frames because they are all made from the one filled sequence. The track (`track.json`, the
//! track CSV) records the measurement itself and keeps the frame's place without landmarks.

use fba::FapSequence;

/// Set to 0 every FAP (3–68) that `seq` sends in some frame, in each frame that does not send it.
/// Returns how many values were added.
pub fn neutral_where_unmeasured(seq: &mut FapSequence) -> usize {
    let sent = seq.sent();
    let mut added = 0;
    for f in &mut seq.frames {
        for &n in &sent {
            if f.get(n).is_none() {
                f.set(n, 0.0);
                added += 1;
            }
        }
    }
    added
}

#[cfg(test)]
mod tests {
    use super::*;
    use fba::FapFrame;

    #[test]
    fn a_gap_and_a_gated_eye_become_neutral_and_nothing_else_changes() {
        let mut seq = FapSequence::new("t", 25.0);
        for k in 0..6 {
            let mut f = FapFrame::default();
            if k != 2 {
                f.set(3, 100.0 + k as f32);
            }
            if k < 3 {
                f.set(23, -400.0);
            }
            seq.frames.push(f);
        }
        let before = seq.clone();
        assert_eq!(neutral_where_unmeasured(&mut seq), 4);
        assert_eq!(seq.frames[2].get(3), Some(0.0));
        assert_eq!(seq.frames[2].get(23), Some(-400.0));
        for k in 3..6 {
            assert_eq!(seq.frames[k].get(23), Some(0.0), "frame {k}: the gated eye is centred");
            assert_eq!(seq.frames[k].get(3), before.frames[k].get(3));
        }
        assert_eq!(seq.frames[0].present().count(), 2);
        assert_eq!(seq.sent(), vec![3, 23], "no FAP the stream never sends is added");
    }
}
