//! FAPs ↔ ARKit-52 blendshape weights (the CSV layout of Epic's Live Link Face app).
//!
//! The ARKit-topology neutral face (`shared/data/models3d/arkit`, bound to MPEG-4 feature points from
//! its 68 landmark vertices, see [`crate::models`]) is deformed by a FAP frame with the FAP engine;
//! the 51 ARKit blendshape targets of the same mesh (all but `tongueOut`) are then fitted to that
//! displacement field by bounded non-negative least squares, `min ‖A w − d‖²` with `0 ≤ w ≤ 1`,
//! solved by projected coordinate descent on the normal equations. The cheek FAPs are fitted apart
//! ([`FAP_GROUPS`]): puff (39–40) only to `CheekPuff`, lift (41–42) only to `CheekSquint*`, so
//! neither lands in the other. Head and eye rotations (FAPs 48–50, 23–26) are not blendshapes:
//! they go to the HeadYaw/HeadPitch/HeadRoll and Left/RightEyeYaw/Pitch/Roll columns in radians,
//! keeping the MPEG-4 signs (positive yaw = towards the subject's left; ARKit's own sign conventions
//! are not applied). The rows are what Live Link Face writes: a `HH:MM:SS:FF.sss` timecode with its
//! subframe ([`live_link_timecode`]), `BlendShapeCount` 61 (the 52 shapes and the 9 rotations),
//! then the 61 values. [`read_live_link_csv`] maps such a CSV back to FAPs: the blendshapes are
//! applied to the ARKit mesh and each FAP is read off the motion of its feature point along the
//! FAP's direction, in FAPU.

use crate::deform::FapEngine;
use crate::error::{AnimateError, Result};
use crate::mesh::{read_obj, sub};
use crate::models::FaceModel;
use fba::{FapSequence, FAP_COUNT};
use std::path::Path;

/// The Live Link Face CSV blendshape columns, in file order (52 shapes incl. TongueOut).
pub const LIVE_LINK_SHAPES: [&str; 52] = [
    "EyeBlinkLeft",
    "EyeLookDownLeft",
    "EyeLookInLeft",
    "EyeLookOutLeft",
    "EyeLookUpLeft",
    "EyeSquintLeft",
    "EyeWideLeft",
    "EyeBlinkRight",
    "EyeLookDownRight",
    "EyeLookInRight",
    "EyeLookOutRight",
    "EyeLookUpRight",
    "EyeSquintRight",
    "EyeWideRight",
    "JawForward",
    "JawRight",
    "JawLeft",
    "JawOpen",
    "MouthClose",
    "MouthFunnel",
    "MouthPucker",
    "MouthRight",
    "MouthLeft",
    "MouthSmileLeft",
    "MouthSmileRight",
    "MouthFrownLeft",
    "MouthFrownRight",
    "MouthDimpleLeft",
    "MouthDimpleRight",
    "MouthStretchLeft",
    "MouthStretchRight",
    "MouthRollLower",
    "MouthRollUpper",
    "MouthShrugLower",
    "MouthShrugUpper",
    "MouthPressLeft",
    "MouthPressRight",
    "MouthLowerDownLeft",
    "MouthLowerDownRight",
    "MouthUpperUpLeft",
    "MouthUpperUpRight",
    "BrowDownLeft",
    "BrowDownRight",
    "BrowInnerUp",
    "BrowOuterUpLeft",
    "BrowOuterUpRight",
    "CheekPuff",
    "CheekSquintLeft",
    "CheekSquintRight",
    "NoseSneerLeft",
    "NoseSneerRight",
    "TongueOut",
];

/// The ARKit blendshape rig: per-shape vertex displacements from the neutral mesh.
#[derive(Debug, Clone)]
pub struct ArkitRig {
    /// Live Link column name of each shape (e.g. "JawOpen").
    pub names: Vec<String>,
    /// `deltas[s][v]`: displacement of vertex v at full weight of shape s.
    pub deltas: Vec<Vec<[f32; 3]>>,
    ata: Vec<f64>,
}

