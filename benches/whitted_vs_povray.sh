#!/usr/bin/env bash
# benches/whitted_vs_povray.sh: whitted against POV-Ray 3.7 on the classic
# Whitted scene, in the same run, on the same machine.
#
# Renders scenes/whitted_1980.toml with whitted and benches/povray/whitted_1980.pov
# (the same scene transcribed for POV-Ray) at 1280x720, 1 sample per pixel,
# depth 5 (POV-Ray: max_trace_level 6, see the .pov), two point lights, at 1 and
# 2 threads, several times each, and prints for every renderer and thread count
# the median whole-process wall time, the median render-only time each renderer
# reports about itself, the rays traced and Mrays/s, then the time ratio
# POV-Ray / whitted and PASS/FAIL against the 3x target. The same report is
# written as Markdown to benches/results/YYYY-MM-DD-<hostname>-whitted-vs-povray.md.
#
# This is a benchmark, not a test: it never fails because of the numbers, only
# when a renderer cannot be built, installed or run.
#
# Usage: benches/whitted_vs_povray.sh [options]
#   --povray-only     run only the POV-Ray half (no cargo build, no whitted);
#                     records to ...-whitted-vs-povray-povray-only.md
#   --runs N          timed runs per renderer and thread count (default 5,
#                     after one untimed warm-up run)
#   --threads "1 2"   thread counts to measure (default "1 2")
#   --no-build        skip cargo build and use the existing whitted binary
#   --no-record       print only; write nothing under benches/results/
#   --out DIR         where the rendered images and logs go
#                     (default: a fresh directory under /tmp)
#   -h, --help        this text
#
# Environment: WHITTED_BIN overrides the whitted binary (default
# target/release/whitted, built with cargo build --release -p whitted-cli).
set -euo pipefail

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; }

POVRAY_ONLY=0
RUNS=5
THREAD_LIST="1 2"
RECORD=1
BUILD=1
OUT=""
while [ $# -gt 0 ]; do
  case "$1" in
    --povray-only) POVRAY_ONLY=1 ;;
    --runs) RUNS="$2"; shift ;;
    --runs=*) RUNS="${1#*=}" ;;
    --threads) THREAD_LIST="$2"; shift ;;
    --threads=*) THREAD_LIST="${1#*=}" ;;
    --no-record) RECORD=0 ;;
    --no-build) BUILD=0 ;;
    --out) OUT="$2"; shift ;;
    --out=*) OUT="${1#*=}" ;;
    -h|--help) usage; exit 0 ;;
    *) echo "unknown option: $1 (try --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$RUNS" in ''|*[!0-9]*|0) echo "--runs needs a positive integer" >&2; exit 2 ;; esac

# Everything runs from the repository root, whatever the caller's directory.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

WIDTH=1280
HEIGHT=720
DEPTH=5
SCENE_TOML=scenes/whitted_1980.toml
SCENE_POV=benches/povray/whitted_1980.pov
TARGET=3
WHITTED_BIN="${WHITTED_BIN:-target/release/whitted}"

if [ -z "$OUT" ]; then OUT="$(mktemp -d /tmp/whitted-vs-povray.XXXXXX)"; fi
mkdir -p "$OUT"

log() { printf '== %s\n' "$*" >&2; }

# --- Setup ------------------------------------------------------------------
if ! command -v povray >/dev/null 2>&1; then
  log "povray not found: installing the Debian package"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y povray
fi

if [ "$POVRAY_ONLY" -eq 0 ]; then
  if [ "$BUILD" -eq 1 ]; then
    log "building whitted (cargo build --release -p whitted-cli)"
    cargo build --release -p whitted-cli
  fi
  if [ ! -x "$WHITTED_BIN" ]; then
    echo "whitted binary not found at $WHITTED_BIN after the build" >&2
    exit 1
  fi
fi

# The machine should be otherwise idle: a compile next door skews everything.
LOAD_START="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo n/a)"
case "$LOAD_START" in
  n/a) ;;
  *) if awk -v l="${LOAD_START%% *}" 'BEGIN { exit !(l > 0.5) }'; then
       log "warning: load average is $LOAD_START; other work will skew the timings"
     fi ;;
esac

HAVE_HYPERFINE=0
if command -v hyperfine >/dev/null 2>&1; then HAVE_HYPERFINE=1; fi

