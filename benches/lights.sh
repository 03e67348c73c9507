#!/usr/bin/env bash
# benches/lights.sh: rays per second with soft shadows and ambient occlusion on. Renders
# scenes/glass_on_textured_floor.toml (a 25-sample rectangular area light, a glass sphere, a
# mipmapped image texture) and scenes/mesh_ao.toml (the bunny with 32-ray AO as the ambient
# term), several times each, and reports the median time, the rays traced (all kinds, and the
# shadow/AO rays among them) and Mrays/s. The report is also written as Markdown to
# benches/results/YYYY-MM-DD-<hostname>-lights.md, with the machine (lscpu) and the commands.
#
# This is a benchmark, not a test: it fails only when whitted cannot be built or run.
#
# Usage: benches/lights.sh [options]
#   --runs N       timed runs per scene (default 3, after one untimed warm-up)
#   --threads N    worker threads (default 2)
#   --no-build     use the existing target/release/whitted
#   --no-record    print only; write nothing under benches/results/
#   -h, --help     this text
#
# Environment: WHITTED_BIN overrides the binary (default target/release/whitted).
set -euo pipefail

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; }

RUNS=3
THREADS=2
BUILD=1
RECORD=1
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS="$2"; shift ;;
    --threads) THREADS="$2"; shift ;;
    --no-build) BUILD=0 ;;
    --no-record) RECORD=0 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "lights.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
  shift
done

cd "$(dirname "$0")/.."
BIN="${WHITTED_BIN:-target/release/whitted}"
if [ "$BUILD" = 1 ] && [ -z "${WHITTED_BIN:-}" ]; then
  cargo build --release -q -p whitted-cli
fi
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT

SCENES=("scenes/glass_on_textured_floor.toml" "scenes/mesh_ao.toml")
REPORT="$OUT/report.md"
{
  echo "| scene | median s | rays | shadow + AO rays | Mrays/s |"
  echo "|---|---|---|---|---|"
} > "$REPORT"
for scene in "${SCENES[@]}"; do
  cmd=("$BIN" render "$scene" --threads "$THREADS" -o "$OUT/img.png")
  "${cmd[@]}" > /dev/null 2>&1   # warm-up
  times=()
  line=""
  for _ in $(seq "$RUNS"); do
    line="$("${cmd[@]}" 2>&1 | grep '^rendered' | tail -1)"
    times+=("$(echo "$line" | sed -E 's/.* in ([0-9.]+) s.*/\1/')")
  done
  median="$(printf '%s\n' "${times[@]}" | sort -g | sed -n "$(( (RUNS + 1) / 2 ))p")"
  mrays="$(echo "$line" | sed -E 's/.*: ([0-9.]+) Mrays \(.*/\1/')"
  shadow="$(echo "$line" | sed -E 's/.*shadow ([0-9]+).*/\1/')"
  rate="$(awk -v r="$mrays" -v t="$median" 'BEGIN { printf "%.2f", r / t }')"
  echo "| \`$scene\` | $median | ${mrays} M | $shadow | $rate |" >> "$REPORT"
  echo "command: ${cmd[*]}" >> "$OUT/commands"
done
cat "$REPORT"
if [ "$RECORD" = 1 ]; then
  dest="benches/results/$(date -u +%F)-$(hostname -s)-lights.md"
  {
    echo "# Soft shadows and ambient occlusion: rays per second"
    echo
    echo "Recorded by \`benches/lights.sh --runs $RUNS --threads $THREADS\` on $(date -u '+%F %H:%M UTC'),"
    echo "commit $(git rev-parse --short HEAD), release build. Load average at start: $(cut -d' ' -f1-3 /proc/loadavg)."
    echo
    cat "$REPORT"
    echo
    echo "Commands (median of $RUNS timed runs after one warm-up):"
    echo
    echo '```'
    cat "$OUT/commands"
    echo '```'
    echo
    echo "Machine:"
    echo
    echo '```'
    lscpu | grep -E 'Model name|^CPU\(s\)|Thread|MHz|L2|L3' || true
    echo '```'
  } > "$dest"
  echo "wrote $dest"
fi
