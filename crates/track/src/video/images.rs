//! A folder of still images read as a video, in natural name order (`f2.png` before `f10.png`).
//!
//! Every image is one frame, so frame numbers stay the images' places in that order. An image that
//! cannot be used — not an image, undecodable, or of another size than the first readable one — keeps
//! its place as a black frame (a frame without a face downstream) and is named in a warning; a JPEG
//! without its end-of-image marker (a truncated file) is decoded as far as it goes, with a warning.
//! The size of the video is that of the first image whose header reads.

use std::path::{Path, PathBuf};

use super::frame::{Frame, FrameSource, OpenOptions, VideoInfo};
use crate::error::VideoError;

const EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "ppm", "pgm", "pnm", "pbm", "bmp"];

/// Compares names with runs of digits taken as numbers, so `img9` sorts before `img10`.
pub(crate) fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (&a[..da], &b[..db]);
                let strip = |n: &[u8]| {
                    let z = n.iter().take_while(|&&c| c == b'0').count();
                    n[z..].to_vec()
                };
                let (sa, sb) = (strip(na), strip(nb));
                let ord = sa.len().cmp(&sb.len()).then(sa.cmp(&sb)).then(da.cmp(&db));
                if ord != Ordering::Equal {
                    return ord;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

pub(super) struct ImageSequence {
    files: Vec<PathBuf>,
    width: u32,
    height: u32,
    fps: f64,
    index: usize,
    opts: OpenOptions,
}

impl ImageSequence {
    pub(super) fn open(dir: &Path, opts: &OpenOptions) -> Result<(VideoInfo, Self), VideoError> {
        let io = |source| VideoError::Io { path: dir.to_path_buf(), source };
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.is_file()
                    && p.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort_by(|a, b| {
            let name = |p: &PathBuf| p.file_name().map(|n| n.to_string_lossy().into_owned());
            natural_cmp(&name(a).unwrap_or_default(), &name(b).unwrap_or_default())
        });
        if files.is_empty() {
            return Err(VideoError::NoFrames { path: dir.to_path_buf() });
        }
        let mut first_error = None;
        let mut size = None;
        for f in &files {
            match Self::dimensions(f, opts) {
                Ok(d) => {
                    size = Some(d);
                    break;
                }
                // too large is refused outright; an unreadable image is looked past
                Err(e @ VideoError::TooLarge { .. }) => return Err(e),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        let Some((width, height)) = size else {
            return Err(first_error.unwrap_or(VideoError::NoFrames { path: dir.to_path_buf() }));
        };
        let info = VideoInfo { width, height, fps: opts.fps, frames: Some(files.len()) };
        Ok((info, ImageSequence { files, width, height, fps: opts.fps, index: 0, opts: opts.clone() }))
    }

    /// Reads only the image header, so a huge declared size is refused before decoding.
    fn dimensions(path: &Path, opts: &OpenOptions) -> Result<(u32, u32), VideoError> {
        let (w, h) = image::image_dimensions(path).map_err(|e| VideoError::Invalid {
            path: path.to_path_buf(),
            message: format!("not a readable image: {e}"),
        })?;
        opts.check_size(path, w as u64, h as u64)?;
        Ok((w, h))
    }
}

/// Whether a JPEG file lacks its end-of-image marker (FF D9, possibly followed by padding): the sign
/// of a file cut short, which decoders fill in without an error.
fn jpeg_is_truncated(path: &Path) -> bool {
    let is_jpeg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "jpg" | "jpeg"));
    if !is_jpeg {
        return false;
    }
    let Ok(bytes) = std::fs::read(path) else { return false };
    let end = bytes.iter().rposition(|&b| b != 0 && b != b'\n' && b != b'\r').map_or(0, |i| i + 1);
    !(end >= 2 && bytes[end - 2] == 0xFF && bytes[end - 1] == 0xD9)
}

impl FrameSource for ImageSequence {
    fn next_frame(&mut self, warnings: &mut Vec<String>) -> Option<Result<Frame, VideoError>> {
        let path = self.files.get(self.index)?.clone();
        let index = self.index;
        let result = (|| {
            let (w, h) = Self::dimensions(&path, &self.opts)?;
            if (w, h) != (self.width, self.height) {
                return Err(VideoError::Invalid {
                    path: path.clone(),
                    message: format!(
                        "frame {} is {w}x{h}, but the first image is {}x{}",
                        self.index, self.width, self.height
                    ),
                });
            }
            let img = image::open(&path).map_err(|e| VideoError::Invalid {
                path: path.clone(),
                message: format!("frame {}: cannot decode: {e}", self.index),
            })?;
            if jpeg_is_truncated(&path) {
                warnings.push(format!(
                    "frame {index} ({}): the JPEG is truncated (no end-of-image marker); decoded as far as it goes",
                    path.display()
                ));
            }
            Ok(Frame { index, time_s: index as f64 / self.fps, image: img.to_rgb8() })
        })();
        self.index += 1;
        let frame = match result {
            Ok(f) => f,
            // too large is refused: a black frame that size is what the limit prevents
            Err(e @ VideoError::TooLarge { .. }) => return Some(Err(e)),
            Err(e) => {
                let e = e.to_string();
                warnings.push(format!("frame {index}: {}; kept as a black frame (no face)", e.trim_end()));
                let image = image::RgbImage::new(self.width, self.height);
                Frame { index, time_s: index as f64 / self.fps, image }
            }
        };
        Some(Ok(frame))
    }
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;

    #[test]
    fn natural_order() {
        let mut v = vec!["f10.png", "f2.png", "f1.png", "f02.png", "a.png", "f1b.png"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["a.png", "f1.png", "f1b.png", "f2.png", "f02.png", "f10.png"]);
    }
}
