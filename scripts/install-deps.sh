#!/usr/bin/env bash
# Install what a fresh Debian machine lacks for mpeg4face. Idempotent: installs only what is missing.
#   ffmpeg            video decoding/encoding through a pipe (track::video, animate output)
#   libdlib-data      dlib's trained 68-point ERT model, /usr/share/dlib/shape_predictor_68_face_landmarks.dat
#   libdlib-dev       dlib headers: the HOG face detector's trained filters are read from them
#   opencv-data       OpenCV Haar/LBP cascades (/usr/share/opencv4)
#   fonts-dejavu-core DejaVu fonts (plots embed their own copy; kept for overlays)
set -euo pipefail
packages=(ffmpeg libdlib-data libdlib-dev opencv-data fonts-dejavu-core)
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
