//! The corpus folder format: `corpus.json` (a [`Manifest`]: format, what the corpus contains, one
//! entry per recording) beside each recording's files — `<name>.fap` (ground-truth FAPs, MPEG-4
//! text), `<name>.track.json` (the landmark track in `mpeg4face track`'s format), and Φ and Ψ as
//! CSV (`<name>.phi.csv`, `<name>.psi.csv`) for inspection. Every file is written atomically.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{paper_fap_numbers, CorpusSpec, Recording};
use crate::error::LearnError;
use crate::view::View;

/// The `format` field of `corpus.json`.
pub const MANIFEST_FORMAT: &str = "mpeg4face-learn-corpus-1";

/// One recording's files, as listed in `corpus.json` (names relative to the corpus folder).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// The recording's name.
    pub name: String,
    /// Who is filmed.
    pub subject: String,
    /// The camera it is seen through.
    pub view: View,
    /// The ground-truth FAP stream.
    pub fap: String,
    /// The landmark track.
    pub track: String,
    /// Φ as CSV.
    pub phi: String,
    /// Ψ as CSV.
    pub psi: String,
}

/// `corpus.json`: what a corpus folder holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`MANIFEST_FORMAT`].
    pub format: String,
    /// How the corpus was made.
    pub spec: CorpusSpec,
    /// The recordings, in order.
    pub recordings: Vec<ManifestEntry>,
}

impl Manifest {
    /// An empty manifest of `spec`.
    pub fn new(spec: CorpusSpec) -> Manifest {
        Manifest { format: MANIFEST_FORMAT.into(), spec, recordings: Vec::new() }
    }

    /// The manifest path of corpus folder `dir`.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join("corpus.json")
    }

    /// Read `corpus.json` of `dir`, checking its format.
    pub fn read(dir: &Path) -> Result<Manifest, LearnError> {
        let path = Manifest::path(dir);
        let bad = |reason: String| LearnError::Corpus { path: path.clone(), reason };
        let text = std::fs::read_to_string(&path).map_err(|e| bad(e.to_string()))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if m.format != MANIFEST_FORMAT {
            return Err(bad(format!("format {:?}, expected {MANIFEST_FORMAT:?}", m.format)));
        }
        Ok(m)
    }

    /// Write the manifest as `corpus.json` of `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), LearnError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| LearnError::Data(format!("serialising the corpus manifest: {e}")))?;
        fba::write_atomic(&Manifest::path(dir), text.as_bytes())?;
        Ok(())
    }
}

fn csv(m: &nalgebra::DMatrix<f64>, header: &[String]) -> String {
    let mut s = header.join(",");
    s.push('\n');
    for r in m.row_iter() {
        let row: Vec<String> = r.iter().map(|v| format!("{v:.6}")).collect();
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Write one recording's files (.fap, .track.json, Φ and Ψ as CSV) into `dir`; returns its entry
/// for the manifest.
pub fn write_recording(dir: &Path, r: &Recording) -> Result<ManifestEntry, LearnError> {
    let faps: Vec<String> = paper_fap_numbers().iter().map(|n| format!("fap{n}")).collect();
    let phi_head: Vec<String> = (0..crate::features::TRACK_PHI_LEN).map(|i| format!("phi{i}")).collect();
    let base = |ext: &str| format!("{}.{ext}", r.name);
    let e = ManifestEntry {
        name: r.name.clone(),
        subject: r.subject.clone(),
        view: r.view,
        fap: base("fap"),
        track: base("track.json"),
        phi: base("phi.csv"),
        psi: base("psi.csv"),
    };
    fba::fapfile::write(&dir.join(&e.fap), &r.faps, fba::Dialect::Mpeg4)?;
    fba::write_atomic(&dir.join(&e.track), r.to_track().to_json().as_bytes())?;
    let ts = r.training_sequence()?;
    fba::write_atomic(&dir.join(&e.phi), csv(&ts.phi, &phi_head).as_bytes())?;
    fba::write_atomic(&dir.join(&e.psi), csv(&ts.psi, &faps).as_bytes())?;
    Ok(e)
}

/// Read every recording of the corpus folder `dir`; `progress(done, total)` is called as
/// recordings are read. Errors name the file and, for tracks, the frame.
pub fn load_corpus(dir: &Path, progress: &mut dyn FnMut(usize, usize)) -> Result<Vec<Recording>, LearnError> {
    let m = Manifest::read(dir)?;
    let total = m.recordings.len();
    let mut out = Vec::new();
    for e in m.recordings {
        let fpath = dir.join(&e.fap);
        let (faps, _) = fba::fapfile::read(&fpath, Default::default())
            .map_err(|err| LearnError::Corpus { path: fpath.clone(), reason: err.to_string() })?;
        let tpath = dir.join(&e.track);
        let bad = |reason: String| LearnError::Corpus { path: tpath.clone(), reason };
        let ttext = std::fs::read_to_string(&tpath).map_err(|err| bad(err.to_string()))?;
        let track: track::tracker::Track =
            serde_json::from_str(&ttext).map_err(|err| bad(err.to_string()))?;
        let landmarks: Vec<Vec<track::Point2>> = track
            .frames
            .into_iter()
            .enumerate()
            .map(|(i, f)| f.landmarks.ok_or_else(|| bad(format!("frame {i} has no landmarks"))))
            .collect::<Result<_, _>>()?;
        if landmarks.len() != faps.frames.len() {
            return Err(bad(format!("{} frames but {} has {}", landmarks.len(), e.fap, faps.frames.len())));
        }
        out.push(Recording { name: e.name, subject: e.subject, view: e.view, faps, landmarks });
        progress(out.len(), total);
    }
    Ok(out)
}
