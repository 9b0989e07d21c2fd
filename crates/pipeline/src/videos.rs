//! The result videos of a run (paper §VII, Fig. 9): the source with its landmarks (`overlay.mp4`),
//! and that beside the face animated by the recovered FAPs (`side_by_side.mp4`), composited by
//! `animate::compose::side_by_side`. Frames without a face get a red border on the left.

use std::path::Path;
use std::time::Instant;

use fba::FapSequence;
use track::tracker::{draw_overlay, Track};
use track::video::{VideoReader, VideoWriter};

use crate::error::{input, Error, Result};
use crate::progress::{Progress, Stage};
use crate::summary::StageTime;

/// Scale `img` to `height` rows, keeping its aspect ratio, with an even width of at least 2.
pub fn scale_to_height(img: &image::RgbImage, height: u32) -> image::RgbImage {
    let (w, h) = img.dimensions();
    let width = ((w as f64 * height as f64 / h.max(1) as f64).round() as u32).max(2) & !1;
    image::imageops::resize(img, width, height, image::imageops::FilterType::Triangle)
}

/// Paint a red border (1/40 of the shorter side, at least 2 pixels) round `img`: the mark of a
/// frame without a face.
pub fn red_border(img: &mut image::RgbImage) {
    let (w, h) = img.dimensions();
    let t = (w.min(h) / 40).max(2);
    for (x, y, p) in img.enumerate_pixels_mut() {
        if x < t || y < t || x + t >= w || y + t >= h {
            *p = image::Rgb([220, 30, 30]);
        }
    }
}

fn to_frame(img: image::RgbImage) -> animate::Frame {
    let (width, height) = img.dimensions();
    animate::Frame { width, height, rgb: img.into_raw() }
}

/// What to render and where.
pub struct VideoJob<'a> {
    /// The track of the video (its smoothed landmarks are drawn).
    pub track: &'a Track,
    /// The FAPs that animate the face, one frame per track frame.
    pub faps: &'a FapSequence,
    /// The face model.
    pub model: &'a animate::FaceModel,
    /// Its FAP engine.
    pub engine: &'a animate::FapEngine,
    /// Height of the rendered face and of the side-by-side video.
    pub size: u32,
    /// Where to write the overlay video, if at all.
    pub overlay: Option<&'a Path>,
    /// Where to write the side-by-side video, if at all.
    pub side_by_side: Option<&'a Path>,
    /// The file whose sound both videos carry (the source video; `None` for frames from a folder
    /// or a stream). Its first audio stream is cut to the track's length; a file without sound
    /// gives silent videos.
    pub audio: Option<&'a Path>,
}

/// Decode `reader` (the video of `job.track`, opened again) and write the videos of `job` frame by
/// frame. Reports [`Stage::Render`] to `progress`.
pub fn render_videos(
    reader: &mut VideoReader,
    job: &VideoJob<'_>,
    progress: &mut dyn Progress,
) -> Result<StageTime> {
    let t0 = Instant::now();
    let info = reader.info().clone();
    let track = job.track;
    let audio = job.audio.map(|a| (a, track.frames.len() as f64 / track.fps));
    let mut overlay = match job.overlay {
        Some(p) => Some((
            p,
            VideoWriter::create_with_audio(p, info.width, info.height, track.fps, audio).map_err(input)?,
        )),
        None => None,
    };
    let size = job.size;
    let opts = animate::RenderOptions { width: size, height: size, ..Default::default() };
    let mut renderer = animate::Renderer::new(opts);
    let camera = animate::player::face_camera(job.model, 1.0);
    let held = animate::player::held_frames(job.faps);
    progress.start(Stage::Render, Some(track.frames.len()));
    let mut writer: Option<VideoWriter> = None;
    let mut pos = Vec::new();
    let mut n = 0;
    for (k, tf) in track.frames.iter().enumerate() {
        let Some(Ok(f)) = reader.next() else { break };
        let mut src = f.image;
        draw_overlay(&mut src, tf);
        if let Some((p, w)) = overlay.as_mut() {
            w.write(&src).map_err(|e| Error::Input(format!("{}: frame {k}: {e}", p.display())))?;
        }
        if let Some(out) = job.side_by_side {
            let mut src = scale_to_height(&src, size);
            if tf.landmarks.is_none() {
                red_border(&mut src);
            }
            let fap = held.get(k).cloned().unwrap_or_default();
            job.engine.deform(&fap, &mut pos);
            let face = renderer.render(&job.model.mesh, &pos, &camera);
            let canvas = animate::compose::side_by_side(&to_frame(src), &face, [0, 0, 0]);
            let canvas = image::RgbImage::from_raw(canvas.width, canvas.height, canvas.rgb)
                .ok_or_else(|| Error::Internal("composited frame has the wrong size".into()))?;
            if writer.is_none() {
                writer = Some(
                    VideoWriter::create_with_audio(out, canvas.width(), canvas.height(), track.fps, audio)
                        .map_err(input)?,
                );
            }
            if let Some(w) = writer.as_mut() {
                w.write(&canvas).map_err(|e| Error::Input(format!("{}: frame {k}: {e}", out.display())))?;
            }
        }
        n += 1;
        progress.frame();
    }
    progress.finish();
    if let Some((_, w)) = overlay {
        w.finish().map_err(input)?;
    }
    if let Some(w) = writer {
        w.finish().map_err(input)?;
    }
    Ok(StageTime::new(t0.elapsed().as_secs_f64(), n))
}
