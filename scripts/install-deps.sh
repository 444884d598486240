#!/usr/bin/env bash
# Installs parvis' build, test and benchmark dependencies from Debian 12 packages.
# Idempotent: packages already present are skipped, so running it twice is cheap.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libhwy-dev            # Google Highway: SIMD with run-time dispatch
  libeigen3-dev         # small dense linear algebra (homography, regression)
  libpng-dev libjpeg-dev
  libcli11-dev          # CLI argument parsing (tools/ only)
  nlohmann-json3-dev    # JSON (meta.json, --json output)
  libyaml-cpp-dev libtinyxml2-dev  # calibration files: OpenCV FileStorage YAML/XML, ROS camera_info (io only)
  # The Python module (python/, docs/python.md), its tests and the examples' figure.
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
  libgtest-dev libgmock-dev
  libbenchmark-dev      # Google Benchmark (bench/ only)
  libopencv-dev libopencv-contrib-dev   # bench/ and test oracles only, never the library
  gnuplot-nox           # plots written by `parvis run --plot`
  graphviz              # dot: docs/architecture.svg (scripts/architecture-graph.sh)
  clang libfuzzer-14-dev  # the libFuzzer targets of fuzz/ (the `fuzz` preset, scripts/fuzz.sh)
  # GStreamer (parvis::video and the elements of gst/, docs/video.md, docs/gstreamer.md): the
  # libraries and headers, the decoders and muxers of plugins-base/-good, libav for FFV1 and
  # MPEG-4, gst-launch-1.0 for the README.
  libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-libav gstreamer1.0-tools
)

# Installed for this machine's architecture (or architecture-independent): with arm64 multiarch
# (scripts/test-aarch64.sh) a package's arm64 copy alone does not count.
native=$(dpkg --print-architecture)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status} ${Architecture}\n' "$p" 2>/dev/null |
       grep -qE "^install ok installed ($native|all)\$"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq || echo "install-deps: apt-get update failed; trying the cached package lists"
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
