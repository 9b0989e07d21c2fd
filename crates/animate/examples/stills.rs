//! Render stills: every model neutral, and the peak frame of each Xface .fap file on a model.
//! `cargo run -p animate --release --example stills -- OUT_DIR [model]`
use animate::{Camera, FaceModel, FapEngine, ModelChoice, RenderOptions, Renderer};
use std::path::{Path, PathBuf};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = PathBuf::from(args.get(1).map(String::as_str).unwrap_or("/tmp/stills"));
    let models: Vec<String> = if args.len() > 2 { args[2..].to_vec() } else { vec!["canonical".into()] };
    std::fs::create_dir_all(&out)?;
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    for name in &models {
        let choice: ModelChoice = name.parse()?;
        let t = std::time::Instant::now();
        let model = FaceModel::load(&choice, data)?;
        let t_load = t.elapsed();
        let t = std::time::Instant::now();
        let engine = FapEngine::new(&model);
        eprintln!("{name}: load {:?}, basis {:?}, fapu {:?}", t_load, t.elapsed(), model.fapu);
        let (lo, hi) = model.face_bounds();
        let cam = Camera::frontal(lo, hi, 1.0);
        let mut r = Renderer::new(RenderOptions::default());
        let f = r.render(&model.mesh, &model.mesh.positions, &cam);
        f.save_png(&out.join(format!("{name}-neutral.png")))?;
        let mut pos = vec![];
        for e in 1..=6u8 {
            engine.deform(&animate::highlevel::expression_frame(e, 1.0), &mut pos);
            let f = r.render(&model.mesh, &pos, &cam);
            f.save_png(&out.join(format!("{name}-expr{e}.png")))?;
        }
        let mut dir: Vec<_> = std::fs::read_dir(data.join("fap/xface"))?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "fap"))
            .collect();
        dir.sort();
        for p in dir {
            let (seq, _) = fba::fapfile::read(&p, fba::ReadOptions { lenient: true })?;
            // the still frame of scripts/stills.sh: the expression at its height, the mouth as
            // closed as the speech allows, the eyes open
            let k = animate::player::expression_peak(&seq).ok_or("empty")?;
            let fr = &animate::player::held_frames(&seq)[k];
            let mut fr = fr.clone();
            for n in [48u8, 49, 50] {
                fr.set(n, 0.0);
            }
            let w = engine.deform(&fr, &mut pos);
            let f = r.render(&model.mesh, &pos, &cam);
            let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
            f.save_png(&out.join(format!("{name}-{stem}.png")))?;
            eprintln!("  {stem}: peak frame {k}, {} warnings", w.len());
        }
        let t = std::time::Instant::now();
        let n = 20;
        for _ in 0..n {
            std::hint::black_box(r.render(&model.mesh, &pos, &cam));
        }
        eprintln!("  render 512x512 ss2: {:.2} ms/frame", t.elapsed().as_secs_f64() * 1e3 / n as f64);
    }
    Ok(())
}
