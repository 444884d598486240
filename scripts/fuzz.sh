#!/usr/bin/env bash
# Builds and runs the libFuzzer targets of fuzz/ (docs/fuzzing.md).
#
#   scripts/fuzz.sh list               the targets
#   scripts/fuzz.sh TARGET SECONDS     regression inputs of TARGET, then fuzz it for SECONDS
#   scripts/fuzz.sh all SECONDS        the same for every target, one after the other
#
# Configures and builds the `fuzz` preset (build/fuzz) when needed. Each target first runs the
# committed inputs in fuzz/regressions/TARGET/ once, then fuzzes a scratch copy of the seeds
# (fuzz/corpus/TARGET/, plus the files of that format in ../shared/data when it exists); the
# committed corpus is never written. Crash artifacts go to the scratch folder, which is printed.
# Prints per target: executions, wall time, crashes found; exits 1 when any target crashed (or
# broke an invariant, timed out, ran out of memory or leaked), 2 on bad usage.
#
# Environment:
#   FUZZ_WORK_DIR     scratch folder (default: a new mktemp -d); kept afterwards
#   FUZZ_BUILD_DIR    the fuzz build (default: build/fuzz, from `cmake --preset fuzz`)
#   FUZZ_NO_BUILD=1   do not configure/build; use the binaries in FUZZ_BUILD_DIR as they are
#   FUZZ_KEEP_GOING=1 for long runs: libFuzzer's fork mode with -ignore_crashes=1, so a crash is
#                     recorded and fuzzing goes on (every distinct crash is saved), and failing
#                     regression inputs do not stop the fuzzing; exit 1 still
#   FUZZ_SHARED_SEEDS how many of the smallest matching files of ../shared/data to add (default 16)
#   FUZZ_JOBS         parallel build jobs (default 2)
#   FUZZ_PARALLEL     targets fuzzed at once by `all` (default 1; .ci/run uses 2, one per core)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

usage() {
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

targets() {
  local f
  for f in fuzz/fuzz_*.cc; do
    f=${f#fuzz/fuzz_}
    echo "${f%.cc}"
  done
}

# The libFuzzer dictionary of a target (empty: none).
dict_of() {
  case $1 in
    png | jpeg | pnm | sysfs) echo "fuzz/dict/$1.dict" ;;
    platform_json | meta_json) echo "fuzz/dict/json.dict" ;;
    opencv_calibration | ros_camera_info) echo "fuzz/dict/calibration.dict" ;;
    *) echo "fuzz/dict/text_numbers.dict" ;;
  esac
}

# Longest input libFuzzer makes for a target: the largest real file of the format, rounded up.
max_len_of() {
  case $1 in
    png | jpeg | hog_model) echo 65536 ;;
    pnm) echo 16384 ;;
    *) echo 16384 ;;
  esac
}

# Real files of a target's format in ../shared/data (find expressions), used as extra seeds.
shared_seeds() {
  local data=$root/../shared/data
  [ -d "$data" ] || return 0
  case $1 in
    png) find -L "$data" -type f -name '*.png' -size -256k ;;
    jpeg) find -L "$data" -type f \( -name '*.jpg' -o -name '*.jpeg' \) -size -256k ;;
    pnm) find -L "$data" -type f \( -name '*.pgm' -o -name '*.ppm' -o -name '*.pfm' \) -size -256k ;;
    meta_json) find -L "$data" -type f -name 'meta.json' ;;
    platform_json) find -L "$data" -path '*platforms*' -type f -name '*.json' ;;
    hog_model) find -L "$data" -type f -name 'hog_people_*.txt' ;;
    annotations_csv) find -L "$data" -type f -name 'annotations.csv' ;;
    # The homography pairs' matches.txt ("x1 y1 1 x2 y2 1 flag" rows), converted to the CSV.
    matches_csv) find -L "$data" -type f \( -name 'matches.csv' -o -name 'matches.txt' \) ;;
    *) ;;
  esac
}

