#!/usr/bin/env bash
# benches/aa.sh: the cost of anti-aliasing on the classic scene. Renders
# scenes/whitted_1980.toml at 16 samples per pixel with the regular 4x4 grid and
# with Whitted's adaptive supersampling (4x4 at the deepest level: max depth 2),
# several times each, and reports the median render time, the rays traced (all
# kinds and camera rays), Mrays/s, and the rays adaptive sampling saved against
# the grid. The same report is written as Markdown to
# benches/results/YYYY-MM-DD-<hostname>-aa.md, with the machine (lscpu) and the
# commands.
#
# This is a benchmark, not a test: it never fails because of the numbers, only
# when whitted cannot be built or run.
#
# Usage: benches/aa.sh [options]
#   --runs N            timed runs per mode (default 3, after one untimed warm-up)
#   --threads N         worker threads (default 2)
#   --size WxH          image size (default: the scene's, 800x450)
#   --adaptive T:D      adaptive threshold and max depth (default 0.1:2)
#   --no-build          use the existing target/release/whitted
#   --no-record         print only; write nothing under benches/results/
#   -h, --help          this text
#
# Environment: WHITTED_BIN overrides the binary (default target/release/whitted).
set -euo pipefail

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; }

RUNS=3
THREADS=2
SIZE=""
ADAPTIVE="0.1:2"
BUILD=1
RECORD=1
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS="$2"; shift ;;
    --threads) THREADS="$2"; shift ;;
    --size) SIZE="$2"; shift ;;
    --adaptive) ADAPTIVE="$2"; shift ;;
    --no-build) BUILD=0 ;;
    --no-record) RECORD=0 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "unknown option: $1 (try --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$RUNS" in ''|*[!0-9]*|0) echo "--runs needs a positive integer" >&2; exit 2 ;; esac

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
BIN="${WHITTED_BIN:-$ROOT/target/release/whitted}"
SCENE="scenes/whitted_1980.toml"
OUT="$(mktemp -d /tmp/whitted-aa.XXXXXX)"

if [ "$BUILD" = 1 ] && [ -z "${WHITTED_BIN:-}" ]; then
  cargo build --release -p whitted-cli >&2
fi
[ -x "$BIN" ] || { echo "no whitted binary at $BIN" >&2; exit 1; }

SIZE_ARGS=()
[ -n "$SIZE" ] && SIZE_ARGS=(--size "$SIZE")
declare -A MODE_ARGS=(
  [grid]="--spp 16 --sampler grid"
  [adaptive]="--adaptive $ADAPTIVE"
)

# One run: prints "seconds total_rays camera_rays mrays_per_s" from whitted's summary line
# ("rendered WxH in S s: X Mrays (camera C, shadow ...) = Y Mrays/s -> OUT").
run_once() {
  local mode="$1" log="$OUT/$1.log"
  # shellcheck disable=SC2086
  "$BIN" render "$SCENE" "${SIZE_ARGS[@]}" ${MODE_ARGS[$mode]} --threads "$THREADS" \
    -o "$OUT/$mode.png" 2> "$log"
  sed -n 's/^rendered [0-9x]* in \([0-9.]*\) s: \([0-9.]*\) Mrays (camera \([0-9]*\), .* = \([0-9.]*\) Mrays\/s.*/\1 \2 \3 \4/p' "$log"
}

median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }

LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)"
declare -A SECS MRAYS CAMERA RATE
for mode in grid adaptive; do
  run_once "$mode" > /dev/null  # warm-up
  : > "$OUT/$mode.runs"
  for _ in $(seq "$RUNS"); do run_once "$mode" >> "$OUT/$mode.runs"; done
  SECS[$mode]=$(cut -d' ' -f1 "$OUT/$mode.runs" | median)
  MRAYS[$mode]=$(cut -d' ' -f2 "$OUT/$mode.runs" | median)
  CAMERA[$mode]=$(cut -d' ' -f3 "$OUT/$mode.runs" | median)
  RATE[$mode]=$(cut -d' ' -f4 "$OUT/$mode.runs" | median)
done

LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)"

saving() { awk -v a="$1" -v g="$2" 'BEGIN {printf "%.1f", 100 * (1 - a / g)}'; }
ratio() { awk -v a="$1" -v g="$2" 'BEGIN {printf "%.2f", g / a}'; }
SAVE_ALL=$(saving "${MRAYS[adaptive]}" "${MRAYS[grid]}")
SAVE_CAM=$(saving "${CAMERA[adaptive]}" "${CAMERA[grid]}")
SPEEDUP=$(ratio "${SECS[adaptive]}" "${SECS[grid]}")

REPORT="$OUT/report.md"
{
  echo "# Anti-aliasing cost: 4x4 grid vs Whitted adaptive on the classic scene"
  echo
  echo "- date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "- commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "- scene: \`$SCENE\` ${SIZE:-at its own size}, $THREADS threads, median of $RUNS runs after a warm-up"
  echo "- load average (1, 5, 15 min) before: $LOAD_BEFORE; after: $LOAD_AFTER (times are only comparable on an idle machine; ray counts are exact)"
  echo "- commands:"
  echo "  - grid: \`whitted render $SCENE ${SIZE_ARGS[*]} ${MODE_ARGS[grid]} --threads $THREADS\`"
  echo "  - adaptive: \`whitted render $SCENE ${SIZE_ARGS[*]} ${MODE_ARGS[adaptive]} --threads $THREADS\`"
  echo
  echo "| mode | time (s) | rays (M) | camera rays | Mrays/s |"
  echo "|---|---:|---:|---:|---:|"
  for mode in grid adaptive; do
    echo "| $mode | ${SECS[$mode]} | ${MRAYS[$mode]} | ${CAMERA[$mode]} | ${RATE[$mode]} |"
  done
  echo
  echo "Adaptive saving against the grid: $SAVE_ALL % of all rays, $SAVE_CAM % of camera rays; ${SPEEDUP}x faster."
  echo
  echo "Mrays/s differ between the modes because the ray mix differs: adaptive sampling spends its extra"
  echo "rays where the image changes (edges, the glass and mirror spheres), whose camera rays spawn"
  echo "more shadow, reflection and refraction rays than the average grid ray."
  echo
  echo "## Machine"
  echo
  echo '```'
  lscpu | grep -E '^(Model name|CPU\(s\)|Thread|Core|Socket|CPU max MHz|L2|L3)' || true
  echo '```'
} > "$REPORT"
cat "$REPORT"
if [ "$RECORD" = 1 ]; then
  DEST="benches/results/$(date -u +%Y-%m-%d)-$(hostname)-aa.md"
  cp "$REPORT" "$DEST"
  echo "recorded in $DEST" >&2
fi