impl ArkitRig {
    /// Load the 51 targets beside `arkit/ARKit_blendshapes/Neutral.obj`.
    pub fn load(data: &Path) -> Result<ArkitRig> {
        let dir = data.join("models3d/arkit/ARKit_blendshapes");
        let neutral = read_obj(&dir.join("Neutral.obj"))?;
        let mut names = vec![];
        let mut deltas: Vec<Vec<[f32; 3]>> = vec![];
        for col in LIVE_LINK_SHAPES.iter().filter(|c| **c != "TongueOut") {
            let file = format!("{}{}.obj", col[..1].to_ascii_lowercase(), &col[1..]);
            let m = read_obj(&dir.join(&file))?;
            if m.positions.len() != neutral.positions.len() {
                return Err(AnimateError::invalid(
                    file,
                    format!(
                        "{} vertices, the neutral mesh has {}",
                        m.positions.len(),
                        neutral.positions.len()
                    ),
                ));
            }
            deltas.push(m.positions.iter().zip(&neutral.positions).map(|(a, b)| sub(*a, *b)).collect());
            names.push(col.to_string());
        }
        let k = deltas.len();
        let mut ata = vec![0.0f64; k * k];
        for i in 0..k {
            for j in i..k {
                let d: f64 = deltas[i]
                    .iter()
                    .zip(&deltas[j])
                    .map(|(a, b)| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) as f64)
                    .sum();
                ata[i * k + j] = d;
                ata[j * k + i] = d;
            }
        }
        Ok(ArkitRig { names, deltas, ata })
    }

    /// Weights in 0..1 that best reproduce the displacement field `d` (one per vertex).
    pub fn fit(&self, d: &[[f32; 3]]) -> Vec<f32> {
        let all: Vec<usize> = (0..self.deltas.len()).collect();
        self.fit_shapes(d, &all)
    }

    /// [`ArkitRig::fit`] with only the shapes `shapes` (indices into [`ArkitRig::names`]) free; the
    /// others stay 0.
    pub fn fit_shapes(&self, d: &[[f32; 3]], shapes: &[usize]) -> Vec<f32> {
        let k = self.deltas.len();
        let atb: Vec<f64> = self
            .deltas
            .iter()
            .map(|s| s.iter().zip(d).map(|(a, b)| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) as f64).sum())
            .collect();
        let mut w = vec![0.0f64; k];
        for _ in 0..300 {
            let mut change = 0.0f64;
            for &j in shapes {
                let diag = self.ata[j * k + j];
                if diag <= 0.0 {
                    continue;
                }
                let g: f64 = shapes.iter().map(|&i| self.ata[j * k + i] * w[i]).sum::<f64>() - atb[j];
                let nw = (w[j] - g / diag).clamp(0.0, 1.0);
                change = change.max((nw - w[j]).abs());
                w[j] = nw;
            }
            if change < 1e-7 {
                break;
            }
        }
        w.into_iter().map(|x| x as f32).collect()
    }

    /// The index of shape `name` in [`ArkitRig::names`].
    pub fn shape(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The blendshape weights (in [`ArkitRig::names`] order) of the effective FAP values `v` on the
    /// ARKit model (`model`, [`FaceModel::arkit`], with `engine` built from it). The FAPs of each of
    /// [`FAP_GROUPS`] go to that group's shapes alone, by the FAP values full weight of each shape
    /// means ([`faps_from_weights`]): `min ‖B w − v‖²` over the group's FAPs, `0 ≤ w ≤ 1`. The
    /// displacement of all other translational FAPs is fitted with all other shapes
    /// ([`ArkitRig::fit_shapes`]). Rotations (FAPs 23–26, 48–50) are not blendshapes and are left
    /// out.
    pub fn frame_weights(&self, model: &FaceModel, engine: &FapEngine, v: &[f32; FAP_COUNT + 1]) -> Vec<f32> {
        let mut w = vec![0.0f32; self.deltas.len()];
        let mut reserved_shapes = vec![];
        let mut reserved_faps = vec![];
        for (faps, shapes) in FAP_GROUPS {
            let all: Vec<usize> = shapes.iter().filter_map(|n| self.shape(n)).collect();
            reserved_shapes.extend(all.iter().copied());
            // a shape of one direction only where its FAP goes that way
            let s: Vec<usize> = all
                .into_iter()
                .filter(|&i| {
                    SIGNED_SHAPES
                        .iter()
                        .find(|(name, _, _)| *name == self.names[i])
                        .is_none_or(|&(_, n, sign)| v[n as usize] * sign > 0.0)
                })
                .collect();
            reserved_faps.extend(faps.iter().map(|&n| n as usize));
            if faps.iter().all(|&n| v[n as usize] == 0.0) {
                continue;
            }
            // B: the group's FAP values at full weight of each of its shapes
            let columns: Vec<Vec<f32>> = s
                .iter()
                .map(|&i| {
                    let mut unit = vec![0.0f32; self.deltas.len()];
                    unit[i] = 1.0;
                    let f = faps_from_weights(self, model, &unit, [0.0; 3]);
                    faps.iter().map(|&n| f.get(n).unwrap_or(0.0)).collect()
                })
                .collect();
            let target: Vec<f32> = faps.iter().map(|&n| v[n as usize]).collect();
            let mut x = vec![0.0f32; s.len()];
            for _ in 0..100 {
                for j in 0..s.len() {
                    let norm: f32 = columns[j].iter().map(|b| b * b).sum();
                    if norm <= 0.0 {
                        continue;
                    }
                    let resid: Vec<f32> = (0..faps.len())
                        .map(|r| {
                            target[r]
                                - (0..s.len()).filter(|&c| c != j).map(|c| columns[c][r] * x[c]).sum::<f32>()
                        })
                        .collect();
                    let dot: f32 = columns[j].iter().zip(&resid).map(|(b, r)| b * r).sum();
                    x[j] = (dot / norm).clamp(0.0, 1.0);
                }
            }
            for (j, &i) in s.iter().enumerate() {
                w[i] = x[j];
            }
        }
        let mut g = [0.0f32; FAP_COUNT + 1];
        for (n, x) in g.iter_mut().enumerate() {
            if !reserved_faps.contains(&n) && !matches!(n, 23..=26 | 48..=50) {
                *x = v[n];
            }
        }
        if g.iter().any(|x| *x != 0.0) {
            let mut pos = vec![];
            engine.deform_values(&g, &mut pos);
            let d: Vec<[f32; 3]> =
                (0..model.skin_vertices).map(|i| sub(pos[i], model.mesh.positions[i])).collect();
            let rest: Vec<usize> = (0..self.deltas.len()).filter(|i| !reserved_shapes.contains(i)).collect();
            for (i, x) in self.fit_shapes(&d, &rest).into_iter().enumerate() {
                if rest.contains(&i) {
                    w[i] = x;
                }
            }
        }
        w
    }
}