# --- Helpers ------------------------------------------------------------------
# median of the numbers on stdin, one a line ("n/a" if there are none)
median() {
  sort -g | awk '{ v[NR] = $1 }
    END { if (NR == 0) { print "n/a"; exit }
          if (NR % 2) printf "%.6f\n", v[(NR + 1) / 2];
          else printf "%.6f\n", (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}

# time_cmd NAME CMD: runs CMD (a shell command string that appends its own
# output to a log) once untimed and $RUNS times timed; prints the median
# whole-process wall time in seconds.
time_cmd() {
  local name="$1" cmd="$2"
  if [ "$HAVE_HYPERFINE" -eq 1 ]; then
    local json="$OUT/$name.hyperfine.json"
    hyperfine --style basic --warmup 1 --runs "$RUNS" --export-json "$json" \
      --command-name "$name" "$cmd" >"$OUT/$name.hyperfine.txt" 2>&1 || {
        cat "$OUT/$name.hyperfine.txt" >&2; return 1; }
    grep -o '"median": *[0-9.eE+-]*' "$json" | head -n1 | sed 's/.*: *//' \
      | awk '{ printf "%.6f\n", $1 }'
  else
    sh -c "$cmd"          # warm-up
    local i t0 t1
    for i in $(seq "$RUNS"); do
      t0=$(date +%s.%N)
      sh -c "$cmd"
      t1=$(date +%s.%N)
      echo "$t1 - $t0" | bc -l
    done | median
  fi
}

# The last $RUNS occurrences in a log are the timed runs (the first is the
# warm-up).
last_runs() { tail -n "$RUNS"; }

# POV-Ray 3.7 prints "Trace Time: 0 hours 0 minutes 0 seconds (0.476 seconds)"
pov_trace_times() {
  { grep -E '^ *Trace Time:' "$1" || true; } | sed -E 's/.*\(([0-9.]+) seconds\).*/\1/' | last_runs
}
pov_parse_times() {
  { grep -E '^ *Parse Time:' "$1" || true; } | sed -E 's/.*\(([0-9.]+) seconds\).*/\1/' | last_runs
}
# pov_stat LOG REGEX: the first number after REGEX in the last statistics block
pov_stat() {
  { grep -E "$2" "$1" || true; } | tail -n1 | sed -E "s/.*$2 *([0-9]+).*/\1/"
}

# whitted's closing summary line (stderr), e.g.
#   rendered 1280x720 in 0.123 s: 2.34 Mrays (camera 921600, shadow ...,
#   reflection ..., refraction ...) = 19.0 Mrays/s
# parsed tolerantly: missing pieces become "n/a", never an error.
whitted_summary_lines() { grep -iE '^ *rendered .* in [0-9.]+ *m?s' "$1" || true; }
whitted_render_times() {
  whitted_summary_lines "$1" | last_runs | awk '{
      if (match($0, /in [0-9.]+ *m?s/)) {
        s = substr($0, RSTART + 3, RLENGTH - 3); unit = (s ~ /ms/) ? 1e-3 : 1
        gsub(/[^0-9.]/, "", s); printf "%.6f\n", s * unit } }'
}
# total rays of the last summary line: the sum of the integer counters in the
# parenthesised breakdown if there is one, else the "X Mrays" / "X rays" total.
whitted_rays() {
  whitted_summary_lines "$1" | tail -n1 | awk '
    function num(s,   m) { m = 1
      if (s ~ /[kK]$/) m = 1e3; else if (s ~ /M$/) m = 1e6; else if (s ~ /G$/) m = 1e9
      gsub(/[^0-9.]/, "", s); return s * m }
    {
      total = ""
      if (match($0, /\([^)]*\)/)) {
        inner = substr($0, RSTART + 1, RLENGTH - 2); n = split(inner, parts, ",")
        sum = 0; ok = 0
        for (i = 1; i <= n; i++)
          if (match(parts[i], /[0-9][0-9_,.]*[kKMG]?$/)) {
            v = substr(parts[i], RSTART, RLENGTH); gsub(/_/, "", v); sum += num(v); ok++ }
        if (ok > 0) total = sum
      }
      if (total == "" && match($0, /[0-9.]+ *[kMG]?rays/)) {
        v = substr($0, RSTART, RLENGTH); sub(/ *rays/, "", v); gsub(/ /, "", v); total = num(v) }
      if (total == "") print "n/a"; else printf "%.0f\n", total; printed = 1
    }
    END { if (!printed) print "n/a" }'
}
whitted_breakdown() {
  whitted_summary_lines "$1" | tail -n1 | grep -oE '\([^)]*\)' | head -n1 | tr -d '()' || true
}

