//! glTF 2.0 binary (GLB) files of a face (Khronos glTF 2.0 §3.7 morph targets, §3.11 animations,
//! §4.4 GLB container): the animation export of paper §VII's display stage ([`export_glb`]) and the
//! model file of a personal face (§V; [`write_glb_model`], [`read_glb_model`]).

mod container;
mod read;
mod write;

pub use container::glb_bytes;
pub use read::read_glb_model;
pub use write::{
    arkit_target_name, build, build_named, build_with_extras, export_glb, export_glb_with, metres_per_unit,
    target_name, write_glb_model, MorphNames,
};

/// What the exporter wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfSummary {
    /// Vertices written (the mesh split at texture seams).
    pub vertices: usize,
    /// Triangles written.
    pub triangles: usize,
    /// Name of each morph target, in target order ([`target_name`]).
    pub morph_names: Vec<String>,
    /// FAP number of each morph target, in target order (0 for an ARKit shape,
    /// [`MorphNames::Arkit`]).
    pub morph_faps: Vec<u8>,
    /// Animation frames.
    pub frames: usize,
    /// Size of the GLB file (0 from [`build`], which writes none).
    pub bytes: usize,
}
