#!/usr/bin/env python3
"""The peer pipeline for `mpeg4face bench run`: dlib's usual video loop in Python — decode every frame
(ffmpeg through a pipe, as mpeg4face does), run dlib's HOG frontal face detector and its 68-point shape
predictor on the largest face — on one thread. Prints one JSON object with the stage times.

    OMP_NUM_THREADS=1 bench/.venv/bin/python bench/dlib_video_pipeline.py VIDEO [--limit N]

Detection runs on every frame (dlib's examples and most dlib-based tools do this; dlib has no tracker
for landmarks). The upsampling level is 0 unless --upsample is given (faces smaller than 80 px need 1).

`--landmarks OUT.json` also writes dlib's landmarks as a track in mpeg4face's track.json format (a
frame without a face has `landmarks: null`), so `mpeg4face track VIDEO --jitter-report --peer-track
OUT.json` puts dlib's own per-frame jitter beside ours on the same frames.
"""

import argparse
import json
import subprocess
import sys
import time

import dlib
import numpy as np


def probe(path):
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height",
         "-of", "csv=p=0", path],
        check=True, capture_output=True, text=True).stdout.strip().split(",")
    return int(out[0]), int(out[1])


def probe_fps(path):
    rate = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=avg_frame_rate",
         "-of", "csv=p=0", path],
        check=True, capture_output=True, text=True).stdout.strip()
    num, _, den = rate.partition("/")
    fps = float(num) / float(den or 1) if float(den or 1) else 0.0
    return fps if fps > 0 else 25.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("video")
    ap.add_argument("--model", default="/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--upsample", type=int, default=0)
    ap.add_argument("--landmarks", help="write dlib's landmarks as an mpeg4face track.json")
    args = ap.parse_args()
    track = []
    w, h = probe(args.video)
    detector = dlib.get_frontal_face_detector()
    predictor = dlib.shape_predictor(args.model)
    proc = subprocess.Popen(
        ["ffmpeg", "-v", "error", "-threads", "1", "-i", args.video, "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
        stdout=subprocess.PIPE)
    frame_bytes = w * h * 3
    decode = detect = landmarks = 0.0
    frames = faces = 0
    while True:
        t = time.perf_counter()
        buf = proc.stdout.read(frame_bytes)
        if len(buf) < frame_bytes:
            break
        rgb = np.frombuffer(buf, dtype=np.uint8).reshape(h, w, 3)
        decode += time.perf_counter() - t
        t = time.perf_counter()
        boxes = detector(rgb, args.upsample)
        detect += time.perf_counter() - t
        row = {"index": frames, "time": None, "landmarks": None, "irises": None, "box": None, "confidence": 0.0}
        if len(boxes):
            box = max(boxes, key=lambda r: r.area())
            t = time.perf_counter()
            shape = predictor(rgb, box)
            landmarks += time.perf_counter() - t
            faces += 1
            row["landmarks"] = [[float(p.x), float(p.y)] for p in shape.parts()]
            row["box"] = {"left": float(box.left()), "top": float(box.top()),
                          "width": float(box.width()), "height": float(box.height())}
            row["confidence"] = 1.0
        track.append(row)
        frames += 1
        if args.limit and frames >= args.limit:
            break
    proc.stdout.close()
    proc.kill()
    proc.wait()
    if args.landmarks:
        fps = probe_fps(args.video)
        for row in track:
            row["time"] = row["index"] / fps
        with open(args.landmarks, "w") as f:
            json.dump({"fps": fps, "width": w, "height": h, "method": "dlib-per-frame",
                       "model": f"dlib {dlib.__version__} HOG frontal (upsample {args.upsample}) + "
                                "shape_predictor_68_face_landmarks", "frames": track}, f)
    total = decode + detect + landmarks
    json.dump({
        "peer": f"dlib {dlib.__version__} (Python): ffmpeg decode, HOG detector every frame, 68-point shape predictor",
        "width": w, "height": h, "frames": frames, "faces": faces,
        "decode_s": decode, "detect_s": detect, "landmarks_s": landmarks,
        "fps": frames / total if total > 0 else 0.0,
    }, sys.stdout)
    print()


if __name__ == "__main__":
    main()
