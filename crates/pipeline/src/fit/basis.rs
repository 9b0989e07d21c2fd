//! The face model as the fit sees it: the 68 landmark points of the neutral model and, per fitted
//! FAP, their displacement per unit FAP value, read from the FAP engine's displacement fields
//! (which are linear in the FAP values, paper §II), so that a frame's landmarks are
//! `neutral + Σ_k θ_k D_k` before the head pose.

// Small fixed-size linear algebra reads clearest with indices.
#![allow(clippy::needless_range_loop)]

use animate::{FaceModel, FapEngine};
use fba::{fap_def, FAP_COUNT};

use super::FIT_FAPS;
use crate::avatar::LandmarkBinding;
use crate::error::{Error, Result};

/// A 3-D point, model units.
pub type P3 = [f64; 3];

/// The linear landmark model of one face.
#[derive(Clone, Debug)]
pub struct LandmarkBasis {
    /// The face model's name, for reports.
    pub model: String,
    /// The 68 landmark points of the neutral face, iBUG order, model frame (MPEG-4: x to the
    /// subject's left, y up, z toward the viewer).
    pub neutral: Vec<P3>,
    /// The fitted FAP numbers, in the order of `displacement` and `bounds`.
    pub faps: Vec<u8>,
    /// Per fitted FAP: the 68 points' displacement per unit FAP value.
    pub displacement: Vec<Vec<P3>>,
    /// Per fitted FAP: the value range the fit keeps to (the standard's default range; a
    /// unidirectional FAP is not negative).
    pub bounds: Vec<(f64, f64)>,
    /// Per landmark: the indices (into `faps`) of the FAPs that move it.
    pub touches: Vec<Vec<usize>>,
    /// Per fitted FAP: the largest landmark displacement per unit value, model units.
    pub reach: Vec<f64>,
}

fn sub(a: P3, b: P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: P3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn to64(p: [f32; 3]) -> P3 {
    [p[0] as f64, p[1] as f64, p[2] as f64]
}

impl LandmarkBasis {
    /// The basis of `model` deformed by `engine`, with the model's 68 landmark points `binding`.
    /// An error names the model when it cannot show a FAP the fit needs for the mouth and eyes.
    pub fn new(model: &FaceModel, engine: &FapEngine, binding: &LandmarkBinding) -> Result<LandmarkBasis> {
        let name = model.mesh.name.clone();
        if binding.points.len() != 68 {
            return Err(Error::Input(format!(
                "model {name:?}: the fit needs 68 landmark points, its binding has {}",
                binding.points.len()
            )));
        }
        let at = |pos: &[[f32; 3]]| -> Vec<P3> {
            binding.points.iter().map(|b| to64(b.position(&model.mesh, pos))).collect()
        };
        let neutral = at(&engine.neutral);
        let (lo, hi) = animate::mesh::bounds(&engine.neutral);
        let size = norm(sub(to64(hi), to64(lo)));
        // a unit that moves a point by well above f32 rounding; the fields are linear
        const PROBE: f32 = 256.0;
        let mut faps = Vec::new();
        let mut displacement = Vec::new();
        let mut bounds = Vec::new();
        let mut pos = Vec::new();
        for &f in FIT_FAPS {
            if engine.basis.get(f as usize).is_none_or(|b| b.is_none()) {
                continue;
            }
            let mut v = [0.0f32; FAP_COUNT + 1];
            v[f as usize] = PROBE;
            engine.deform_values(&v, &mut pos);
            let d: Vec<P3> =
                at(&pos).iter().zip(&neutral).map(|(p, n)| sub(*p, *n).map(|c| c / PROBE as f64)).collect();
            if d.iter().map(|x| norm(*x)).fold(0.0, f64::max) * 1024.0 < 1e-4 * size {
                continue; // moves no landmark
            }
            let def = fap_def(f).ok_or_else(|| Error::Internal(format!("FAP {f} has no definition")))?;
            let max = def.max_abs().unwrap_or(1024.0) as f64;
            let lo = if def.bidirectional == Some(false) { 0.0 } else { -max };
            faps.push(f);
            displacement.push(d);
            bounds.push((lo, max));
        }
        for need in [3u8, 19, 31] {
            if !faps.contains(&need) {
                return Err(Error::Input(format!(
                    "model {name:?}: its FAP engine does not move the landmarks by FAP {need} ({}), \
                     which the fit needs",
                    fap_def(need).map_or("?", |d| d.name)
                )));
            }
        }
        let touches = (0..68)
            .map(|i| (0..faps.len()).filter(|&k| norm(displacement[k][i]) * 1024.0 > 1e-3 * size).collect())
            .collect();
        let reach = displacement.iter().map(|d| d.iter().map(|x| norm(*x)).fold(0.0, f64::max)).collect();
        Ok(LandmarkBasis { model: name, neutral, faps, displacement, bounds, touches, reach })
    }

    /// The 68 points with FAP values `theta` (in the order of [`LandmarkBasis::faps`]) on the
    /// neutral shape `shape` (the model's, or a subject's from [`super::subject`]).
    pub fn deform(&self, shape: &[P3], theta: &[f64], out: &mut Vec<P3>) {
        out.clear();
        out.extend_from_slice(shape);
        for (i, p) in out.iter_mut().enumerate() {
            for &k in &self.touches[i] {
                let d = self.displacement[k][i];
                for c in 0..3 {
                    p[c] += theta[k] * d[c];
                }
            }
        }
    }

    /// The basis of a subject whose face is the model's scaled by `scale` per axis (model frame):
    /// the displacements scale with it, as FAP units scale with the face.
    pub fn scaled(&self, scale: P3) -> LandmarkBasis {
        let mut b = self.clone();
        for d in b.displacement.iter_mut().flatten() {
            for c in 0..3 {
                d[c] *= scale[c];
            }
        }
        for (r, d) in b.reach.iter_mut().zip(&b.displacement) {
            *r = d.iter().map(|x| norm(*x)).fold(0.0, f64::max);
        }
        b
    }

    /// The outer eye-corner distance of a shape (landmarks 36 and 45), model units.
    pub fn eye_corner_distance(shape: &[P3]) -> f64 {
        norm(sub(shape[36], shape[45]))
    }
}
