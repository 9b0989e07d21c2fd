#!/usr/bin/env bash
# Install what a fresh Debian machine lacks for mpeg4face. Idempotent: installs only what is missing.
#   ffmpeg            video decoding/encoding through a pipe (track::video, animate output)
#   libdlib-data      dlib's trained 68-point ERT model, /usr/share/dlib/shape_predictor_68_face_landmarks.dat
#   libdlib-dev       dlib headers: the HOG face detector's trained filters are read from them
#   opencv-data       OpenCV Haar/LBP cascades (/usr/share/opencv4)
#   fonts-dejavu-core DejaVu fonts (plots embed their own copy; kept for overlays)
#   groff-base        groff, which the tests typeset the manual pages (`mpeg4face man`) with
# and, with npm, two validators the tests use: gltf-validator (GLB files) and ajv (track.schema.json).
set -euo pipefail
packages=(ffmpeg libdlib-data libdlib-dev opencv-data fonts-dejavu-core groff-base)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
command -v cargo >/dev/null || { echo "cargo not found: install Rust (rustup) first" >&2; exit 1; }
# The Khronos glTF validator (npm, pure JS) checks every GLB the tests write; optional outside CI.
root="$(cd "$(dirname "$0")/.." && pwd)"
if command -v npm >/dev/null && [ ! -d "$root/.tools/node/node_modules/gltf-validator" ]; then
  npm install --silent --no-audit --no-fund --prefix "$root/.tools/node" gltf-validator@2.0.0-dev.3.10 >/dev/null 2>&1 \
    || echo "note: npm could not install gltf-validator; glTF files will be checked structurally only"
fi
# Ajv (npm, pure JS) checks the track files the tests write against docs/track.schema.json; optional
# outside CI.
if command -v npm >/dev/null && [ ! -d "$root/.tools/node/node_modules/ajv" ]; then
  npm install --silent --no-audit --no-fund --prefix "$root/.tools/node" ajv@8.20.0 >/dev/null 2>&1 \
    || echo "note: npm could not install ajv; track files will not be checked against their schema"
fi