build() {
  [ "${FUZZ_NO_BUILD:-0}" = 1 ] && return 0
  if [ ! -f "$build_dir/CMakeCache.txt" ]; then
    if [ "$build_dir" != build/fuzz ]; then
      echo "fuzz: $build_dir is not configured (only build/fuzz is configured here)" >&2
      exit 2
    fi
    cmake --preset fuzz > /dev/null
  fi
  cmake --build "$build_dir" --target parvis_fuzzers -j "${FUZZ_JOBS:-2}"
}

# run_target NAME SECONDS: prints one summary line; returns 1 on a crash.
run_target() {
  local t=$1 secs=$2
  local bin=$build_dir/fuzz_$t
  local dir=$work/$t
  [ -x "$bin" ] || { echo "fuzz: $bin not built" >&2; return 1; }
  mkdir -p "$dir/corpus" "$dir/artifacts" "$dir/tmp"
  local -a opts=(-rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10
                 "-max_len=$(max_len_of "$t")" "-artifact_prefix=$dir/artifacts/")
  local dict
  dict=$(dict_of "$t")
  [ -f "$dict" ] && opts+=("-dict=$root/$dict")

  # 1. The committed regression inputs, each run once.
  local -a regressions=()
  if [ -d "fuzz/regressions/$t" ]; then
    mapfile -t regressions < <(find "fuzz/regressions/$t" -type f ! -name '*.md' | sort)
  fi
  local regressions_failed=0
  if [ ${#regressions[@]} -gt 0 ]; then
    if ! TMPDIR=$dir/tmp "$bin" "${opts[@]}" "${regressions[@]}" > "$dir/regressions.log" 2>&1; then
      echo "fuzz: $t: a regression input fails again (log: $dir/regressions.log)"
      grep -m 5 -E 'Running: |ERROR: |runtime error:|invariant broken|check:|terminate called' \
        "$dir/regressions.log" || tail -n 20 "$dir/regressions.log"
      [ "${FUZZ_KEEP_GOING:-0}" = 1 ] || return 1
      regressions_failed=1
    fi
  fi

  # 2. Fuzzing, on a scratch copy of the seeds.
  if [ -d "fuzz/corpus/$t" ]; then cp -r "fuzz/corpus/$t/." "$dir/corpus/"; fi
  local n_shared=0 f
  while IFS= read -r f; do
    [ -n "$f" ] || continue
    if [ "$t" = matches_csv ] && [ "${f##*/}" = matches.txt ]; then
      { echo "x1,y1,x2,y2"; awk 'NF >= 5 { print $1 "," $2 "," $4 "," $5 }' "$f"; } \
        > "$dir/corpus/shared_$n_shared.csv"
    else
      cp "$f" "$dir/corpus/shared_$n_shared.${f##*.}"
    fi
    n_shared=$((n_shared + 1))
  done < <(shared_seeds "$t" | xargs -d '\n' -r stat -c '%s %n' | sort -n -k1,1 -k2 |
           head -n "${FUZZ_SHARED_SEEDS:-16}" | cut -d' ' -f2-)
  if [ "${FUZZ_KEEP_GOING:-0}" = 1 ]; then
    opts+=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  fi
  local start end rc=0
  start=$(date +%s.%N)
  TMPDIR=$dir/tmp "$bin" "${opts[@]}" -max_total_time="$secs" -print_final_stats=1 \
    "$dir/corpus" > "$dir/fuzz.log" 2>&1 || rc=$?
  end=$(date +%s.%N)
  local execs
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$dir/fuzz.log" | tail -n 1 |
          grep -o '[0-9]*$' || true)
  if [ -z "$execs" ]; then  # fork mode prints no final stats: the last "#N" status line
    execs=$(grep -o '^#[0-9]*' "$dir/fuzz.log" | tail -n 1 | tr -d '#' || true)
  fi
  local crashes
  crashes=$(find "$dir/artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
            -o -name 'oom-*' \) | wc -l)
  printf 'fuzz: %-16s seconds %6.1f  executions %10s  seeds %3d (+%d shared)  crashes %d  exit %d\n' \
    "$t" "$(awk -v a="$start" -v b="$end" 'BEGIN { print b - a }')" "${execs:-?}" \
    "$(find "fuzz/corpus/$t" -type f 2> /dev/null | wc -l)" "$n_shared" "$crashes" "$rc"
  [ "$regressions_failed" -eq 0 ] || echo "fuzz: $t: regression inputs failed (see above)"
  if [ "$rc" -ne 0 ] || [ "$crashes" -ne 0 ]; then
    echo "fuzz: $t: crash inputs in $dir/artifacts/ (log: $dir/fuzz.log); once fixed, copy" \
         "each into fuzz/regressions/$t/"
    grep -m 5 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|invariant broken|check:|terminate called|what\(\):' \
      "$dir/fuzz.log" || true
    if [ "${FUZZ_KEEP_GOING:-0}" = 1 ]; then
      # Fork mode keeps no per-crash report: replay each input once and print what it does.
      local a what
      mkdir -p "$dir/replays"
      for a in "$dir"/artifacts/*; do
        [ -s "$a" ] || continue
        TMPDIR=$dir/tmp "$bin" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 "$a" \
          > "$dir/replays/${a##*/}.log" 2>&1 && what="does not fail when replayed" ||
          what=$(grep -m 1 -E -A2 'invariant broken|runtime error:|ERROR: (AddressSanitizer|libFuzzer)|terminate called' \
                 "$dir/replays/${a##*/}.log" | grep -v -E '^ *#[0-9]|^--' | tr '\n' ' ' | cut -c1-300)
        echo "fuzz: $t: $(basename "$a"): $what"
      done
    fi
    return 1
  fi
  return "$regressions_failed"
}

