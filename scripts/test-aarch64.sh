#!/usr/bin/env bash
# Cross-builds parvis for 64-bit ARM Linux on a Debian 12 x86-64 machine and runs every test
# executable under qemu-aarch64 (user mode), once per emulated CPU. See docs/arm.md.
#
#   scripts/test-aarch64.sh                      # neon sve2-128 sve-256 sve2-512
#   scripts/test-aarch64.sh neon sve2-512        # what .ci/run runs
#   scripts/test-aarch64.sh sve2-2048            # the widest SVE vectors (not in the default set)
#
# Settings (QEMU_CPU, and the Highway target every kernel must dispatch to there):
#   neon       cortex-a53: NEON + AES, no SVE                          -> NEON
#   sve2-128   max, 128-bit vectors                                     -> SVE2_128
#   sve-256    max, 256-bit vectors                                     -> SVE_256
#   sve2-512   max, 512-bit vectors                                     -> SVE2
#   sve2-2048  max, 2048-bit vectors (SVE's architectural maximum)      -> SVE2
#
# Installs what it needs from Debian (arm64 multiarch, the cross compiler, qemu-user, the arm64
# -dev packages), configures the `aarch64` preset (cmake/toolchains/aarch64-linux-gnu.cmake) and
# builds it, then for each setting: `parvis info` must name the expected target for every kernel,
# and every test executable runs (two at a time, the longest first) with its gtest summary kept
# in build/aarch64/test-logs/SETTING/. Exits non-zero if anything fails or skips (see
# AARCH64_ALLOW_SHARED_DATA_SKIPS below); prints the build time and, per setting and executable,
# the tests run, passed, skipped and failed.
set -euo pipefail
cd "$(dirname "$0")/.."

settings=("$@")
if [ ${#settings[@]} -eq 0 ]; then settings=(neon sve2-128 sve-256 sve2-512); fi

qemu_cpu_of() {
  case "$1" in
    neon) echo "cortex-a53" ;;
    sve2-128) echo "max,sve-default-vector-length=16" ;;
    sve-256) echo "max,sve-default-vector-length=32" ;;
    sve2-512) echo "max,sve-default-vector-length=64" ;;
    sve2-2048) echo "max,sve-default-vector-length=256" ;;
    *) return 1 ;;
  esac
}
target_of() {
  case "$1" in
    neon) echo "NEON" ;;
    sve2-128) echo "SVE2_128" ;;
    sve-256) echo "SVE_256" ;;
    sve2-512 | sve2-2048) echo "SVE2" ;;
  esac
}
for s in "${settings[@]}"; do
  if ! qemu_cpu_of "$s" > /dev/null; then
    echo "test-aarch64: unknown setting \"$s\" (known: neon sve2-128 sve-256 sve2-512 sve2-2048)" >&2
    exit 2
  fi
done

# ---- 1. Dependencies (idempotent) ----
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
packages=(
  cmake ninja-build pkg-config
  libeigen3-dev nlohmann-json3-dev libcli11-dev      # architecture-independent headers
  g++-aarch64-linux-gnu qemu-user
  libhwy-dev:arm64 libpng-dev:arm64 libjpeg-dev:arm64 libgtest-dev:arm64 libgmock-dev:arm64
  libyaml-cpp0.7:arm64 libtinyxml2-dev:arm64           # io: calibration files
)
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "test-aarch64: dpkg --add-architecture arm64"
  "${sudo_cmd[@]}" dpkg --add-architecture arm64
  "${sudo_cmd[@]}" apt-get update -qq
fi
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "test-aarch64: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq || echo "test-aarch64: apt-get update failed; trying the cached package lists"
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" > /dev/null
fi
# libyaml-cpp-dev is not Multi-Arch: installing its arm64 package would remove the host's (and
# break the native and fuzz builds). Its headers and CMake package are unpacked into the build
# folder instead, and point at the arm64 runtime library installed above.
yaml_dev=$PWD/build/aarch64-deps/yaml-cpp
yaml_cmake=$yaml_dev/usr/lib/aarch64-linux-gnu/cmake/yaml-cpp
if [ ! -f "$yaml_cmake/yaml-cpp-config.cmake" ]; then
  rm -rf "$yaml_dev"
  mkdir -p "$yaml_dev"
  (cd "$yaml_dev" && apt-get download -qq libyaml-cpp-dev:arm64 2> /dev/null)
  dpkg-deb -x "$yaml_dev"/libyaml-cpp-dev_*_arm64.deb "$yaml_dev"
  runtime=$(readlink -f /usr/lib/aarch64-linux-gnu/libyaml-cpp.so.0.7)
  ln -sf "$runtime" "$yaml_dev/usr/lib/aarch64-linux-gnu/$(basename "$runtime")"
fi

# ---- 2. Cross build ----
build_start=$(date +%s)
cmake --preset aarch64 -Dyaml-cpp_DIR="$yaml_cmake" > /dev/null
cmake --build --preset aarch64
build_s=$(( $(date +%s) - build_start ))
echo "test-aarch64: cross build took ${build_s} s"

