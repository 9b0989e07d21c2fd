#!/usr/bin/env python3
"""dlib's own 68-point predictor speed on the face the Rust bench uses (benches/ert.rs), for a side-by-side
figure: per-face process CPU time and wall time, best of 5 rounds of 1000 calls, one thread.

    bench/.venv/bin/python bench/dlib_landmark_speed.py ../shared/data/landmarks/lfpw-train

The image is decoded by Pillow here; decoding does not change the cost of a fit.
"""

import argparse
import os
import time

import dlib
import numpy as np
from PIL import Image


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("data_dir")
    ap.add_argument("--model", default="/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
    ap.add_argument("--calls", type=int, default=1000)
    args = ap.parse_args()
    t = time.perf_counter()
    sp = dlib.shape_predictor(args.model)
    load = time.perf_counter() - t
    rgb = np.asarray(Image.open(os.path.join(args.data_dir, "image_0001.jpg")).convert("RGB"))
    grey = (rgb.astype(np.uint32).sum(axis=2) // 3).astype(np.uint8)
    box = dlib.rectangle(97, 180, 283, 366)
    cpu, wall = [], []
    for _ in range(5):
        c, w = time.process_time(), time.perf_counter()
        for _ in range(args.calls):
            sp(grey, box)
        cpu.append((time.process_time() - c) / args.calls)
        wall.append((time.perf_counter() - w) / args.calls)
    print(f"dlib {dlib.__version__} shape_predictor: load {load * 1e3:.0f} ms; per face best cpu "
          f"{min(cpu) * 1e3:.3f} ms, median cpu {sorted(cpu)[2] * 1e3:.3f} ms, best wall {min(wall) * 1e3:.3f} ms")


if __name__ == "__main__":
    main()
