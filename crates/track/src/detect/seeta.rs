//! SeetaFace frontal face detector (funnel-structured cascade: LAB boosted classifiers, then SURF MLPs)
//! through the pure-Rust `rustface` port. The model `models/seeta_fd_frontal_v1.0.bin` is the file that
//! ships inside the `rustface` 0.1.7 crate (BSD-2-Clause, VIPL/ICT-CAS; licence beside it), compiled in.

use image::GrayImage;

use super::{sort_largest_first, Detection, FaceDetector};
use crate::landmarks::FaceBox;

static MODEL: &[u8] = include_bytes!("../../models/seeta_fd_frontal_v1.0.bin");

/// Search parameters of the SeetaFace detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeetaParams {
    /// Smallest face side searched, in pixels (≥ 20).
    pub min_face: u32,
    /// Score threshold (the SeetaFace authors suggest values between 0.95 and 4.5).
    pub score_threshold: f64,
    /// Ratio between pyramid levels, in (0.1, 0.99).
    pub pyramid_scale: f32,
    /// Sliding-window step in pixels.
    pub step: u32,
}

impl Default for SeetaParams {
    fn default() -> Self {
        SeetaParams { min_face: 20, score_threshold: 2.0, pyramid_scale: 0.8, step: 4 }
    }
}

/// The SeetaFace detector with the model compiled in.
pub struct SeetaDetector {
    inner: Box<dyn rustface::Detector>,
    params: SeetaParams,
}

impl std::fmt::Debug for SeetaDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SeetaDetector").field("params", &self.params).finish()
    }
}

impl SeetaDetector {
    /// The detector with [`SeetaParams::default`].
    pub fn new() -> Result<Self, std::io::Error> {
        Self::with_params(SeetaParams::default())
    }

    /// The detector with the given parameters (clamped to the ranges rustface accepts).
    pub fn with_params(params: SeetaParams) -> Result<Self, std::io::Error> {
        let model = rustface::read_model(MODEL)?;
        let mut inner = rustface::create_detector_with_model(model);
        let params = SeetaParams {
            min_face: params.min_face.max(20),
            score_threshold: if params.score_threshold > 0.0 { params.score_threshold } else { 0.01 },
            pyramid_scale: params.pyramid_scale.clamp(0.11, 0.98),
            step: params.step.max(1),
        };
        inner.set_min_face_size(params.min_face);
        inner.set_score_thresh(params.score_threshold);
        inner.set_pyramid_scale_factor(params.pyramid_scale);
        inner.set_slide_window_step(params.step, params.step);
        Ok(SeetaDetector { inner, params })
    }

    pub fn params(&self) -> SeetaParams {
        self.params
    }
}

/// The detector's 40-px base window: smaller images cannot hold a face it can find.
const MIN_IMAGE_SIDE: u32 = 40;

impl FaceDetector for SeetaDetector {
    fn name(&self) -> &'static str {
        "seeta"
    }

    fn detect(&mut self, image: &GrayImage) -> Vec<Detection> {
        let (w, h) = image.dimensions();
        if w < MIN_IMAGE_SIDE || h < MIN_IMAGE_SIDE || w.min(h) < self.params.min_face {
            return Vec::new();
        }
        let data = rustface::ImageData::new(image.as_raw(), w, h);
        let mut faces: Vec<Detection> = self
            .inner
            .detect(&data)
            .into_iter()
            .map(|f| {
                let b = f.bbox();
                Detection {
                    face: FaceBox {
                        left: b.x() as f32,
                        top: b.y() as f32,
                        width: b.width() as f32,
                        height: b.height() as f32,
                    },
                    score: f.score() as f32,
                }
            })
            .collect();
        sort_largest_first(&mut faces);
        faces
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_and_blank_images_give_no_faces() {
        let mut d = SeetaDetector::new().unwrap();
        for (w, h) in [(0, 0), (1, 1), (39, 200), (40, 40), (64, 48)] {
            assert!(d.detect(&GrayImage::new(w, h)).is_empty(), "{w}x{h}");
        }
    }
}