# mrays RAYS SECONDS
mrays() {
  if [ -z "$1" ] || [ -z "$2" ]; then echo "n/a"; return; fi
  case "$1$2" in *n/a*) echo "n/a"; return ;; esac
  awk -v r="$1" -v t="$2" 'BEGIN { if (t > 0) printf "%.2f\n", r / t / 1e6; else print "n/a" }'
}
# ratio A B -> A/B
ratio() {
  if [ -z "$1" ] || [ -z "$2" ]; then echo "n/a"; return; fi
  case "$1$2" in *n/a*) echo "n/a"; return ;; esac
  awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.2f\n", a / b; else print "n/a" }'
}
verdict() {
  case "$1" in n/a|'') echo "n/a"; return ;; esac
  awk -v r="$1" -v t="$TARGET" 'BEGIN { print (r >= t) ? "PASS" : "FAIL" }'
}
fmt_s() { case "$1" in n/a|'') echo "n/a" ;; *) printf '%.3f' "$1" ;; esac; }

q() { printf '%q' "$1"; }

# --- POV-Ray's fixed cost ---------------------------------------------------------
# POV-Ray 3.7's front end spends a fixed ~0.6-0.7 s per process (start-up,
# front-end/back-end message passing, mostly idle) whatever the image size;
# measured here as the wall time of a 1x1 render with the same options.
POV_BASE_OPTS="+I$SCENE_POV +Q9 -A -D -V +FN"
log "measuring POV-Ray's fixed per-process cost (1x1 render)"
POV_FIXED=$(time_cmd "povray-1x1" \
  "povray $POV_BASE_OPTS +O$(q "$OUT/pov-1x1.png") +W1 +H1 +WT1 >>$(q "$OUT/pov-1x1.log") 2>&1")

# --- Runs ---------------------------------------------------------------------------
declare -A WALL RENDER RAYS PARSE
POV_CMDS=()
WHITTED_CMDS=()
for T in $THREAD_LIST; do
  pov_png="$OUT/povray-${T}t.png"
  pov_log="$OUT/povray-${T}t.log"
  : >"$pov_log"
  pov_cmd="povray $POV_BASE_OPTS +O$(q "$pov_png") +W$WIDTH +H$HEIGHT +WT$T"
  POV_CMDS+=("$pov_cmd")
  log "POV-Ray, $T thread(s): $pov_cmd"
  WALL[pov,$T]=$(time_cmd "povray-${T}t" "$pov_cmd >>$(q "$pov_log") 2>&1")
  RENDER[pov,$T]=$(pov_trace_times "$pov_log" | median)
  PARSE[pov,$T]=$(pov_parse_times "$pov_log" | median)
  pov_rays=$(pov_stat "$pov_log" '^Rays:')
  pov_shadow=$(pov_stat "$pov_log" '^Shadow Ray Tests:')
  if [ -n "$pov_rays" ] && [ -n "$pov_shadow" ]; then
    RAYS[pov,$T]=$((pov_rays + pov_shadow))
  else
    RAYS[pov,$T]="n/a"
  fi

  if [ "$POVRAY_ONLY" -eq 0 ]; then
    w_png="$OUT/whitted-${T}t.png"
    w_log="$OUT/whitted-${T}t.log"
    : >"$w_log"
    w_cmd="$(q "$WHITTED_BIN") render $SCENE_TOML -o $(q "$w_png") --size ${WIDTH}x${HEIGHT} --max-depth $DEPTH --threads $T"
    WHITTED_CMDS+=("$w_cmd")
    log "whitted, $T thread(s): $w_cmd"
    WALL[whitted,$T]=$(time_cmd "whitted-${T}t" "$w_cmd >>$(q "$w_log") 2>&1")
    RENDER[whitted,$T]=$(whitted_render_times "$w_log" | median)
    RAYS[whitted,$T]=$(whitted_rays "$w_log")
  fi
done