[ $# -ge 1 ] || usage
build_dir=${FUZZ_BUILD_DIR:-build/fuzz}
case $1 in
  list) targets; exit 0 ;;
  -h | --help) usage ;;
esac
[ $# -eq 2 ] || usage
what=$1 secs=$2
[[ $secs =~ ^[1-9][0-9]*$ ]] || { echo "fuzz: SECONDS must be a positive integer, got '$secs'" >&2; exit 2; }
if [ "$what" = all ]; then
  mapfile -t list < <(targets)
else
  targets | grep -qx -- "$what" || { echo "fuzz: unknown target '$what' (scripts/fuzz.sh list)" >&2; exit 2; }
  list=("$what")
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
build
work=${FUZZ_WORK_DIR:-$(mktemp -d "${TMPDIR:-/tmp}/parvis-fuzz.XXXXXX")}
mkdir -p "$work"
echo "fuzz: scratch folder $work"
failed=()
parallel=${FUZZ_PARALLEL:-1}
[[ $parallel =~ ^[1-9][0-9]*$ ]] || { echo "fuzz: FUZZ_PARALLEL must be a positive integer, got '$parallel'" >&2; exit 2; }
if [ "$parallel" -eq 1 ]; then
  for t in "${list[@]}"; do
    run_target "$t" "$secs" || failed+=("$t")
  done
else
  # Up to $parallel targets at once (each libFuzzer process is single-threaded); every target's
  # lines are kept in its folder and printed in order once all have finished.
  for t in "${list[@]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
    mkdir -p "$work/$t"
    (
      rc=0
      run_target "$t" "$secs" > "$work/$t/summary.txt" 2>&1 || rc=$?
      echo "$rc" > "$work/$t/summary.rc"
    ) &
  done
  wait
  for t in "${list[@]}"; do
    cat "$work/$t/summary.txt"
    [ "$(cat "$work/$t/summary.rc" 2>/dev/null)" = 0 ] || failed+=("$t")
  done
fi
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]}"
  exit 1
fi
echo "fuzz: ${#list[@]} target(s) ran with no crash"