/// The FAP → ARKit mapping with everything it needs: the rig, the ARKit model and its FAP engine.
/// [`live_link_csv`] and the ARKit-named GLB ([`crate::gltf::MorphNames::Arkit`]) use the same
/// weights ([`ArkitMapping::weights`]).
#[derive(Debug, Clone)]
pub struct ArkitMapping {
    /// The 51 blendshape targets of the ARKit mesh.
    pub rig: ArkitRig,
    /// The ARKit neutral mesh as a face model ([`FaceModel::arkit`]).
    pub model: FaceModel,
    /// The FAP engine of [`ArkitMapping::model`].
    pub engine: FapEngine,
}

impl ArkitMapping {
    /// Load the rig and the ARKit model from the shared data folder `data`.
    pub fn load(data: &Path) -> Result<ArkitMapping> {
        let rig = ArkitRig::load(data)?;
        let model = FaceModel::arkit(data)?;
        let engine = FapEngine::new(&model);
        Ok(ArkitMapping { rig, model, engine })
    }

    /// The weights of the 52 Live Link shapes ([`LIVE_LINK_SHAPES`] order; `TongueOut` 0) of one
    /// decoded FAP frame (every value it carries, as [`crate::player::held_frames`] gives them).
    pub fn weights(&self, frame: &fba::FapFrame) -> Vec<f32> {
        let v = self.engine.effective_values(frame, &mut vec![]);
        let w = self.rig.frame_weights(&self.model, &self.engine, &v);
        LIVE_LINK_SHAPES.iter().map(|n| self.rig.shape(n).map(|i| w[i]).unwrap_or(0.0)).collect()
    }

