#!/usr/bin/env python3
"""Reference landmarks from dlib itself, for the Rust ERT evaluator's conformance test.

For the first N images (sorted by name) of an image folder (LFPW train in practice) on which dlib's HOG
frontal face detector finds a face, run dlib's 68-point shape predictor on the largest detected box and
write image name, box and the 68 points to a small JSON fixture. The images themselves are NOT copied
(they are licence-restricted); the fixture stores a hash of the decoded grey image instead.

Decoding: Pillow (libjpeg-turbo) and the Rust `image` crate (zune-jpeg) disagree by up to +-2 levels on
~8% of the pixels of these JPEGs, and that alone moves dlib's landmarks by whole pixels. So that dlib
and the Rust evaluator see identical pixels, this script has the Rust side decode: it runs the ignored
test `write_decoded_images` in crates/track/tests/ert_dlib.rs (cargo must be on PATH), which writes each
image as an RGB PPM into a temp dir, and feeds those pixels to dlib. `--decoder pillow` decodes with
Pillow instead (for measuring how much the decoder matters; the Rust test will then report a hash
mismatch).

Unrounded reference: dlib's API rounds landmark positions to integer pixels. With `--cpp` (default when
g++ and Debian's libdlib-dev are present) the script also compiles bench/dlib_unrounded.cpp, which runs
dlib's own shape-predictor code from the Debian headers on the same pixels and boxes but prints the
positions before rounding, and records them as `points_unrounded` (checking that they round to the
wheel's points).

Grey conversion: the image is passed to dlib as RGB (what `dlib.load_rgb_image` / most user code does).
dlib's shape predictor samples `get_pixel_intensity(rgb_pixel)`, which is `(r + g + b) / 3` in unsigned
integer arithmetic (dlib/pixel.h, grey <- rgb `assign`). The script checks that claim on every image by
also running the predictor on the grey image computed that way with numpy and asserting identical output.

Usage (from the repo root):
    python3 -m venv bench/.venv && bench/.venv/bin/pip install -r bench/requirements.txt
    bench/.venv/bin/python bench/dlib_reference.py ../shared/data/landmarks/lfpw-train \
        --model /usr/share/dlib/shape_predictor_68_face_landmarks.dat \
        --out crates/track/tests/fixtures/ert_dlib_reference.json --count 20
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

import dlib
import numpy as np
import PIL
from PIL import Image


def fnv1a64(data: bytes) -> int:
    """64-bit FNV-1a, so the Rust test can hash its decoded pixels the same way without a crate."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def fnv1a64_np(arr: np.ndarray) -> int:
    # Pure-python FNV over a few hundred kB is fine (a second or so per image).
    return fnv1a64(arr.tobytes())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data_dir", help="folder of images (e.g. ../shared/data/landmarks/lfpw-train)")
    ap.add_argument("--model", default="/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
    ap.add_argument("--out", default="crates/track/tests/fixtures/ert_dlib_reference.json")
    ap.add_argument("--count", type=int, default=20, help="number of images with a detected face")
    ap.add_argument("--upsample", type=int, default=1, help="HOG detector upsampling (dlib examples use 1)")
    ap.add_argument("--decoder", choices=["rust", "pillow"], default="rust")
    ap.add_argument("--cpp", choices=["auto", "yes", "no"], default="auto",
                    help="unrounded positions from dlib's C++ headers via bench/dlib_unrounded.cpp")
    args = ap.parse_args()
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

    exts = (".jpg", ".jpeg", ".png")
    names = sorted(n for n in os.listdir(args.data_dir) if n.lower().endswith(exts))
    if not names:
        print(f"no images in {args.data_dir}", file=sys.stderr)
        return 1

    detector = dlib.get_frontal_face_detector()
    predictor = dlib.shape_predictor(args.model)

    decoded = tempfile.TemporaryDirectory(prefix="ert-decoded-")
    if args.decoder == "rust":
        env = dict(os.environ, ERT_DECODE_SRC=os.path.abspath(args.data_dir), ERT_DECODE_OUT=decoded.name,
                   ERT_DECODE_COUNT=str(2 * args.count + 10))
        cmd = ["cargo", "test", "-p", "track", "--release", "--test", "ert_dlib", "--",
               "--ignored", "--exact", "write_decoded_images"]
        print("decoding with the Rust image crate:", " ".join(cmd), file=sys.stderr)
        subprocess.run(cmd, cwd=repo, env=env, check=True, stdout=sys.stderr)
        with open(os.path.join(repo, "Cargo.lock")) as f:
            m = re.search(r'name = "zune-jpeg"\nversion = "([^"]+)"', f.read())
        decode_desc = (f"Rust image crate (zune-jpeg {m.group(1) if m else '?'}) via the ignored test "
                       "write_decoded_images, RGB PPM read by Pillow")
    else:
        decode_desc = f"PIL.Image.open(path).convert('RGB') (Pillow {PIL.__version__})"

    def load_rgb(name):
        if args.decoder == "rust":
            path = os.path.join(decoded.name, name + ".ppm")
            if not os.path.exists(path):
                return None
            return np.asarray(Image.open(path).convert("RGB"))
        return np.asarray(Image.open(os.path.join(args.data_dir, name)).convert("RGB"))

    faces = []
    for name in names:
        if len(faces) >= args.count:
            break
        rgb = load_rgb(name)
        if rgb is None:
            print(f"{name}: not decoded (raise ERT_DECODE_COUNT)", file=sys.stderr)
            continue
        rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
        dets = detector(rgb, args.upsample)
        if len(dets) == 0:
            print(f"{name}: no face detected, skipped", file=sys.stderr)
            continue
        box = max(dets, key=lambda r: r.area())
        shape = predictor(rgb, box)
        points = [[shape.part(i).x, shape.part(i).y] for i in range(shape.num_parts)]

        # Check the grey-conversion claim: the predictor on (r+g+b)//3 must give identical points.
        grey = (rgb.astype(np.uint32).sum(axis=2) // 3).astype(np.uint8)
        shape_g = predictor(grey, box)
        points_g = [[shape_g.part(i).x, shape_g.part(i).y] for i in range(shape_g.num_parts)]
        if points_g != points:
            print(f"{name}: predictor on (r+g+b)//3 grey differs from RGB input", file=sys.stderr)
            return 1

        used = os.path.join(decoded.name, "used-" + name + ".ppm")
        with open(used, "wb") as f:
            f.write(b"P6\n%d %d\n255\n" % (rgb.shape[1], rgb.shape[0]))
            f.write(np.ascontiguousarray(rgb, dtype=np.uint8).tobytes())
        faces.append(
            {
                "_ppm": used,
                "image": name,
                "width": int(rgb.shape[1]),
                "height": int(rgb.shape[0]),
                "grey_fnv1a64": f"{fnv1a64_np(grey):016x}",
                "faces_detected": len(dets),
                "box_ltrb": [box.left(), box.top(), box.right(), box.bottom()],
                "points": points,
            }
        )
        print(f"{name}: {len(dets)} face(s), box {faces[-1]['box_ltrb']}", file=sys.stderr)

    cpp_desc = None
    want_cpp = args.cpp == "yes" or (args.cpp == "auto" and os.path.isdir("/usr/include/dlib")
                                     and subprocess.run(["which", "g++"], capture_output=True).returncode == 0)
    if want_cpp:
        exe = os.path.join(decoded.name, "dlib_unrounded")
        src = os.path.join(repo, "bench", "dlib_unrounded.cpp")
        cmd = ["g++", "-O2", "-std=c++14", src, "-o", exe, "-ldlib", "-l:libblas.so.3", "-l:liblapack.so.3"]
        print("building", " ".join(cmd), file=sys.stderr)
        subprocess.run(cmd, check=True)
        lines = "".join(f"{f['_ppm']} {' '.join(map(str, f['box_ltrb']))}\n" for f in faces)
        out = subprocess.run([exe, args.model], input=lines, capture_output=True, text=True, check=True).stdout
        for f, line in zip(faces, out.splitlines()):
            parts = line.split()
            if parts[0] != f["_ppm"] or int(parts[1]) != 0:
                print(f"{f['image']}: C++ output does not round to dlib's parts: {parts[:2]}", file=sys.stderr)
                return 1
            xy = [float(v) for v in parts[2:]]
            f["points_unrounded"] = [[xy[2 * i], xy[2 * i + 1]] for i in range(len(xy) // 2)]
            if [[int(np.floor(x + 0.5)), int(np.floor(y + 0.5))] for x, y in f["points_unrounded"]] != f["points"]:
                print(f"{f['image']}: C++ unrounded points do not round to the wheel's points", file=sys.stderr)
                return 1
        rev = "/usr/include/dlib/revision.h"
        dlib_h = open(rev).read() if os.path.exists(rev) else ""
        ver = ".".join(re.findall(r"DLIB_(?:MAJOR|MINOR|PATCH)_VERSION\s+(\d+)", dlib_h)) or "?"
        cpp_desc = (f"points_unrounded: bench/dlib_unrounded.cpp built with g++ against Debian dlib {ver} headers "
                    "(dlib's shape_predictor loop, positions before rounding); they round to `points`")
    for f in faces:
        del f["_ppm"]

    fixture = {
        "what": "dlib reference landmarks for track::ert conformance (made by bench/dlib_reference.py)",
        "dlib_version": dlib.__version__,
        "pillow_version": PIL.__version__,
        "numpy_version": np.__version__,
        "model": os.path.basename(args.model),
        "detector": f"dlib.get_frontal_face_detector(), upsample {args.upsample}, largest box",
        "image_decode": decode_desc,
        "grey_conversion": "predictor called on the RGB image; dlib samples (r+g+b)/3 (unsigned integer "
        "division, dlib/pixel.h); verified identical to calling it on that grey image",
        "grey_hash": "64-bit FNV-1a over the row-major (r+g+b)//3 grey bytes, hex",
        "box_convention": "dlib rectangle, inclusive: right = left + width - 1, bottom = top + height - 1",
        "points_convention": "dlib full_object_detection parts: 0-based pixel coordinates rounded to "
        "integers by dlib (floor(x + 0.5))",
        "unrounded": cpp_desc,
        "faces": faces,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.out)), suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        text = json.dumps(fixture, indent=1)
        # One line per point pair keeps the fixture small and readable.
        text = re.sub(r"\[\n\s+(-?[\d.e+-]+),\n\s+(-?[\d.e+-]+)\n\s+\]", r"[\1, \2]", text)
        f.write(text + "\n")
    os.replace(tmp, args.out)
    print(f"wrote {len(faces)} faces to {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
