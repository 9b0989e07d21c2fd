//! Headerless raw frames (rgb24 or 8-bit gray) on a byte stream, e.g. stdin for live use.

use std::io::Read;
use std::path::PathBuf;
use std::str::FromStr;

use super::frame::{read_full, Frame, FrameSource, OpenOptions, VideoInfo};
use crate::error::VideoError;

/// Pixel layout of raw frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RawFormat {
    /// 3 bytes per pixel, R G B, rows top to bottom.
    Rgb24,
    /// 1 byte per pixel.
    Gray8,
}

/// Size and layout of raw frames: parsed from `WxH` (rgb24) or `WxH:gray` / `WxH:rgb24`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawSpec {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Pixel layout.
    pub format: RawFormat,
}

/// A raw frame spec that is not `WxH`, `WxH:rgb24` or `WxH:gray`; holds the text found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RawSpecError {
    /// The text that did not parse.
    pub found: String,
}

impl std::fmt::Display for RawSpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "expected WxH, WxH:rgb24 or WxH:gray, found {:?}", self.found)
    }
}

impl std::error::Error for RawSpecError {}

impl FromStr for RawSpec {
    type Err = RawSpecError;

    fn from_str(s: &str) -> Result<Self, RawSpecError> {
        let bad = || RawSpecError { found: s.to_string() };
        let (size, fmt) = s.split_once(':').unwrap_or((s, "rgb24"));
        let (w, h) = size.split_once(['x', 'X']).ok_or_else(bad)?;
        let width = w.trim().parse().map_err(|_| bad())?;
        let height = h.trim().parse().map_err(|_| bad())?;
        let format = match fmt.trim().to_ascii_lowercase().as_str() {
            "rgb24" | "rgb" => RawFormat::Rgb24,
            "gray" | "grey" | "gray8" => RawFormat::Gray8,
            _ => return Err(bad()),
        };
        Ok(RawSpec { width, height, format })
    }
}

pub(super) struct RawSource {
    name: PathBuf,
    reader: Box<dyn Read + Send>,
    spec: RawSpec,
    fps: f64,
    index: usize,
    finished: bool,
}

impl RawSource {
    pub(super) fn new(
        reader: Box<dyn Read + Send>,
        name: &str,
        spec: RawSpec,
        opts: &OpenOptions,
    ) -> Result<(VideoInfo, Self), VideoError> {
        let name = PathBuf::from(name);
        opts.check_size(&name, spec.width as u64, spec.height as u64)?;
        if !(opts.fps.is_finite() && opts.fps > 0.0) {
            return Err(VideoError::Invalid {
                path: name,
                message: format!("frame rate {} is not positive", opts.fps),
            });
        }
        let info = VideoInfo { width: spec.width, height: spec.height, fps: opts.fps, frames: None };
        Ok((info, RawSource { name, reader, spec, fps: opts.fps, index: 0, finished: false }))
    }
}

impl FrameSource for RawSource {
    fn next_frame(&mut self, warnings: &mut Vec<String>) -> Option<Result<Frame, VideoError>> {
        if self.finished {
            return None;
        }
        let (w, h) = (self.spec.width, self.spec.height);
        let channels = match self.spec.format {
            RawFormat::Rgb24 => 3,
            RawFormat::Gray8 => 1,
        };
        let mut buf = vec![0u8; w as usize * h as usize * channels];
        let got = match read_full(&mut *self.reader, &mut buf) {
            Ok(n) => n,
            Err(source) => {
                self.finished = true;
                return Some(Err(VideoError::Io { path: self.name.clone(), source }));
            }
        };
        if got < buf.len() {
            self.finished = true;
            if got > 0 {
                warnings.push(format!(
                    "{}: frame {} is incomplete ({got} of {} bytes); stopped after {} whole frames",
                    self.name.display(),
                    self.index,
                    buf.len(),
                    self.index
                ));
            }
            if self.index == 0 {
                return Some(Err(VideoError::NoFrames { path: self.name.clone() }));
            }
            return None;
        }
        let image = match self.spec.format {
            RawFormat::Rgb24 => image::RgbImage::from_raw(w, h, buf),
            RawFormat::Gray8 => {
                image::GrayImage::from_raw(w, h, buf).map(|g| image::DynamicImage::ImageLuma8(g).to_rgb8())
            }
        };
        let Some(image) = image else {
            self.finished = true;
            return Some(Err(VideoError::Invalid {
                path: self.name.clone(),
                message: "frame buffer size mismatch".into(),
            }));
        };
        let f = Frame { index: self.index, time_s: self.index as f64 / self.fps, image };
        self.index += 1;
        Some(Ok(f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs() {
        assert_eq!(
            "640x480".parse::<RawSpec>(),
            Ok(RawSpec { width: 640, height: 480, format: RawFormat::Rgb24 })
        );
        assert_eq!("4X2:gray".parse::<RawSpec>().map(|s| s.format), Ok(RawFormat::Gray8));
        assert!("640".parse::<RawSpec>().is_err());
        assert!("640x480:yuv".parse::<RawSpec>().is_err());
        assert!("-1x2".parse::<RawSpec>().is_err());
    }
}