    /// The FAP values (FAPU) that full weight of each of the 52 Live Link shapes means on the ARKit
    /// model ([`faps_from_weights`] of that shape alone): the columns through which a face model's
    /// FAP displacements become ARKit-named targets.
    pub fn shape_faps(&self) -> Vec<[f32; FAP_COUNT + 1]> {
        LIVE_LINK_SHAPES
            .iter()
            .map(|n| {
                let mut v = [0.0f32; FAP_COUNT + 1];
                if let Some(i) = self.rig.shape(n) {
                    let mut w = vec![0.0f32; self.rig.names.len()];
                    w[i] = 1.0;
                    let f = faps_from_weights(&self.rig, &self.model, &w, [0.0; 3]);
                    for (k, x) in f.present() {
                        if !matches!(k, 48..=50) {
                            v[k as usize] = x;
                        }
                    }
                }
                v
            })
            .collect()
    }
}

/// FAPs whose motion only some ARKit shapes carry, and those shapes: cheek puff (FAPs 39–40) is
/// `CheekPuff` and nothing else drives `CheekPuff`; cheek lift (FAPs 41–42) is `CheekSquint*`, the
/// shapes ARKit names for the raised cheek; the eyelids (FAPs 19–22) are `EyeBlink*` when they close,
/// `EyeWide*` when the upper lid rises and `EyeSquint*` when the lower lid rises; the lip corners
/// (FAPs 12–13, 59–60) are `MouthSmile*` raised and `MouthFrown*` lowered; the eye-look shapes have
/// no translational FAP and stay 0 (gaze is in the eye angle columns). The shapes of a group are weighted by the group's FAP
/// values, not by the fit of the whole face, so that a local FAP is not lost against a shape that
/// moves the whole cheek or lent to a shape of another meaning.
pub const FAP_GROUPS: [(&[u8], &[&str]); 5] = [
    (&[39, 40], &["CheekPuff"]),
    (&[41, 42], &["CheekSquintLeft", "CheekSquintRight"]),
    (
        &[19, 20, 21, 22],
        &["EyeBlinkLeft", "EyeBlinkRight", "EyeWideLeft", "EyeWideRight", "EyeSquintLeft", "EyeSquintRight"],
    ),
    (&[12, 13, 59, 60], &["MouthSmileLeft", "MouthSmileRight", "MouthFrownLeft", "MouthFrownRight"]),
    // gaze: no translational FAP
    (
        &[],
        &[
            "EyeLookDownLeft",
            "EyeLookInLeft",
            "EyeLookOutLeft",
            "EyeLookUpLeft",
            "EyeLookDownRight",
            "EyeLookInRight",
            "EyeLookOutRight",
            "EyeLookUpRight",
        ],
    ),
];

/// Shapes of one direction of a FAP: (shape, FAP, sign); the shape takes part in its group's fit only
/// in frames where the FAP's value has that sign, so that opposite shapes (a blink and wide-open
/// eyes) never mix to fit one lid.
pub const SIGNED_SHAPES: [(&str, u8, f32); 8] = [
    ("EyeBlinkLeft", 19, 1.0),
    ("EyeBlinkRight", 20, 1.0),
    ("EyeWideLeft", 19, -1.0),
    ("EyeWideRight", 20, -1.0),
    ("MouthSmileLeft", 12, 1.0),
    ("MouthSmileRight", 13, 1.0),
    ("MouthFrownLeft", 12, -1.0),
    ("MouthFrownRight", 13, -1.0),
];

/// The Live Link Face CSV header: `Timecode`, `BlendShapeCount`, the 52 shapes, then the head and
/// eye rotations, 61 values in all.
pub const LIVE_LINK_ROTATIONS: [&str; 9] = [
    "HeadYaw",
    "HeadPitch",
    "HeadRoll",
    "LeftEyeYaw",
    "LeftEyePitch",
    "LeftEyeRoll",
    "RightEyeYaw",
    "RightEyePitch",
    "RightEyeRoll",
];

