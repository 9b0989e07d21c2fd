//! Dev probe: raw iris locations on a video's first frames, and their sensitivity to ±1 px landmark noise.
use track::iris::{locate_irises, IrisParams};
use track::iris::synthetic::Rng;
use track::tracker::{Tracker, TrackerConfig};
use track::video::VideoReader;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let mut cfg = TrackerConfig::default();
    cfg.irises = false;
    let mut t = Tracker::with_default_models(cfg).unwrap();
    let r = VideoReader::open(&args[1]).unwrap();
    let mut rng = Rng::new(1);
    for (i, f) in r.enumerate().take(n) {
        let f = f.unwrap();
        let out = t.process(&f.image, i, 0.0);
        let Some(lm) = out.landmarks else { println!("{i}: no face"); continue };
        let grey = track::ert::grey_like_dlib(&f.image);
        let p = IrisParams::default();
        let base = locate_irises(&grey, &lm, &p);
        let fmt = |x: &Option<track::iris::Iris>| x.map_or("None".to_string(), |x| format!("({:.1},{:.1} r{:.1})", x.centre[0], x.centre[1], x.radius));
        let mut spread = [0.0f32; 2];
        let mut none = [0; 2];
        for _ in 0..20 {
            let mut l2 = lm.clone();
            for q in l2.iter_mut().skip(36).take(12) {
                q[0] += rng.uniform(-1.0, 1.0);
                q[1] += rng.uniform(-1.0, 1.0);
            }
            let g = locate_irises(&grey, &l2, &p);
            for k in 0..2 {
                match (base[k], g[k]) {
                    (Some(a), Some(b)) => spread[k] = spread[k].max((a.centre[0] - b.centre[0]).hypot(a.centre[1] - b.centre[1])),
                    (None, None) => {}
                    _ => none[k] += 1,
                }
            }
        }
        println!("{i}: L {} R {} | eyeR {:?} {:?} | max move under ±1px: L {:.2} R {:.2} flips {:?}", fmt(&base[0]), fmt(&base[1]), lm[36], lm[39], spread[0], spread[1], none);
    }
}