bin=build/aarch64
# Longest first (measured under emulation), so the two slots finish together.
executables=(stereo_tests detect_tests cli_run_tests geometry_tests io_tests runtime_tests
             cli_tests cli_harris_tests cli_homography_tests cli_detect_tests run_unit_tests
             features_tests pipeline_tests core_tests dispatch_tests cli_rtm_tests)
# Every test executable the build made must be in the list: none is left out silently.
for f in "$bin"/*_tests; do
  name=$(basename "$f")
  if [[ ! " ${executables[*]} " == *" $name "* ]]; then
    echo "test-aarch64: $name is built but not in the list of executables to run" >&2
    exit 1
  fi
done

# AARCH64_EXECUTABLES (optional, space-separated): run only these of the list (CI runs the CLI
# tests, thin layers over the kernels, at one setting only: they are the slowest under qemu).
if [ -n "${AARCH64_EXECUTABLES:-}" ]; then
  for name in $AARCH64_EXECUTABLES; do
    if [[ ! " ${executables[*]} " == *" $name "* ]]; then
      echo "test-aarch64: AARCH64_EXECUTABLES names $name, which is not a test executable" >&2
      exit 1
    fi
  done
  read -r -a executables <<< "$AARCH64_EXECUTABLES"
fi

# `-L /`: the arm64 loader and libc of the multiarch packages (see the toolchain file).
export QEMU_LD_PREFIX=/
status=0
summary=()
for s in "${settings[@]}"; do
  export QEMU_CPU
  QEMU_CPU=$(qemu_cpu_of "$s")
  want=$(target_of "$s")
  logs="$bin/test-logs/$s"
  rm -rf "$logs"
  mkdir -p "$logs"
  echo "test-aarch64: ---- $s (QEMU_CPU=$QEMU_CPU, expected target $want) ----"
  info=$(qemu-aarch64 "$bin/parvis" info)
  echo "$info"
  expected_line="kernel targets: cvf $want, ssd $want, harris $want, homography $want, hog $want"
  if ! grep -qxF "$expected_line" <<< "$info"; then
    echo "test-aarch64: $s: expected \"$expected_line\"" >&2
    status=1
  fi
  set_start=$(date +%s)
  # Each executable's output goes to its log; its exit code to a .rc file beside it.
  printf '%s\n' "${executables[@]}" | xargs -P 2 -I{} sh -c \
    'start=$(date +%s); qemu-aarch64 "$1/$2" > "$3/$2.log" 2>&1; echo $? > "$3/$2.rc"; echo $(( $(date +%s) - start )) > "$3/$2.s"' \
    _ "$bin" {} "$logs"
  for e in "${executables[@]}"; do
    log="$logs/$e.log"
    rc=$(cat "$logs/$e.rc")
    ran=$(sed -nE 's/^\[==========\] ([0-9]+) tests? from .* ran.*/\1/p' "$log" | tail -1)
    passed=$(sed -nE 's/^\[  PASSED  \] ([0-9]+) tests?.*/\1/p' "$log" | tail -1)
    skipped=$(sed -nE 's/^\[  SKIPPED \] ([0-9]+) tests?.*/\1/p' "$log" | tail -1)
    failed=$(sed -nE 's/^ ?([0-9]+) FAILED TESTS?.*/\1/p' "$log" | tail -1)
    line=$(printf '%-10s %-22s %4s run, %4s passed, %3s skipped, %3s failed, %5s s' "$s" "$e" \
           "${ran:-?}" "${passed:-0}" "${skipped:-0}" "${failed:-0}" "$(cat "$logs/$e.s")")
    if [ "$rc" != 0 ]; then
      line="$line  FAILED (exit $rc; $log)"
      status=1
      grep -E '^\[  FAILED  \]|^\[  SKIPPED \]' "$log" | sort -u | head -40 >&2 || true
    fi
    # No test may skip: what cannot run under qemu is compiled out (tests/data/README.md). The
    # one exception, by request: AARCH64_ALLOW_SHARED_DATA_SKIPS=1 on a clone without
    # ../shared/data lets the shared-data skips (and only those) pass.
    shared_skips=$(grep -c 'parvis: needs the shared data: ' "$log" || true)
    if [ "${skipped:-0}" -gt 0 ] &&
       { [ "${AARCH64_ALLOW_SHARED_DATA_SKIPS:-0}" != 1 ] || [ "$skipped" -gt "$shared_skips" ]; }; then
      line="$line  SKIPS (none may skip here; $log)"
      status=1
    fi
    summary+=("$line")
    echo "$line"
  done
  # Skips are reported, never silent: each skipped test with its reason.
  grep -h -B1 -E '^\[  SKIPPED \] [A-Za-z]' "$logs"/*.log | grep -vE '^--$' | head -60 || true
  echo "test-aarch64: $s took $(( $(date +%s) - set_start )) s"
done

echo "test-aarch64: summary (cross build ${build_s} s)"
printf '%s\n' "${summary[@]}"
exit $status