/// The Live Link Face timecode `HH:MM:SS:FF.sss` of frame `k` of a stream at `fps`: the time
/// `k / fps` counted in frames of the whole timecode rate `round(fps)` (Live Link's
/// `FQualifiedFrameTime`: frame number and subframe), `FF` the frame within the second and `.sss`
/// the subframe (the fraction of a timecode frame, in thousandths). A 29.97 fps stream thus counts
/// 30 timecode frames per second and its subframes grow by 0.001 a frame.
pub fn live_link_timecode(k: usize, fps: f64) -> String {
    let rate = fps.round().max(1.0) as u64;
    let milli_frames = (k as f64 * rate as f64 * 1000.0 / fps).round() as u64;
    let (frames, sub) = (milli_frames / 1000, milli_frames % 1000);
    let secs = frames / rate;
    let ff = frames % rate;
    format!("{:02}:{:02}:{:02}:{ff:02}.{sub:03}", secs / 3600, (secs / 60) % 60, secs % 60)
}

/// Live Link Face CSV of `seq`: blendshape weights fitted per frame on the ARKit model, plus head
/// and eye angles (radians). `model` must be [`FaceModel::arkit`] and `engine` built from it.
pub fn live_link_csv(
    rig: &ArkitRig,
    model: &FaceModel,
    engine: &FapEngine,
    seq: &FapSequence,
) -> Result<String> {
    if model.skin_vertices != rig.deltas.first().map(|d| d.len()).unwrap_or(0) {
        return Err(AnimateError::invalid("ARKit export", "the model is not the ARKit neutral mesh"));
    }
    let mut out = String::from("Timecode,BlendShapeCount");
    for n in LIVE_LINK_SHAPES.iter().chain(&LIVE_LINK_ROTATIONS) {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    let au = engine.fapu.au as f64;
    let count = LIVE_LINK_SHAPES.len() + LIVE_LINK_ROTATIONS.len();
    for (k, f) in crate::player::held_frames(seq).iter().enumerate() {
        let mut warn = vec![];
        let v = engine.effective_values(f, &mut warn);
        let w = rig.frame_weights(model, engine, &v);
        out.push_str(&live_link_timecode(k, seq.fps as f64));
        out.push_str(&format!(",{count}"));
        for name in LIVE_LINK_SHAPES {
            let x = rig.shape(name).map(|i| w[i]).unwrap_or(0.0);
            out.push_str(&format!(",{x:.4}"));
        }
        let ang = |n: usize| v[n] as f64 * au;
        out.push_str(&format!(
            ",{:.5},{:.5},{:.5},{:.5},{:.5},0,{:.5},{:.5},0\n",
            ang(49),
            ang(48),
            ang(50),
            ang(23),
            ang(25),
            ang(24),
            ang(26)
        ));
    }
    Ok(out)
}

/// The reverse mapping: FAP values that a set of ARKit weights implies on the ARKit model — each
/// translational FAP is the motion of its feature point along the FAP's direction, in its FAPU
/// (open_jaw: the downward motion of 2.1 in MNS). Head angles (radians) become FAPs 48–50.
pub fn faps_from_weights(
    rig: &ArkitRig,
    model: &FaceModel,
    weights: &[f32],
    head_ypr: [f32; 3],
) -> fba::FapFrame {
    let n = model.skin_vertices;
    let mut pos: Vec<[f32; 3]> = model.mesh.positions.clone();
    for (s, &w) in weights.iter().enumerate().take(rig.deltas.len()) {
        if w == 0.0 {
            continue;
        }
        for (p, d) in pos.iter_mut().take(n).zip(&rig.deltas[s]) {
            p[0] += w * d[0];
            p[1] += w * d[1];
            p[2] += w * d[2];
        }
    }
    let mut f = fba::FapFrame::default();
    for def in fba::FAPS.iter() {
        let (Some(dir), Some(point)) = (def.direction(), def.point()) else { continue };
        let Some(bp) = model.binding.points.get(&point) else { continue };
        let d = sub(bp.position(&model.mesh, &pos), bp.position(&model.mesh, &model.mesh.positions));
        let unit = model.fapu.get(def.unit);
        if unit > 0.0 {
            f.set(def.number, (d[0] * dir[0] + d[1] * dir[1] + d[2] * dir[2]) / unit);
        }
    }
    let au = model.fapu.au;
    f.set(49, head_ypr[0] / au);
    f.set(48, head_ypr[1] / au);
    f.set(50, head_ypr[2] / au);
    f
}

/// Read a Live Link Face CSV (columns found by name; missing shapes count as 0) into FAPs at `fps`.
pub fn read_live_link_csv(
    rig: &ArkitRig,
    model: &FaceModel,
    text: &str,
    fps: f32,
    path: &Path,
) -> Result<FapSequence> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| AnimateError::parse(path, 1, "empty CSV"))?;
    let cols: Vec<&str> = header.split(',').map(|c| c.trim()).collect();
    let find = |name: &str| cols.iter().position(|c| c.eq_ignore_ascii_case(name));
    let shape_cols: Vec<Option<usize>> = rig.names.iter().map(|n| find(n)).collect();
    if shape_cols.iter().all(|c| c.is_none()) {
        return Err(AnimateError::parse(path, 1, "no ARKit blendshape columns (e.g. JawOpen) in the header"));
    }
    let head: Vec<Option<usize>> = ["HeadYaw", "HeadPitch", "HeadRoll"].iter().map(|n| find(n)).collect();
    let mut seq =
        FapSequence::new(path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(), fps);
    for (ln, line) in lines {
        let cells: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
        let num = |c: Option<usize>| -> Result<f32> {
            match c {
                None => Ok(0.0),
                Some(i) => cells
                    .get(i)
                    .ok_or_else(|| {
                        AnimateError::parse(
                            path,
                            ln + 1,
                            format!("row has {} cells, expected {}", cells.len(), cols.len()),
                        )
                    })?
                    .parse::<f32>()
                    .map_err(|_| {
                        AnimateError::parse(path, ln + 1, format!("column {:?} is not a number", cols[i]))
                    })
                    .and_then(|v| {
                        if v.is_finite() {
                            Ok(v)
                        } else {
                            Err(AnimateError::parse(
                                path,
                                ln + 1,
                                format!("column {:?} is not finite", cols[i]),
                            ))
                        }
                    }),
            }
        };
        let w: Vec<f32> = shape_cols.iter().map(|&c| num(c)).collect::<Result<_>>()?;
        let h = [num(head[0])?, num(head[1])?, num(head[2])?];
        seq.frames.push(faps_from_weights(rig, model, &w, h));
    }
    Ok(seq)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> std::path::PathBuf {
        std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
    }

    #[test]
    fn fit_recovers_known_weights_and_joy_smiles() {
        let rig = ArkitRig::load(&data()).unwrap();
        assert_eq!(rig.names.len(), 51);
        let jaw = rig.names.iter().position(|n| n == "JawOpen").unwrap();
        let smile = rig.names.iter().position(|n| n == "MouthSmileLeft").unwrap();
        let brow = rig.names.iter().position(|n| n == "BrowInnerUp").unwrap();
        let mut truth = vec![0.0f32; 51];
        truth[jaw] = 0.6;
        truth[smile] = 0.3;
        truth[brow] = 0.8;
        let n = rig.deltas[0].len();
        let d: Vec<[f32; 3]> = (0..n)
            .map(|v| {
                let mut p = [0.0f32; 3];
                for (s, &w) in truth.iter().enumerate() {
                    for (pc, dc) in p.iter_mut().zip(&rig.deltas[s][v]) {
                        *pc += w * dc;
                    }
                }
                p
            })
            .collect();
        let w = rig.fit(&d);
        for s in 0..51 {
            assert!((w[s] - truth[s]).abs() < 0.05, "{}: {} vs {}", rig.names[s], w[s], truth[s]);
        }
        let m = FaceModel::arkit(&data()).unwrap();
        let e = FapEngine::new(&m);
        let mut seq = FapSequence::new("joy", 25.0);
        seq.frames.push(crate::highlevel::expression_frame(1, 1.0));
        seq.frames.push(fba::FapFrame::default());
        let csv = live_link_csv(&rig, &m, &e, &seq).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 2 + 52 + 9);
        let row: Vec<f32> = lines[1].split(',').skip(1).map(|x| x.parse().unwrap()).collect();
        let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap() - 1];
        assert!(col("JawOpen") > 0.05, "JawOpen {}", col("JawOpen"));
        assert!(
            col("MouthSmileLeft") + col("MouthSmileRight") > 0.1,
            "smile {} {}",
            col("MouthSmileLeft"),
            col("MouthSmileRight")
        );
    }

    /// The header of a Live Link Face CSV as the app writes it (and as the public readers of its
    /// files — Blender, Maya and Unreal importers — expect it).
    const LIVE_LINK_FACE_HEADER: &str = "Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,EyeLookInLeft,EyeLookOutLeft,EyeLookUpLeft,EyeSquintLeft,EyeWideLeft,EyeBlinkRight,EyeLookDownRight,EyeLookInRight,EyeLookOutRight,EyeLookUpRight,EyeSquintRight,EyeWideRight,JawForward,JawRight,JawLeft,JawOpen,MouthClose,MouthFunnel,MouthPucker,MouthRight,MouthLeft,MouthSmileLeft,MouthSmileRight,MouthFrownLeft,MouthFrownRight,MouthDimpleLeft,MouthDimpleRight,MouthStretchLeft,MouthStretchRight,MouthRollLower,MouthRollUpper,MouthShrugLower,MouthShrugUpper,MouthPressLeft,MouthPressRight,MouthLowerDownLeft,MouthLowerDownRight,MouthUpperUpLeft,MouthUpperUpRight,BrowDownLeft,BrowDownRight,BrowInnerUp,BrowOuterUpLeft,BrowOuterUpRight,CheekPuff,CheekSquintLeft,CheekSquintRight,NoseSneerLeft,NoseSneerRight,TongueOut,HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll";

    #[test]
    fn rows_are_what_live_link_face_writes() {
        let mapping = ArkitMapping::load(&data()).unwrap();
        let mut seq = FapSequence::new("ntsc", 30000.0 / 1001.0);
        for k in 0..40 {
            let mut f = fba::FapFrame::default();
            f.set(3, 10.0 * k as f32);
            f.set(23, 50.0);
            seq.frames.push(f);
        }
        let csv = live_link_csv(&mapping.rig, &mapping.model, &mapping.engine, &seq).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], LIVE_LINK_FACE_HEADER);
        assert_eq!(lines.len(), 41);
        let mut subframes = std::collections::BTreeSet::new();
        for (k, l) in lines[1..].iter().enumerate() {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), 2 + 61, "row {k}");
            assert_eq!(cells[1], "61", "row {k}: BlendShapeCount");
            assert_eq!(cells[0], live_link_timecode(k, seq.fps as f64));
            subframes.insert(cells[0].rsplit('.').next().unwrap().to_string());
            // LeftEyeYaw is FAP 23 in radians
            let yaw: f64 = cells[2 + 52 + 3].parse().unwrap();
            assert!((yaw - 50.0 * mapping.engine.fapu.au as f64).abs() < 1e-5, "{yaw}");
        }
        assert!(subframes.len() > 30, "subframes follow the true time: {subframes:?}");
    }

    #[test]
    fn timecodes_count_whole_rate_frames_with_subframes_from_the_true_time() {
        assert_eq!(live_link_timecode(0, 25.0), "00:00:00:00.000");
        assert_eq!(live_link_timecode(24, 25.0), "00:00:00:24.000");
        assert_eq!(live_link_timecode(25 * 3661 + 7, 25.0), "01:01:01:07.000");
        // 29.97 fps counts 30 timecode frames a second; frame k lies k·0.001 frames later
        let ntsc = 30000.0 / 1001.0;
        assert_eq!(live_link_timecode(1, ntsc), "00:00:00:01.001");
        assert_eq!(live_link_timecode(30, ntsc), "00:00:01:00.030");
        assert_eq!(live_link_timecode(500, ntsc), "00:00:16:20.500");
        // 60 fps capture on a 60 fps timecode; 50 fps on 50
        assert_eq!(live_link_timecode(61, 60.0), "00:00:01:01.000");
        // a rate between whole numbers: subframes carry the rest
        assert_eq!(live_link_timecode(2, 24.5), "00:00:00:02.041");
    }

    #[test]
    fn cheek_lift_is_cheek_squint_and_only_cheek_puff_puffs() {
        let mapping = ArkitMapping::load(&data()).unwrap();
        let col = |name: &str| LIVE_LINK_SHAPES.iter().position(|n| *n == name).unwrap();
        let mut lift = fba::FapFrame::default();
        lift.set(41, 300.0);
        lift.set(42, 300.0);
        let w = mapping.weights(&lift);
        assert!(
            w[col("CheekSquintLeft")] > 0.1 && w[col("CheekSquintRight")] > 0.1,
            "cheek lift: CheekSquint {} {}",
            w[col("CheekSquintLeft")],
            w[col("CheekSquintRight")]
        );
        assert_eq!(w[col("CheekPuff")], 0.0, "cheek lift is not a puff");
        let mut puff = fba::FapFrame::default();
        puff.set(39, 300.0);
        puff.set(40, 300.0);
        let w = mapping.weights(&puff);
        assert!(w[col("CheekPuff")] > 0.1, "cheek puff: CheekPuff {}", w[col("CheekPuff")]);
        assert_eq!(w[col("CheekSquintLeft")] + w[col("CheekSquintRight")], 0.0);
        // joy raises the cheeks and does not puff them
        let w = mapping.weights(&crate::highlevel::expression_frame(1, 1.0));
        assert_eq!(w[col("CheekPuff")], 0.0, "joy");
        eprintln!(
            "joy: CheekSquint {:.3} {:.3}, MouthSmile {:.3} {:.3}",
            w[col("CheekSquintLeft")],
            w[col("CheekSquintRight")],
            w[col("MouthSmileLeft")],
            w[col("MouthSmileRight")]
        );
    }

    #[test]
    fn raised_lids_are_eye_wide_and_closed_lids_a_blink_never_a_look() {
        let mapping = ArkitMapping::load(&data()).unwrap();
        let col = |name: &str| LIVE_LINK_SHAPES.iter().position(|n| *n == name).unwrap();
        let looks = ["EyeLookUpLeft", "EyeLookUpRight", "EyeLookDownLeft", "EyeLookDownRight"];
        let mut wide = fba::FapFrame::default();
        wide.set(19, -200.0);
        wide.set(20, -200.0);
        let w = mapping.weights(&wide);
        eprintln!(
            "upper lids -200 IRISD: EyeWide {:.3} {:.3}",
            w[col("EyeWideLeft")],
            w[col("EyeWideRight")]
        );
        assert!(w[col("EyeWideLeft")] > 0.05 && w[col("EyeWideRight")] > 0.05, "{w:?}");
        assert!(looks.iter().all(|n| w[col(n)] == 0.0), "{w:?}");
        let mut closed = fba::FapFrame::default();
        closed.set(19, 900.0);
        closed.set(20, 900.0);
        let w = mapping.weights(&closed);
        eprintln!(
            "upper lids 900 IRISD: EyeBlink {:.3} {:.3}",
            w[col("EyeBlinkLeft")],
            w[col("EyeBlinkRight")]
        );
        assert!(w[col("EyeBlinkLeft")] > 0.5 && w[col("EyeBlinkRight")] > 0.5, "{w:?}");
        assert_eq!(w[col("EyeWideLeft")] + w[col("EyeWideRight")], 0.0);
        assert!(looks.iter().all(|n| w[col(n)] == 0.0), "{w:?}");
    }

    #[test]
    fn lowered_corners_frown_and_raised_corners_smile() {
        let mapping = ArkitMapping::load(&data()).unwrap();
        let col = |name: &str| LIVE_LINK_SHAPES.iter().position(|n| *n == name).unwrap();
        for (value, on, off) in [(-150.0, "Frown", "Smile"), (150.0, "Smile", "Frown")] {
            let mut f = fba::FapFrame::default();
            for n in [12, 13, 59, 60] {
                f.set(n, value);
            }
            let w = mapping.weights(&f);
            let (l, r) = (format!("Mouth{on}Left"), format!("Mouth{on}Right"));
            eprintln!("corners {value} MNS: {l} {:.3}, {r} {:.3}", w[col(&l)], w[col(&r)]);
            assert!(w[col(&l)] > 0.05 && w[col(&r)] > 0.05, "corners {value}: {w:?}");
            assert_eq!(w[col(&format!("Mouth{off}Left"))] + w[col(&format!("Mouth{off}Right"))], 0.0);
        }
    }
}
