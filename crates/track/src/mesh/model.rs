//! Loading one of MediaPipe's ONNX models into tract, checked against the shapes this module drives.
//!
//! tract-onnx runs the converted models (see `models/mediapipe/NOTICE`): `tract-tflite` refuses the
//! original `.tflite` files (DEQUANTIZE, PRELU), so the models are kept as ONNX. Every check happens at
//! load time, so a missing, truncated or foreign file is reported with its path and the expected shapes
//! before any frame is processed.

use std::path::{Path, PathBuf};

use tract_onnx::prelude::*;

use super::error::MeshError;

/// What a model file must look like: one NHWC float input and float outputs of fixed shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModelSpec {
    /// Human name of the model, used in errors ("face detector").
    pub model: &'static str,
    /// File name inside the model folder.
    pub file: &'static str,
    /// Input shape, batch 1, NHWC.
    pub input: [usize; 4],
    /// Output shapes, in the order [`OnnxModel::run`] returns them.
    pub outputs: &'static [&'static [usize]],
}

impl ModelSpec {
    /// The expected signature as text, for errors.
    pub fn describe(&self) -> String {
        let outs: Vec<String> = self.outputs.iter().map(|s| format!("{s:?}")).collect();
        format!("input {:?} f32, outputs {}", self.input, outs.join(", "))
    }
}

/// How much of tract's optimiser a model is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Optimisation {
    /// Typed and decluttered only: tract's reference kernels.
    Decluttered,
    /// `into_optimized`: constant folding and tract's fused, vectorised kernels.
    Optimized,
    /// [`Optimisation::Optimized`] after each PReLU is made one operation ([`super::prelu`]).
    #[default]
    FusedPrelu,
}

type Plan = std::sync::Arc<TypedRunnableModel>;

/// One loaded model, ready to run on a batch of `batch` inputs.
#[derive(Debug)]
pub struct OnnxModel {
    path: PathBuf,
    spec: ModelSpec,
    batch: usize,
    /// For each entry of `spec.outputs`, the index of the model output of that shape.
    output_order: Vec<usize>,
    plan: Plan,
    /// The plan's run state, kept from one run to the next so that each run reuses its buffers.
    state: std::sync::Mutex<TypedSimpleState>,
}

impl OnnxModel {
    /// Loads `dir/spec.file`, checks its input and output shapes, and prepares it for `batch` inputs
    /// a run.
    pub fn load(dir: &Path, spec: ModelSpec, batch: usize, opt: Optimisation) -> Result<Self, MeshError> {
        let path = dir.join(spec.file);
        let bytes = std::fs::read(&path).map_err(|source| MeshError::Read {
            path: path.clone(),
            model: spec.model,
            source,
        })?;
        let parse_err = |e: TractError| MeshError::Parse {
            path: path.clone(),
            model: spec.model,
            expected: spec.describe(),
            reason: format!("{e:#}"),
        };
        let shape_err = |found: String| MeshError::Shape {
            path: path.clone(),
            model: spec.model,
            expected: spec.describe(),
            found,
        };
        let inference = tract_onnx::onnx().model_for_read(&mut bytes.as_slice()).map_err(parse_err)?;
        let typed = inference.into_typed().map_err(parse_err)?;
        let found = signature(&typed);
        let inputs = typed.input_outlets().map_err(parse_err)?.len();
        if inputs != 1 {
            return Err(shape_err(found));
        }
        let input_fact = typed.input_fact(0).map_err(parse_err)?;
        let input_shape: Option<Vec<usize>> = input_fact.shape.as_concrete().map(|s| s.to_vec());
        if input_fact.datum_type != f32::datum_type() || input_shape.as_deref() != Some(&spec.input[..]) {
            return Err(shape_err(found));
        }
        let mut output_shapes = Vec::new();
        for i in 0..typed.output_outlets().map_err(parse_err)?.len() {
            let f = typed.output_fact(i).map_err(parse_err)?;
            output_shapes.push(f.shape.as_concrete().map(|s| s.to_vec()));
        }
        let mut output_order = Vec::new();
        for want in spec.outputs {
            match output_shapes.iter().position(|s| s.as_deref() == Some(*want)) {
                Some(i) if !output_order.contains(&i) => output_order.push(i),
                _ => return Err(shape_err(found)),
            }
        }
        let typed = if batch == 1 {
            typed
        } else {
            // Re-type the graph with a batch of `batch` inputs.
            let mut shape = spec.input.to_vec();
            shape[0] = batch;
            tract_onnx::onnx()
                .model_for_read(&mut bytes.as_slice())
                .and_then(|m| m.with_input_fact(0, f32::fact(&shape).into()))
                .and_then(|m| m.into_typed())
                .map_err(parse_err)?
        };
        let typed = match opt {
            Optimisation::Decluttered => typed.into_decluttered(),
            Optimisation::Optimized => typed.into_optimized(),
            Optimisation::FusedPrelu => typed.into_decluttered().and_then(|mut m| {
                super::prelu::fuse(&mut m)?;
                m.into_optimized()
            }),
        }
        .map_err(parse_err)?;
        let plan = typed.into_runnable().map_err(parse_err)?;
        let state = std::sync::Mutex::new(plan.spawn().map_err(parse_err)?);
        Ok(OnnxModel { path, spec, batch, output_order, plan, state })
    }

    /// The file this model was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The batch size the model was prepared for.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// Runs the model on `batch` NHWC inputs laid end to end in `input`, and returns the outputs in
    /// the order of the spec, each flattened (batch-major).
    pub fn run(&self, input: &[f32]) -> Result<Vec<Vec<f32>>, MeshError> {
        let run_err =
            |reason: String| MeshError::Run { path: self.path.clone(), model: self.spec.model, reason };
        let mut shape = self.spec.input.to_vec();
        shape[0] = self.batch;
        let tensor = Tensor::from_shape(&shape, input).map_err(|e| run_err(format!("{e:#}")))?;
        let input = tvec!(tensor.into());
        let outputs = match self.state.try_lock() {
            Ok(mut state) => state.run(input),
            // Busy in another thread (or poisoned by a panic there): a state of its own.
            Err(_) => self.plan.run(input),
        }
        .map_err(|e| run_err(format!("{e:#}")))?;
        self.output_order
            .iter()
            .map(|&i| {
                outputs[i]
                    .try_as_plain_ram()
                    .and_then(|v| v.as_slice::<f32>().map(|s| s.to_vec()))
                    .map_err(|e| run_err(format!("{e:#}")))
            })
            .collect()
    }
}

/// The inputs and outputs of a typed model, as text for errors.
fn signature(model: &TypedModel) -> String {
    let facts = |outlets: &[OutletId]| -> Vec<String> {
        outlets
            .iter()
            .map(|o| match model.outlet_fact(*o) {
                Ok(f) => format!("{:?} {:?}", f.shape, f.datum_type),
                Err(_) => "?".into(),
            })
            .collect()
    };
    let ins = model.input_outlets().map(facts).unwrap_or_default();
    let outs = model.output_outlets().map(facts).unwrap_or_default();
    format!("inputs [{}], outputs [{}]", ins.join(", "), outs.join(", "))
}
