"""Reference boxes from dlib's HOG frontal face detector for the pure-Rust evaluator
(crates/track/src/detect/hog.rs); writes crates/track/tests/fixtures/hog_dlib_reference.json.

dlib gets exactly the grey image the Rust detector gets: the `image` crate's JPEG decode and
`track::detect::to_grey`, exported as PGM by the ignored test `export_grey_for_reference` (Pillow's
JPEG decoder differs by a grey level here and there). A checksum of the grey pixels in the fixture
lets the Rust test prove it is looking at the same pixels. dlib runs on the 2-D
grey array with no upsampling: `run(grey, 0, -1)` gives every detection with its score and filter
index (the threshold -1 also exercises near-threshold candidates), and `detector(grey, 0)` the
boxes dlib reports by default.

Usage (first N LFPW train images, default 12):
  HOG_GREY_DIR=/tmp/hog_grey HOG_GREY_COUNT=N cargo test -p track --release --test hog_dlib \
      -- --ignored export_grey_for_reference
  bench/.venv/bin/python bench/dlib_hog_reference.py /tmp/hog_grey
"""

import json
import os
import sys

import dlib
import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "crates", "track", "tests", "fixtures", "hog_dlib_reference.json")


def grey(path):
    img = Image.open(path)
    assert img.mode == "L", path
    return np.ascontiguousarray(np.asarray(img, dtype=np.uint8))


def checksum(g):
    flat = g.astype(np.uint64).ravel()
    return int(flat.sum()), int((flat * (np.arange(flat.size, dtype=np.uint64) % 65521)).sum())


def main():
    grey_dir = sys.argv[1]
    names = sorted(f[:-4] for f in os.listdir(grey_dir) if f.endswith(".pgm"))
    det = dlib.get_frontal_face_detector()
    images = []
    for name in names:
        g = grey(os.path.join(grey_dir, name + ".pgm"))
        rects, scores, idx = det.run(g, 0, -1.0)
        default = det(g, 0)
        s, w = checksum(g)
        images.append({
            "file": name,
            "width": int(g.shape[1]),
            "height": int(g.shape[0]),
            "grey_sum": s,
            "grey_weighted_sum": w,
            "detections": [
                {"left": r.left(), "top": r.top(), "right": r.right(), "bottom": r.bottom(),
                 "score": float(sc), "filter": int(i)}
                for r, sc, i in zip(rects, scores, idx)
            ],
            "default": [
                {"left": r.left(), "top": r.top(), "right": r.right(), "bottom": r.bottom()}
                for r in default
            ],
        })
    doc = {
        "source": "dlib %s get_frontal_face_detector(), upsample 0; run(img, 0, -1.0) in 'detections', "
                  "detector(img, 0) in 'default'" % dlib.__version__,
        "images": images,
    }
    tmp = OUT + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    os.replace(tmp, OUT)
    print("wrote %s (%d images)" % (OUT, len(images)))


if __name__ == "__main__":
    main()
