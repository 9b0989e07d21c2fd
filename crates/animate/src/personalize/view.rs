//! The frames a personal face is fitted and textured from (paper §VII): each frame's pinhole camera
//! in the subject's face frame — the head pose of that frame and the camera's intrinsics — with its
//! image and tracked landmarks, and the similarity between the subject's frame and the model's.

use crate::mesh::Similarity;
use image::RgbImage;
use serde::Serialize;

/// A pinhole camera looking at the subject in one frame: subject face frame (x to the subject's
/// left, y up, z towards the viewer) → camera frame (x right, y down, z forward) → pixel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewCamera {
    /// Face → camera rotation (rows).
    pub rotation: [[f32; 3]; 3],
    /// Face → camera translation.
    pub translation: [f32; 3],
    /// Focal length, pixels.
    pub focal: f32,
    /// Principal point, pixels.
    pub principal: [f32; 2],
}

impl ViewCamera {
    /// A face-frame point in the camera frame.
    pub fn to_camera(&self, q: [f32; 3]) -> [f32; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|k| r[k][0] * q[0] + r[k][1] * q[1] + r[k][2] * q[2] + self.translation[k])
    }
    /// Pixel of a camera-frame point (`None` behind the camera).
    pub fn pixel(&self, c: [f32; 3]) -> Option<[f32; 2]> {
        (c[2] > 1e-6).then(|| {
            [self.principal[0] + self.focal * c[0] / c[2], self.principal[1] + self.focal * c[1] / c[2]]
        })
    }
    /// Pixel of a face-frame point.
    pub fn project(&self, q: [f32; 3]) -> Option<[f32; 2]> {
        self.pixel(self.to_camera(q))
    }
    /// The camera centre in the face frame.
    pub fn centre(&self) -> [f32; 3] {
        let (r, t) = (&self.rotation, self.translation);
        [0, 1, 2].map(|k| -(r[0][k] * t[0] + r[1][k] * t[1] + r[2][k] * t[2]))
    }
}

/// One frame the face is textured from.
pub struct View<'a> {
    /// The frame.
    pub image: &'a RgbImage,
    /// Its camera in the subject's face frame (the head pose and the intrinsics).
    pub camera: ViewCamera,
    /// Its 68 tracked landmarks, pixels: the eye openings and the inner mouth they outline take
    /// nothing from this frame.
    pub landmarks: &'a [[f32; 2]],
    /// A name for reports (e.g. `frame 40, yaw −22°`).
    pub name: String,
}

/// The inverse of a similarity.
pub fn inverse(s: &Similarity) -> Similarity {
    let r = s.rotation;
    let rt = [0, 1, 2].map(|i| [0, 1, 2].map(|j| r[j][i]));
    let k = 1.0 / s.scale;
    let t = s.translation;
    let translation = [0, 1, 2].map(|i| -k * (rt[i][0] * t[0] + rt[i][1] * t[1] + rt[i][2] * t[2]));
    Similarity { rotation: rt, scale: k, translation }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_similarity_and_its_inverse_cancel_and_the_camera_centre_projects_nowhere() {
        let s = Similarity {
            rotation: crate::deform::rotation_yxz(0.3, -0.2, 0.1),
            scale: 2.5,
            translation: [1.0, -2.0, 3.0],
        };
        let i = inverse(&s);
        let p = [0.4, -1.2, 2.0];
        let back = i.apply(s.apply(p));
        assert!(crate::mesh::norm(crate::mesh::sub(back, p)) < 1e-5, "{back:?}");
        let cam = ViewCamera {
            rotation: s.rotation,
            translation: [0.0, 0.0, 500.0],
            focal: 600.0,
            principal: [320.0, 240.0],
        };
        let c = cam.centre();
        assert!(crate::mesh::norm(cam.to_camera(c)) < 1e-3);
        assert!(cam.project(c).is_none());
    }
}
