//! What `run` shows where nothing was measured, in every output: a frame without a face and an eye
//! whose gaze the gate removed are neutral (each FAP 0, the eyes centred) in `anim.fap` (sent
//! explicitly), its JSON and CSV forms, `anim.glb`, `arkit.csv` and the avatar half of
//! `side_by_side.mp4`; the track keeps such a frame's place without landmarks.

use std::path::Path;
use std::process::Command;

mod common;
use common::{arkit_rows, data, mpeg4face, no_temp_files, read_glb_animation, stderr};

fn read_fap(p: &Path) -> fba::FapSequence {
    fba::fapfile::read(p, fba::ReadOptions { lenient: false }).unwrap().0
}

/// `fap convert anim.fap` to `name` in `dir`, read back.
fn converted(fap: &Path, dir: &Path, name: &str) -> String {
    let out = dir.join(name);
    let o = mpeg4face(&["fap", "convert", fap.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read_to_string(out).unwrap()
}

/// A frame's values as `fap convert` writes them: (FAP number, value) from the JSON, (column,
/// cell) from the CSV.
type ConvertedFrame = (Vec<(u8, f64)>, Vec<(String, String)>);

/// The values of frame `k` in `fap convert`'s JSON and CSV forms.
fn json_and_csv_values(json: &str, csv: &str, k: usize) -> ConvertedFrame {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    let frame = &v["frames"][k];
    let map = frame["values"].as_object().unwrap_or_else(|| panic!("FAP JSON frame {k}: {frame}"));
    let j = map.iter().map(|(n, x)| (n.parse().unwrap(), x.as_f64().unwrap())).collect();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(|s| s.to_string()).collect();
    let row: Vec<String> = lines.nth(k).unwrap().split(',').map(|s| s.to_string()).collect();
    let c = header.into_iter().zip(row).skip(2).collect();
    (j, c)
}

#[test]
fn a_face_that_leaves_is_neutral_in_every_output() {
    if !common::have_dlib_model() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let clip = data().join("video/py-feat/face_noface.mov");
    let o = mpeg4face(&["run", clip.to_str().unwrap(), "-o", out.to_str().unwrap(), "--no-video"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let untracked = s["untracked"].as_array().unwrap();
    assert!(!untracked.is_empty(), "{s}");
    let tracked = s["tracked_frames"].as_u64().unwrap();
    assert!(tracked > 20 && tracked < s["frames"].as_u64().unwrap(), "{s}");
    let [a, b] = [untracked[0][0].as_u64().unwrap() as usize, untracked[0][1].as_u64().unwrap() as usize];
    let gap = a..=b;

    // the track: the frame keeps its place without landmarks; the CSV leaves its cells empty
    let track = track::io::read_track(&out.join("track.json")).unwrap();
    let text = std::fs::read_to_string(out.join("track.json")).unwrap();
    let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
    let csv = track::io::format_sequence_csv(&track.csv_rows(), 68);
    let csv_rows: Vec<&str> = csv.lines().skip(1).collect();
    for k in gap.clone() {
        let f = &raw["frames"][k];
        assert!(f.is_object() && f["landmarks"].is_null() && f["index"] == k, "track.json frame {k}: {f}");
        let cells: Vec<&str> = csv_rows[k].split(',').collect();
        assert!(cells[2..].iter().all(|c| c.is_empty()), "track CSV row {k}: {}", csv_rows[k]);
    }

    // anim.fap sends every FAP of the stream in the gap, each 0
    let fap = out.join("anim.fap");
    let seq = read_fap(&fap);
    let sent = seq.sent();
    assert!(sent.len() > 10, "{sent:?}");
    for k in gap.clone() {
        let f = &seq.frames[k];
        for &n in &sent {
            assert_eq!(f.get(n), Some(0.0), "anim.fap frame {k} FAP {n}");
        }
    }
    // its JSON and CSV forms
    let json = converted(&fap, dir.path(), "faps.json");
    let fcsv = converted(&fap, dir.path(), "faps.csv");
    for k in [a, b] {
        let (j, c) = json_and_csv_values(&json, &fcsv, k);
        assert_eq!(j.len(), sent.len(), "faps.json frame {k}");
        assert!(j.iter().all(|(_, x)| *x == 0.0), "faps.json frame {k}: {j:?}");
        let filled: Vec<_> = c.iter().filter(|(_, x)| !x.is_empty()).collect();
        assert_eq!(filled.len(), sent.len(), "faps.csv frame {k}: {c:?}");
        assert!(filled.iter().all(|(_, x)| x.parse::<f64>().unwrap() == 0.0), "faps.csv frame {k}: {c:?}");
    }

    // arkit.csv: every blendshape and angle 0
    let (header, rows) = arkit_rows(&out.join("arkit.csv"));
    assert_eq!(header.len(), 61);
    assert_eq!(rows.len(), seq.frames.len());
    for k in gap.clone() {
        assert!(rows[k].iter().all(|x| *x == 0.0), "arkit.csv frame {k}: {:?}", rows[k]);
    }
    // before the gap the face moved (the check above can fail)
    assert!(rows[..a].iter().any(|r| r.iter().any(|x| *x != 0.0)));

    // anim.glb: every morph weight 0, the head straight
    let glb = read_glb_animation(&out.join("anim.glb"));
    assert_eq!(glb.weights.len(), seq.frames.len());
    for k in gap.clone() {
        assert!(glb.weights[k].iter().all(|w| *w == 0.0), "anim.glb frame {k}: {:?}", glb.weights[k]);
        if let Some(q) = glb.head.get(k) {
            assert!((q[3] - 1.0).abs() < 1e-6, "anim.glb frame {k}: head {q:?}");
        }
    }
    assert!(glb.weights[..a].iter().any(|w| w.iter().any(|x| *x != 0.0)));
    no_temp_files(&out);
}

/// Frame `k` of the MP4 at `path`, RGB.
fn video_frame(path: &Path, k: usize) -> image::RgbImage {
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height"])
        .args(["-of", "csv=p=0"])
        .arg(path)
        .output()
        .unwrap();
    let dims: Vec<u32> =
        String::from_utf8_lossy(&probe.stdout).trim().split(',').map(|x| x.parse().unwrap()).collect();
    let o = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(path)
        .args(["-vf", &format!("select=eq(n\\,{k})"), "-vframes", "1", "-f", "rawvideo"])
        .args(["-pix_fmt", "rgb24", "-"])
        .output()
        .unwrap();
    image::RgbImage::from_raw(dims[0], dims[1], o.stdout).expect("one decoded frame")
}

#[test]
fn gated_eyes_are_centred_in_every_output() {
    if !common::have_dlib_model() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let clip = data().join("video/carphone.mp4");
    let size = 256u32;
    let o = mpeg4face(&["run", clip.to_str().unwrap(), "-o", out.to_str().unwrap(), "--size", "256"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let neutral = s["neutral_frame"].as_u64().unwrap() as usize;
    // the FAPs as the learned mapper and the gaze gate give them, before anything is filled in
    let track = pipeline::read_track(&out.join("track.json")).unwrap();
    let path = pipeline::FapPath::load(&pipeline::FapSource::Mapper(None)).unwrap();
    let raw = path.faps(&track, Some(neutral)).unwrap().faps;
    let seq = read_fap(&out.join("anim.fap"));
    assert_eq!(raw.frames.len(), seq.frames.len());
    // (frame, eyeball FAP) the gate removed on a frame with a face
    let gated: Vec<(usize, u8)> = (0..raw.frames.len())
        .filter(|&k| track.frames[k].landmarks.is_some())
        .flat_map(|k| (23..=26u8).map(move |n| (k, n)))
        .filter(|&(k, n)| raw.frames[k].get(n).is_none() && raw.frames.iter().any(|f| f.get(n).is_some()))
        .collect();
    assert!(!gated.is_empty(), "the demo clip has gated-out gaze");
    let stale = animate::player::held_frames(&raw);
    let worst = *gated
        .iter()
        .max_by(|a, b| {
            stale[a.0].get(a.1).unwrap_or(0.0).abs().total_cmp(&stale[b.0].get(b.1).unwrap_or(0.0).abs())
        })
        .unwrap();
    eprintln!(
        "{} gated (frame, FAP) pairs; largest stale value {:?} at {worst:?}",
        gated.len(),
        stale[worst.0].get(worst.1)
    );

    // anim.fap: centred, and sent
    for &(k, n) in &gated {
        assert_eq!(seq.frames[k].get(n), Some(0.0), "anim.fap frame {k} FAP {n}");
    }
    // arkit.csv: the eye angle columns 0
    let (header, rows) = arkit_rows(&out.join("arkit.csv"));
    let column = |n: u8| {
        let name = match n {
            23 => "LeftEyeYaw",
            24 => "RightEyeYaw",
            25 => "LeftEyePitch",
            _ => "RightEyePitch",
        };
        header.iter().position(|h| h == name).unwrap()
    };
    for &(k, n) in &gated {
        assert_eq!(rows[k][column(n)], 0.0, "arkit.csv frame {k} FAP {n}");
    }
    // anim.glb: the eyeball targets of that FAP weigh 0
    let glb = read_glb_animation(&out.join("anim.glb"));
    let fap_numbers: Vec<u8> =
        serde_json::from_value(glb.doc["meshes"][0]["extras"]["fap_numbers"].clone()).unwrap();
    for &(k, n) in &gated {
        for (t, _) in fap_numbers.iter().enumerate().filter(|(_, m)| **m == n) {
            assert_eq!(glb.weights[k][t], 0.0, "anim.glb frame {k} target {}", glb.names[t]);
        }
    }
    // side_by_side.mp4: the avatar half shows the centred eyes, not the last sent gaze
    let model = animate::FaceModel::canonical(&data()).unwrap();
    let engine = animate::FapEngine::new(&model);
    let options = animate::RenderOptions { width: size, height: size, ..Default::default() };
    let camera = animate::player::face_camera(&model, 1.0);
    let mut renderer = animate::Renderer::new(options);
    let render = |renderer: &mut animate::Renderer, f: &fba::FapFrame| {
        let mut pos = vec![];
        engine.deform(f, &mut pos);
        renderer.render(&model.mesh, &pos, &camera)
    };
    let k = worst.0;
    let shown = animate::player::held_frames(&seq);
    let centred = render(&mut renderer, &shown[k]);
    let held = render(&mut renderer, &stale[k]);
    let video = video_frame(&out.join("side_by_side.mp4"), k);
    let x0 = video.width() - size;
    let (mut to_centred, mut to_held, mut n) = (0.0f64, 0.0f64, 0usize);
    for y in 0..size {
        for x in 0..size {
            let i = ((y * size + x) * 3) as usize;
            let (c, h) = (&centred.rgb[i..i + 3], &held.rgb[i..i + 3]);
            if c.iter().zip(h).map(|(a, b)| (*a as i32 - *b as i32).abs()).max().unwrap() < 24 {
                continue;
            }
            let v = video.get_pixel(x0 + x, y).0;
            for ch in 0..3 {
                to_centred += (v[ch] as f64 - c[ch] as f64).abs();
                to_held += (v[ch] as f64 - h[ch] as f64).abs();
            }
            n += 1;
        }
    }
    assert!(n > 20, "the stale gaze shows in {n} pixels only");
    let (to_centred, to_held) = (to_centred / (3 * n) as f64, to_held / (3 * n) as f64);
    eprintln!("frame {k}: {n} pixels differ; the video is {to_centred:.1} from centred eyes, {to_held:.1} from the held gaze");
    assert!(to_centred < to_held, "side_by_side.mp4 frame {k} shows the held gaze");
    no_temp_files(&out);
}
