#!/usr/bin/env bash
# One line about the skipped tests of the last `ctest --preset NAME` run, read from the JUnit
# file the test presets write (build/NAME/ctest-junit.xml; tests/data/README.md):
#
#   tests/skip_summary.sh build/ci                  # after ctest --preset ci
#   tests/skip_summary.sh --fail-on-skip build/ci   # CI: any skip is a failure
#
# A test that needs ../shared/data skips through PARVIS_REQUIRE_SHARED_DATA (tests/test_util.h),
# whose message starts with "parvis: needs the shared data: "; such skips are explained. Any
# other skip is unexplained and always fails this script (exit 1), naming the tests; with
# --fail-on-skip every skip fails it. Exit 2: no JUnit file.
set -euo pipefail

fail_on_skip=0
if [ "${1:-}" = "--fail-on-skip" ]; then
  fail_on_skip=1
  shift
fi
if [ $# -ne 1 ]; then
  echo "usage: tests/skip_summary.sh [--fail-on-skip] BUILD_DIR|JUNIT_FILE" >&2
  exit 2
fi
junit=$1
if [ -d "$junit" ]; then junit="$junit/ctest-junit.xml"; fi
if [ ! -f "$junit" ]; then
  echo "skip_summary: $junit not found (run ctest with a test preset first)" >&2
  exit 2
fi

# Per test case: its name, whether it ran, and whether its output holds the shared-data words.
# ctest writes one <testcase ...> element per test, with status="notrun" (and a <skipped/>
# child) for a skipped one, status="disabled" for a disabled one, and the output in
# <system-out>. The totals are checked against the suite's skipped= and disabled= counts.
counts=$(awk '
  function flush() {
    if (name == "") return
    total++
    if (skip) {
      if (shared) explained++
      else { unexplained++; names = names " " name }
    }
    name = ""
  }
  /<testsuite / { in_suite = 1 }
  in_suite && /^[ \t]*skipped="/ { v = $0; gsub(/[^0-9]/, "", v); suite_skipped = v + 0 }
  in_suite && /^[ \t]*disabled="/ { v = $0; gsub(/[^0-9]/, "", v); suite_disabled = v + 0 }
  in_suite && />/ { in_suite = 0 }
  /<testcase / {
    flush()
    name = $0; sub(/.*<testcase [^>]*name="/, "", name); sub(/".*/, "", name)
    skip = ($0 ~ /status="(notrun|disabled|skipped)"/)
    shared = 0
  }
  /<skipped/ { skip = 1 }
  /parvis: needs the shared data: / { shared = 1 }
  /<\/testcase>/ { flush() }
  END {
    flush()
    printf "%d %d %d %d%s\n", total, explained, unexplained, suite_skipped + suite_disabled, names
  }' "$junit")
read -r total explained unexplained suite_skipped names <<< "$counts"
skipped=$((explained + unexplained))
if [ "$skipped" != "$suite_skipped" ]; then
  echo "skip_summary: $junit says $suite_skipped skipped or disabled, its test cases $skipped" >&2
  exit 2
fi

dir=$(grep -o 'parvis: needs the shared data: [^ ]* is absent' "$junit" | head -1 |
      sed -E 's/parvis: needs the shared data: (.*) is absent/\1/' || true)
line="parvis tests: $total tests, $skipped skipped"
if [ "$explained" -gt 0 ]; then
  line="$line: $explained because the shared data ${dir:-../shared/data} is absent (set the CMake variable PARVIS_SHARED_DATA_DIR)"
fi
if [ "$unexplained" -gt 0 ]; then
  line="$line; $unexplained unexplained: $names"
fi
echo "$line"

if [ "$unexplained" -gt 0 ]; then exit 1; fi
if [ "$fail_on_skip" = 1 ] && [ "$skipped" -gt 0 ]; then
  echo "skip_summary: $skipped tests skipped; none may skip here" >&2
  exit 1
fi
exit 0
