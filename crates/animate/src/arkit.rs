//! FAPs ↔ ARKit-52 blendshape weights (the CSV layout of Epic's Live Link Face app).
//!
//! The ARKit-topology neutral face (`shared/data/models3d/arkit`, bound to MPEG-4 feature points from
//! its 68 landmark vertices, see [`crate::models`]) is deformed by a FAP frame with the FAP engine;
//! the 51 ARKit blendshape targets of the same mesh (all but `tongueOut`) are then fitted to that
//! displacement field by bounded non-negative least squares, `min ‖A w − d‖²` with `0 ≤ w ≤ 1`,
//! solved by projected coordinate descent on the normal equations. Head and eye rotations (FAPs
//! 48–50, 23–26) are not blendshapes: they go to the HeadYaw/HeadPitch/HeadRoll and
//! Left/RightEyeYaw/Pitch columns in radians, keeping the MPEG-4 signs (positive yaw = towards the
//! subject's left; ARKit's own sign conventions are not applied). [`read_live_link_csv`] maps such a
//! CSV back to FAPs: the blendshapes are applied to the ARKit mesh and each FAP is read off the
//! motion of its feature point along the FAP's direction, in FAPU.

use crate::deform::FapEngine;
use crate::error::{AnimateError, Result};
use crate::mesh::{read_obj, sub};
use crate::models::FaceModel;
use fba::FapSequence;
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
        let k = self.deltas.len();
        let atb: Vec<f64> = self
            .deltas
            .iter()
            .map(|s| s.iter().zip(d).map(|(a, b)| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) as f64).sum())
            .collect();
        let mut w = vec![0.0f64; k];
        for _ in 0..300 {
            let mut change = 0.0f64;
            for j in 0..k {
                let diag = self.ata[j * k + j];
                if diag <= 0.0 {
                    continue;
                }
                let g: f64 = (0..k).map(|i| self.ata[j * k + i] * w[i]).sum::<f64>() - atb[j];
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
    for n in LIVE_LINK_SHAPES {
        out.push(',');
        out.push_str(n);
    }
    out.push_str(",HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll\n");
    let mut pos = vec![];
    let au = engine.fapu.au as f64;
    for (k, f) in crate::player::held_frames(seq).iter().enumerate() {
        let mut warn = vec![];
        let mut v = engine.effective_values(f, &mut warn);
        let angles: Vec<f32> = [49usize, 48, 50, 23, 25, 24, 26].iter().map(|&n| v[n]).collect();
        for n in [23usize, 24, 25, 26, 48, 49, 50] {
            v[n] = 0.0;
        }
        engine.deform_values(&v, &mut pos);
        let d: Vec<[f32; 3]> =
            (0..model.skin_vertices).map(|i| sub(pos[i], model.mesh.positions[i])).collect();
        let w = rig.fit(&d);
        // timecode hh:mm:ss:ff.mmm at the sequence rate
        let t = k as f64 / seq.fps as f64;
        let (hh, mm, ss) = ((t / 3600.0) as u32, ((t / 60.0) as u32) % 60, (t as u32) % 60);
        let ff = k as u32 % (seq.fps.round().max(1.0) as u32);
        out.push_str(&format!("{hh:02}:{mm:02}:{ss:02}:{ff:02}.000,52"));
        for name in LIVE_LINK_SHAPES {
            let x = rig.names.iter().position(|n| n == name).map(|i| w[i]).unwrap_or(0.0);
            out.push_str(&format!(",{x:.4}"));
        }
        let ang = |x: f32| x as f64 * au;
        out.push_str(&format!(
            ",{:.5},{:.5},{:.5},{:.5},{:.5},0,{:.5},{:.5},0\n",
            ang(angles[0]),
            ang(angles[1]),
            ang(angles[2]),
            ang(angles[3]),
            ang(angles[4]),
            ang(angles[5]),
            ang(angles[6])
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
}