# POV-Ray's ray counters, from the last 1-thread (or first listed) log
first_T=$(echo "$THREAD_LIST" | awk '{ print $1 }')
plog="$OUT/povray-${first_T}t.log"
P_PIXELS=$(pov_stat "$plog" '^Pixels:')
P_RAYS=$(pov_stat "$plog" '^Rays:')
P_SAVED=$(pov_stat "$plog" 'Saved:')
P_REFL=$(pov_stat "$plog" '^Reflected Rays:')
P_REFR=$(pov_stat "$plog" '^Refracted Rays:')
P_TRANS=$(pov_stat "$plog" '^Transmitted Rays:')
P_SHADOW=$(pov_stat "$plog" '^Shadow Ray Tests:')
P_MAXLEVEL=$({ grep -E 'Max Level:' "$plog" || true; } | tail -n1 | sed -E 's/.*Max Level: *([0-9/]+).*/\1/')

# --- Report -------------------------------------------------------------------------
LOAD_END="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo n/a)"
HOST="$(hostname 2>/dev/null || uname -n)"
DATE="$(date +%Y-%m-%d)"
CPU_MODEL="$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -n1)"
CPU_COUNT="$(nproc 2>/dev/null || echo '?')"
CORES_PER_SOCKET="$(lscpu 2>/dev/null | sed -n 's/^Core(s) per socket: *//p' | head -n1)"
THREADS_PER_CORE="$(lscpu 2>/dev/null | sed -n 's/^Thread(s) per core: *//p' | head -n1)"
KERNEL="$(uname -r)"
POV_VERSION="$(povray --version 2>&1 | grep -m1 -E '^POV-Ray [0-9]' || echo unknown)"
RUSTC_VERSION="$(rustc --version 2>/dev/null || echo 'not found')"
GIT_COMMIT="$(git rev-parse --short HEAD 2>/dev/null || echo 'none (no commit yet)')"
if [ -n "$(git status --porcelain 2>/dev/null | head -n1)" ]; then GIT_COMMIT="$GIT_COMMIT (+ uncommitted changes)"; fi
TIMER="hyperfine $(hyperfine --version 2>/dev/null | awk '{ print $2 }'), median of $RUNS runs after 1 warm-up run"
[ "$HAVE_HYPERFINE" -eq 1 ] || TIMER="bash loop with date +%s.%N, median of $RUNS runs after 1 warm-up run"

