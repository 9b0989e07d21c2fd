//! Video input and output for the tracker (paper §III works on a frame sequence): video files
//! through the ffmpeg command-line tool, YUV4MPEG2, image folders and raw frames read as one
//! iterator of [`Frame`]s ([`VideoReader`]), and MP4 written by [`VideoWriter`]. It drives the
//! ffmpeg CLI through a pipe rather than linking libav\* (`ffmpeg-next`): the whole install is
//! `apt-get install ffmpeg` plus `cargo install`, with no `libclang`/bindgen, no `-dev` packages and
//! no ABI coupling to one FFmpeg release, at the cost of one copy of each frame through a pipe
//! (`cargo bench -p track --bench video_decode` measures it).

mod ffmpeg;
mod frame;
mod images;
mod raw;
mod y4m;

use std::path::{Path, PathBuf};

use frame::FrameSource;

pub use crate::error::VideoError;
pub use ffmpeg::VideoWriter;
pub use frame::{Frame, OpenOptions, VideoInfo};
pub use raw::{RawFormat, RawSpec, RawSpecError};

/// An open video: an iterator of frames plus the stream's [`VideoInfo`].
///
/// Sources, all read as an iterator of [`Frame`]s (`index`, `time_s`, RGB8 image) with a [`VideoInfo`]:
/// - any file the **ffmpeg command-line tool** reads (mp4, avi, mov, mkv, mpg; H.264, HEVC, MPEG-1/2,
///   MJPEG, ...), decoded by a child `ffmpeg -f rawvideo -pix_fmt rgb24 -` whose stdout we read through a
///   pipe; `ffprobe` gives size, frame rate, the declared frame count and the packet timestamps;
/// - YUV4MPEG2 (`.y4m`) natively (8-bit 4:2:0, 4:2:2, 4:4:4 and mono), no ffmpeg needed;
/// - a folder of images (png, jpeg, ppm/pgm, bmp) in natural name order (`f2.png` before `f10.png`);
/// - raw frames on any reader, e.g. stdin (`WxH` rgb24 or gray) for live use.
///
/// The iterator yields `Err` at most once and then ends. A stream that breaks part way ends after its
/// last good frame; [`VideoReader::warnings`] then says which frame and why.
///
/// Bad input gives a clear [`VideoError`] (missing file, not a video, no frames, header dimensions above
/// [`OpenOptions::max_pixels`] — checked before any frame buffer is allocated — ffmpeg missing) or, for a
/// stream that breaks part way (truncated file, corrupt data), the frames up to the last good one followed
/// by a warning in [`VideoReader::warnings`] that names the frame. Child processes are always reaped: the
/// reader and writer kill and wait for them on drop, and `ffprobe` runs under a timeout.
pub struct VideoReader {
    info: VideoInfo,
    source: Box<dyn FrameSource>,
    warnings: Vec<String>,
    done: bool,
    name: PathBuf,
}

impl std::fmt::Debug for VideoReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoReader")
            .field("name", &self.name)
            .field("info", &self.info)
            .field("warnings", &self.warnings)
            .finish()
    }
}

impl VideoReader {
    /// Opens a video file, a `.y4m` file or a folder of images, with default options.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, VideoError> {
        Self::open_with(path, &OpenOptions::default())
    }

    /// Opens a video file (through ffmpeg), a Y4M file (natively) or a folder of images.
    pub fn open_with(path: impl AsRef<Path>, opts: &OpenOptions) -> Result<Self, VideoError> {
        let path = path.as_ref();
        let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => VideoError::NotFound { path: path.to_path_buf() },
            _ => VideoError::Io { path: path.to_path_buf(), source: e },
        })?;
        let (info, source): (VideoInfo, Box<dyn FrameSource>) = if meta.is_dir() {
            let (i, s) = images::ImageSequence::open(path, opts)?;
            (i, Box::new(s))
        } else if y4m::is_y4m(path) {
            let (i, s) = y4m::Y4mSource::open(path, opts)?;
            (i, Box::new(s))
        } else {
            let (i, s) = ffmpeg::FfmpegSource::open(path, opts)?;
            (i, Box::new(s))
        };
        Ok(VideoReader { info, source, warnings: Vec::new(), done: false, name: path.to_path_buf() })
    }

    fn with_source(info: VideoInfo, source: Box<dyn FrameSource>, name: &str) -> VideoReader {
        VideoReader { info, source, warnings: Vec::new(), done: false, name: PathBuf::from(name) }
    }

    /// Reads Y4M from any byte stream (e.g. a pipe from another program).
    pub fn from_y4m(
        reader: impl std::io::Read + Send + 'static,
        name: &str,
        opts: &OpenOptions,
    ) -> Result<Self, VideoError> {
        let (info, source) = y4m::Y4mSource::from_reader(Box::new(reader), name, None, opts)?;
        Ok(VideoReader::with_source(info, Box::new(source), name))
    }

    /// Reads headerless raw frames (`spec`: size and pixel format) from any byte stream, e.g. stdin.
    /// Frame times are `index / opts.fps`; the frame count is unknown.
    pub fn from_raw(
        reader: impl std::io::Read + Send + 'static,
        name: &str,
        spec: RawSpec,
        opts: &OpenOptions,
    ) -> Result<Self, VideoError> {
        let (info, source) = raw::RawSource::new(Box::new(reader), name, spec, opts)?;
        Ok(VideoReader::with_source(info, Box::new(source), name))
    }

    /// Raw frames from this process's stdin.
    pub fn stdin(spec: RawSpec, opts: &OpenOptions) -> Result<Self, VideoError> {
        Self::from_raw(std::io::stdin(), "<stdin>", spec, opts)
    }

    /// What the stream's header says.
    pub fn info(&self) -> &VideoInfo {
        &self.info
    }

    /// Warnings collected so far (e.g. "truncated: stopped after frame 41").
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

impl Iterator for VideoReader {
    type Item = Result<Frame, VideoError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.source.next_frame(&mut self.warnings) {
            Some(Ok(f)) => Some(Ok(f)),
            Some(Err(e)) => {
                self.done = true;
                Some(Err(e))
            }
            None => {
                self.done = true;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::frame::yuv_to_rgb;
    use super::*;

    #[test]
    fn size_limits() {
        let o = OpenOptions::default();
        let p = Path::new("x");
        assert!(o.check_size(p, 7680, 4320).is_ok());
        assert!(matches!(o.check_size(p, 20000, 20000), Err(VideoError::TooLarge { .. })));
        assert!(o.check_size(p, 0, 10).is_err());
        assert!(o.check_size(p, 100_000, 1).is_err());
    }

    #[test]
    fn yuv_grey_and_primaries() {
        assert_eq!(yuv_to_rgb(16, 128, 128, false), [0, 0, 0]);
        assert_eq!(yuv_to_rgb(235, 128, 128, false), [255, 255, 255]);
        assert_eq!(yuv_to_rgb(128, 128, 128, true), [128, 128, 128]);
        let red = yuv_to_rgb(81, 90, 240, false);
        assert!(red[0] > 250 && red[1] < 5 && red[2] < 5, "{red:?}");
    }
}
