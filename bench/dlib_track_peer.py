#!/usr/bin/env python3
"""dlib's tracking speed on a video, the peer `mpeg4face bench track` compares with in the same run.

    bench/.venv/bin/python bench/dlib_track_peer.py VIDEO [--frames N] [--every 10]

Frames are decoded by the ffmpeg CLI through a pipe (rgb24), as mpeg4face does, and held in memory; then,
pinned to one core, dlib runs:
  - `detect_ms`: its HOG frontal detector (upsample 0) per frame;
  - `landmark_ms`: its 68-point shape predictor per face;
  - `redetect_fps`: re-detection every `--every` frames, landmarks every frame in the last detected box
    (the usual way to track with dlib), frames per second end to end, and how many frames had a face;
  - `detect_every_frame_fps`: detection + landmarks on every frame.
Prints one JSON object. Times are wall-clock on one pinned core (process CPU time alongside).
"""

import argparse
import json
import os
import subprocess
import time

import dlib
import numpy as np


def probe(video):
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height",
         "-of", "csv=p=0", video], capture_output=True, text=True, check=True).stdout.strip()
    w, h = out.split("\n")[0].split(",")[:2]
    return int(w), int(h)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("video")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--model", default="/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    w, h = probe(args.video)
    t = time.perf_counter()
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", args.video, "-frames:v", str(args.frames), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    decode_s = time.perf_counter() - t
    n = len(raw) // (w * h * 3)
    frames = [np.frombuffer(raw, np.uint8, w * h * 3, i * w * h * 3).reshape(h, w, 3) for i in range(n)]
    det = dlib.get_frontal_face_detector()
    sp = dlib.shape_predictor(args.model)

    def largest(rects):
        return max(rects, key=lambda r: r.area()) if len(rects) else None

    # Detection per frame (first 20 frames) and landmarks per face.
    k = min(n, 20)
    t, c = time.perf_counter(), time.process_time()
    boxes = [largest(det(f, 0)) for f in frames[:k]]
    detect_ms = (time.perf_counter() - t) * 1e3 / max(k, 1)
    detect_cpu_ms = (time.process_time() - c) * 1e3 / max(k, 1)
    box = next((b for b in boxes if b is not None), None)
    landmark_ms = None
    if box is not None:
        reps = 200
        t = time.perf_counter()
        for i in range(reps):
            sp(frames[i % k], box)
        landmark_ms = (time.perf_counter() - t) * 1e3 / reps

    def run(every):
        t = time.perf_counter()
        last, found = None, 0
        for i, f in enumerate(frames):
            if i % every == 0 or last is None:
                b = largest(det(f, 0))
                last = b if b is not None else last
            if last is not None:
                sp(f, last)
                found += 1
        return n / (time.perf_counter() - t), found

    redetect_fps, redetect_found = run(args.every)
    every_fps, every_found = run(1)
    print(json.dumps({
        "peer": f"dlib {dlib.__version__} (Python wheel)",
        "video": args.video, "width": w, "height": h, "frames": n,
        "decode_fps": n / decode_s if decode_s > 0 else None,
        "detect_ms": detect_ms, "detect_cpu_ms": detect_cpu_ms, "landmark_ms": landmark_ms,
        "redetect_every": args.every, "redetect_fps": redetect_fps, "redetect_frames_with_face": redetect_found,
        "detect_every_frame_fps": every_fps, "detect_every_frame_frames_with_face": every_found,
    }))


if __name__ == "__main__":
    main()