report() {
  echo "# whitted vs POV-Ray 3.7: classic Whitted scene, ${WIDTH}x${HEIGHT}"
  echo
  echo "Date: $DATE, host \`$HOST\`"
  if [ "$POVRAY_ONLY" -eq 1 ]; then
    echo
    echo "**POV-Ray half only (\`--povray-only\`): whitted was not built or run.**"
  fi
  echo
  echo "## Machine and versions"
  echo
  echo "- CPU: $CPU_MODEL; $CPU_COUNT logical CPUs ($CORES_PER_SOCKET cores per socket, $THREADS_PER_CORE thread(s) per core)"
  echo "- Kernel: $KERNEL"
  echo "- POV-Ray: $POV_VERSION (Debian package \`povray\`)"
  echo "- rustc: $RUSTC_VERSION"
  echo "- whitted commit: $GIT_COMMIT"
  echo "- Timing: $TIMER; whole-process wall clock"
  echo "- Load average (1, 5, 15 min) before the runs: $LOAD_START; after: $LOAD_END"
  echo "  (the runs themselves raise it; well above 1 before them means other work shared the CPUs)"
  echo
  echo "## Results"
  echo
  echo "Scene: \`$SCENE_TOML\` / \`$SCENE_POV\`; 1 sample per pixel, depth $DEPTH"
  echo "(POV-Ray max_trace_level 6, max level reached: ${P_MAXLEVEL:-n/a}), two point lights."
  echo
  echo "| renderer | threads | median wall (s) | median render-only (s) | rays | Mrays/s (wall) | Mrays/s (render-only) |"
  echo "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"
  for T in $THREAD_LIST; do
    for r in whitted pov; do
      [ "$r" = whitted ] && [ "$POVRAY_ONLY" -eq 1 ] && continue
      name=$r; [ "$r" = pov ] && name="POV-Ray 3.7"
      echo "| $name | $T | $(fmt_s "${WALL[$r,$T]}") | $(fmt_s "${RENDER[$r,$T]}") | ${RAYS[$r,$T]} | $(mrays "${RAYS[$r,$T]}" "${WALL[$r,$T]}") | $(mrays "${RAYS[$r,$T]}" "${RENDER[$r,$T]}") |"
    done
  done
  echo
  if [ "$POVRAY_ONLY" -eq 0 ]; then
    echo "Speed-up of whitted over POV-Ray (time ratio POV-Ray / whitted), target ${TARGET}x:"
    echo
    echo "| threads | wall ratio | verdict (wall) | render-only ratio | verdict (render-only) |"
    echo "| ---: | ---: | --- | ---: | --- |"
    for T in $THREAD_LIST; do
      rw=$(ratio "${WALL[pov,$T]}" "${WALL[whitted,$T]}")
      rr=$(ratio "${RENDER[pov,$T]}" "${RENDER[whitted,$T]}")
      echo "| $T | $rw | $(verdict "$rw") | $rr | $(verdict "$rr") |"
    done
    echo
    echo "The target is judged on the wall ratio (whole processes, as the issue asks)."
    echo "The render-only ratio leaves out each renderer's start-up, parsing and image"
    echo "writing, in particular POV-Ray's fixed per-process cost (see notes), so it is"
    echo "the fairer comparison of the two tracers and the harder one to pass."
    echo
  fi
  echo "## Notes"
  echo
  echo "- Wall times are whole processes: for POV-Ray they include start-up, parsing"
  echo "  (median Parse Time $(fmt_s "${PARSE[pov,$first_T]:-n/a}") s at $first_T thread(s)), bounding, tracing and"
  echo "  PNG writing. POV-Ray 3.7 also has a fixed per-process cost that does not"
  echo "  depend on the image: a 1x1 render with the same options takes"
  echo "  **$(fmt_s "$POV_FIXED") s** wall on this machine, mostly idle waiting between its front"
  echo "  end and back end. It is part of POV-Ray's wall time above."
  echo "- POV-Ray render-only time is its own \`Trace Time\` line (median over the runs);"
  echo "  whitted's is the time on its closing \`rendered WxH in T s\` line."
  echo "- POV-Ray rays = \`Rays\` + \`Shadow Ray Tests\` from its render statistics."
  echo "  \`Rays\` ($P_RAYS at $first_T thread(s)) counts every ray handed to its tracer: camera"
  echo "  rays (\`Pixels\` $P_PIXELS) + \`Reflected Rays\` ($P_REFL) + \`Refracted Rays\` ($P_REFR)"
  echo "  + \`Transmitted Rays\` (${P_TRANS:-0}); it includes the $P_SAVED rays \`Saved\` by"
  echo "  adc_bailout and those refused at max_trace_level, which are counted before"
  echo "  being dropped. \`Shadow Ray Tests\` = $P_SHADOW."
  if [ "$POVRAY_ONLY" -eq 0 ]; then
    wb="$(whitted_breakdown "$OUT/whitted-${first_T}t.log")"
    echo "- whitted rays = the sum of the counters on its closing summary line"
    echo "  (${wb:-no breakdown printed}); n/a if the line is missing."
  fi
  echo "- Mrays/s (wall) divides the rays by the whole-process wall time, Mrays/s"
  echo "  (render-only) by the render-only time. Ray counts differ between the two"
  echo "  renderers (different bailout and shadow bookkeeping), so compare times first."
  echo "- Images and logs of this run: \`$OUT\`."
  echo
  echo "## Commands"
  echo
  echo '```sh'
  echo "benches/whitted_vs_povray.sh$([ "$POVRAY_ONLY" -eq 1 ] && echo ' --povray-only')$([ "$RUNS" != 5 ] && echo " --runs $RUNS")"
  if [ "$POVRAY_ONLY" -eq 0 ] && [ "$BUILD" -eq 1 ]; then echo "cargo build --release -p whitted-cli"; fi
  for c in "${POV_CMDS[@]}"; do echo "$c"; done
  if [ "$POVRAY_ONLY" -eq 0 ]; then for c in "${WHITTED_CMDS[@]}"; do echo "$c"; done; fi
  echo '```'
}

REPORT="$(report)"
echo
printf '%s\n' "$REPORT"

if [ "$RECORD" -eq 1 ]; then
  mkdir -p benches/results
  suffix=""; [ "$POVRAY_ONLY" -eq 1 ] && suffix="-povray-only"
  dest="benches/results/${DATE}-${HOST}-whitted-vs-povray${suffix}.md"
  printf '%s\n' "$REPORT" >"$dest"
  log "recorded in $dest"
fi
