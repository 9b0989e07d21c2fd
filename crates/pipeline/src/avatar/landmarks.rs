//! Where the 68 iBUG landmarks lie on each face model: the vertices (or surface points) the avatar's
//! landmarks are read from.
//!
//! | model | the 68 points |
//! |---|---|
//! | `canonical` (`mediapipe-canonical`) | the MediaPipe mesh vertices of [`track::mesh::ibug::IBUG68_FROM_MESH`] (the canonical model has the mesh's topology) |
//! | `james` (`menpo3d-james`) | the scan's own 68 landmarks (`james.ljson`), brought to the MPEG-4 frame and snapped to its surface ([`animate::FaceModel::snap_landmarks68`]) |
//! | `arkit` (`arkit-neutral`) | the 68 vertices of `ARKit_landmarks.txt` |
//! | a personal GLB (`personal-<generic>`) | the generic face's points, as vertex weights: personalising keeps the skin's vertex order |
//!
//! Candide-3 and OBJ models have no 68-point landmark set; asking for theirs is an error that names
//! the model and says what is missing.

use std::path::Path;

use animate::{BoundPoint, FaceModel};

use crate::error::{Error, Result};

/// The 68 landmark points of a model, in iBUG order.
#[derive(Clone, Debug)]
pub struct LandmarkBinding {
    /// One point per iBUG landmark 0..67.
    pub points: Vec<BoundPoint>,
    /// Where they came from, for reports.
    pub source: String,
}

fn missing(model: &FaceModel, why: &str) -> Error {
    Error::Input(format!(
        "model {:?} has no iBUG-68 landmark binding ({why}): the avatar's landmarks need the 68 \
         landmark vertices, known for canonical, james, arkit and faces personalised from them",
        model.mesh.name
    ))
}

fn vertices(idx: &[u32]) -> Vec<BoundPoint> {
    idx.iter().map(|&v| BoundPoint::Vertex { vertex: v }).collect()
}

fn generic(name: &str, model: &FaceModel, data: &Path) -> Result<(Vec<BoundPoint>, String)> {
    match name {
        "mediapipe-canonical" => {
            let idx: Vec<u32> = track::mesh::ibug::IBUG68_FROM_MESH.iter().map(|&v| v as u32).collect();
            Ok((vertices(&idx), "MediaPipe mesh vertices (track::mesh::ibug)".into()))
        }
        "menpo3d-james" => {
            let path = data.join("models3d/menpo3d-james/james.ljson");
            let lms = animate::models::read_menpo_ljson68(&path)?;
            let t = animate::models::frontalise(&lms);
            let lms: Vec<[f32; 3]> = lms.iter().map(|p| t.apply(*p)).collect();
            // on the scan itself: snap there, then keep vertex weights (valid on a personal copy)
            let scan = if model.mesh.name == name { None } else { Some(FaceModel::james(data)?) };
            let on = scan.as_ref().unwrap_or(model);
            let points = on
                .snap_landmarks68(&lms)
                .into_iter()
                .map(|b| {
                    let w = b.weights(&on.mesh);
                    BoundPoint::Blend {
                        vertices: w.iter().map(|x| x.0).collect(),
                        weights: w.iter().map(|x| x.1).collect(),
                    }
                })
                .collect();
            Ok((points, format!("{} snapped to the scan", path.display())))
        }
        "arkit-neutral" => {
            let path = data.join("models3d/arkit/ARKit_landmarks.txt");
            let text = std::fs::read_to_string(&path)
                .map_err(|e| Error::Input(format!("{}: cannot read: {e}", path.display())))?;
            let idx = text
                .split_whitespace()
                .enumerate()
                .map(|(i, s)| {
                    s.parse::<u32>().map_err(|_| {
                        Error::Input(format!(
                            "{}: entry {}: expected a vertex index, found {s:?}",
                            path.display(),
                            i + 1
                        ))
                    })
                })
                .collect::<Result<Vec<u32>>>()?;
            Ok((vertices(&idx), path.display().to_string()))
        }
        other => Err(missing(model, &format!("no 68-point landmark set is known for {other:?}"))),
    }
}

/// The 68 landmark points of `model` (`data`: the shared data folder, for the files some models
/// read them from).
pub fn landmark_binding(model: &FaceModel, data: &Path) -> Result<LandmarkBinding> {
    let name = model.mesh.name.as_str();
    let base = name.strip_prefix("personal-").or_else(|| name.strip_prefix("self-")).unwrap_or(name);
    let (points, source) = generic(base, model, data)?;
    if points.len() != 68 {
        return Err(missing(model, &format!("{source} holds {} points, not 68", points.len())));
    }
    let skin = model.skin_vertices as u32;
    for (i, p) in points.iter().enumerate() {
        if let Some(v) = p.weights(&model.mesh).iter().map(|w| w.0).find(|&v| v >= skin) {
            return Err(missing(
                model,
                &format!("landmark {i} is vertex {v} of {base}, but the mesh has {skin} skin vertices"),
            ));
        }
    }
    let source = if base == name { source } else { format!("{source}, on the personal copy of {base}") };
    Ok(LandmarkBinding { points, source })
}
