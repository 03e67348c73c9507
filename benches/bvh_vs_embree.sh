#!/usr/bin/env bash
# benches/bvh_vs_embree.sh: whitted's BVH against Embree 3 on the same rays, in the
# same run, on the same machine; then the glass dragon's rays by kind, as the
# full integrator traces them, against Embree on the same rays.
#
# 1. crates/whitted-core/examples/bvh_bench.rs generates a deterministic height
#    field of 1,000,000 triangles, 1920x1080 primary rays from a pinhole camera,
#    and one shadow ray per primary hit towards a point light (made by the
#    renderer's own spawn_ray_to). It times whitted's BVH build, closest-hit
#    traversal of the primary rays and any-hit traversal of the shadow rays, and
#    writes the mesh and both ray sets to binary files.
# 2. benches/embree/bvh_embree.c (built with gcc against libembree-dev, which
#    this script installs with apt-get when it is missing) reads those files and
#    times Embree's high-quality and default builds, rtcIntersect1/rtcOccluded1
#    and 16-ray packets rtcIntersect16/rtcOccluded16 on exactly the same rays;
#    benches/embree/sah_embree.c builds Embree's SAH builder's tree over the same
#    triangles (rtcBuildBVH, whitted's constraints) and reports its SAH cost under
#    whitted's cost model, which Embree's scenes do not expose.
# 3. crates/whitted-scene/examples/rays_by_kind.rs renders scenes/dragon_glass.toml
#    (202,520 triangles, glass, depth 5) with its ray log on, times the render and
#    each kind of ray (camera, shadow, reflection, refraction) traced alone, and
#    writes the scene's triangles and each kind's rays; the Embree harness
#    (--kinds) traces the same rays kind by kind.
#
# Each measurement is the best of --repeat runs within a process and of --rounds
# rounds, which alternate whitted and Embree so that load from other work on the
# machine falls on both alike. Both programs print the hit
# and occlusion counts, which must agree up to rays through shared edges
# (whitted's test is watertight; Embree's default one is not).
#
# This is a benchmark, not a test: it fails only when something cannot be
# built, installed or run.
#
# Usage: benches/bvh_vs_embree.sh [options]
#   --repeat N        runs per measurement in one process (default 3)
#   --rounds N        alternating rounds of whitted then Embree (default 3)
#   --threads "1 2"   thread counts (default "1 2")
#   --no-dragon       skip the glass dragon's rays by kind
#   --no-record       print only; write nothing under benches/results/
#   --out DIR         where the ray files, binaries and logs go (default: mktemp)
#   -h, --help        this text
set -euo pipefail

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; }

REPEAT=3
ROUNDS=3
THREAD_LIST="1 2"
RECORD=1
DRAGON=1
OUT=""
while [ $# -gt 0 ]; do
  case "$1" in
    --repeat) REPEAT="$2"; shift ;;
    --rounds) ROUNDS="$2"; shift ;;
    --threads) THREAD_LIST="$2"; shift ;;
    --no-dragon) DRAGON=0 ;;
    --no-record) RECORD=0 ;;
    --out) OUT="$2"; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "unknown option: $1 (try --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$REPEAT" in ''|*[!0-9]*|0) echo "--repeat needs a positive integer" >&2; exit 2 ;; esac
case "$ROUNDS" in ''|*[!0-9]*|0) echo "--rounds needs a positive integer" >&2; exit 2 ;; esac

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OUT="${OUT:-$(mktemp -d /tmp/bvh-vs-embree.XXXXXX)}"
mkdir -p "$OUT"

if [ ! -f /usr/include/embree3/rtcore.h ]; then
  echo "installing libembree-dev (Embree 3) ..." >&2
  if [ "$(id -u)" = 0 ]; then apt-get install -y libembree-dev >&2
  else sudo apt-get install -y libembree-dev >&2; fi
fi

echo "building whitted's bench (release) ..." >&2
cargo build --release -q -p whitted-core --example bvh_bench
# Cargo puts binaries under CARGO_TARGET_DIR when it is set, not under ./target.
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
WHITTED_BENCH="$TARGET_DIR/release/examples/bvh_bench"
echo "building the Embree harness ..." >&2
gcc -O3 -march=native -fopenmp -Wall -Wextra benches/embree/bvh_embree.c -lembree3 -lm \
  -o "$OUT/bvh_embree"
gcc -O3 -march=native -Wall -Wextra benches/embree/sah_embree.c -lembree3 -lm -o "$OUT/sah_embree"

LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
THREADS_CSV="$(echo "$THREAD_LIST" | tr ' ' ',')"
echo "whitted: $WHITTED_BENCH --threads $THREADS_CSV --repeat $REPEAT --out $OUT" >&2
: > "$OUT/whitted.txt"
: > "$OUT/embree.txt"
for round in $(seq "$ROUNDS"); do
  echo "round $round of $ROUNDS" >&2
  # The first round writes the ray files the Embree harness reads; they are the same every time.
  if [ "$round" = 1 ]; then
    "$WHITTED_BENCH" --threads "$THREADS_CSV" --repeat "$REPEAT" --out "$OUT" | tee -a "$OUT/whitted.txt"
  else
    "$WHITTED_BENCH" --threads "$THREADS_CSV" --repeat "$REPEAT" | tee -a "$OUT/whitted.txt"
  fi
  for t in $THREAD_LIST; do
    "$OUT/bvh_embree" "$OUT" "$t" "$REPEAT" | tee -a "$OUT/embree.txt"
  done
done

# The SAH cost of Embree's builder's tree under whitted's cost model (rtcBuildBVH with whitted's
# constraints, at medium and high quality): a property of the tree, so measured once.
MAX_THREADS="$(echo "$THREAD_LIST" | tr ' ' '\n' | sort -n | tail -1)"
# whitted's leaf block on this CPU (8 with AVX2, 4 without), which Embree's builder is given too.
LEAF_BLOCK="$(head -1 "$OUT/whitted.txt" | tr ' ' '\n' | sed -n 's/^leaf_block=//p')"
"$OUT/sah_embree" "$OUT" "$MAX_THREADS" 1 "$LEAF_BLOCK" | tee "$OUT/embree_sah.txt"

# key=value lookup in a line: val "line" key
val() { echo "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
# The best value of key over all rounds for a thread count: best FILE THREADS KEY max|min
best() {
  grep " threads=$2 " "$1" | tr ' ' '\n' | sed -n "s/^$3=//p" |
    awk -v mode="$4" 'NR == 1 || (mode == "max" ? $1 > b : $1 < b) { b = $1 } END { print b }'
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "n/a" }'; }

KIND_TABLE=""
if [ "$DRAGON" = 1 ]; then
  echo "building the ray-kind bench (release) ..." >&2
  cargo build --release -q -p whitted-scene --example rays_by_kind
  KINDS_BENCH="$TARGET_DIR/release/examples/rays_by_kind"
  mkdir -p "$OUT/dragon"
  : > "$OUT/whitted_kinds.txt"
  : > "$OUT/embree_kinds.txt"
  for round in $(seq "$ROUNDS"); do
    echo "dragon round $round of $ROUNDS" >&2
    if [ "$round" = 1 ]; then out=(--out "$OUT/dragon"); else out=(); fi
    "$KINDS_BENCH" scenes/dragon_glass.toml --threads "$THREADS_CSV" --repeat "$REPEAT" "${out[@]}" |
      tee -a "$OUT/whitted_kinds.txt"
    for t in $THREAD_LIST; do
      "$OUT/bvh_embree" --kinds "$OUT/dragon" "$t" "$REPEAT" | tee -a "$OUT/embree_kinds.txt"
    done
  done
  W="$OUT/whitted_kinds.txt"; E="$OUT/embree_kinds.txt"
  KIND_TABLE="| threads | rays | count | whitted hits | Embree hits | whitted Mrays/s | Embree Mrays/s | ratio | Embree robust Mrays/s | ratio to robust |
|---|---|---|---|---|---|---|---|---|---|
"
  for t in $THREAD_LIST; do
    for k in camera shadow reflection refraction all; do
      case "$k" in shadow) h=occluded ;; all) h="" ;; *) h=hits ;; esac
      n="$(best "$W" "$t" "${k}_rays" max)"
      if [ -n "$h" ]; then
        wh="$(best "$W" "$t" "${k}_$h" max)"; eh="$(best "$E" "$t" "${k}_$h" max)"
      else
        wh="-"; eh="-"
      fi
      wm="$(best "$W" "$t" "${k}_mrays" max)"; emr="$(best "$E" "$t" "${k}_mrays" max)"
      er="$(best "$E" "$t" "robust_${k}_mrays" max)"
      KIND_TABLE="$KIND_TABLE| $t | $k | $n | $wh | $eh | $wm | $emr | $(ratio "$wm" "$emr") | $er | $(ratio "$wm" "$er") |"$'\n'
    done
  done
  KIND_TABLE="$KIND_TABLE
The integrator's own rate, whitted rendering the image (shading included), best of the same runs: $(for t in $THREAD_LIST; do echo -n "$(best "$W" "$t" render_mrays max) Mrays/s at $t thread(s); "; done)against the traversal alone (the row \`all\`, all the rays traced kind by kind): the rest of the render's time is shading, sampling and the film."
fi
LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg)"

TABLE="| threads | whitted build s | Embree high / medium build s | build ratio (whitted / Embree high) | whitted primary Mrays/s, 1 / 8 | Embree 1 / 16 | ratio, 1 to 1 / 8 to 16 | whitted shadow Mrays/s, 1 / 8 | Embree 1 / 16 | ratio, 1 to 1 / 8 to 16 |
|---|---|---|---|---|---|---|---|---|---|
"
for t in $THREAD_LIST; do
  W="$OUT/whitted.txt"; E="$OUT/embree.txt"
  wb="$(best "$W" "$t" build_s min)"; eh="$(best "$E" "$t" build_high_s min)"; em="$(best "$E" "$t" build_medium_s min)"
  wp="$(best "$W" "$t" primary_mrays max)"; wp8="$(best "$W" "$t" primary8_mrays max)"
  e1="$(best "$E" "$t" primary1_mrays max)"; e16="$(best "$E" "$t" primary16_mrays max)"
  ws="$(best "$W" "$t" shadow_mrays max)"; ws8="$(best "$W" "$t" shadow8_mrays max)"
  s1="$(best "$E" "$t" shadow1_mrays max)"; s16="$(best "$E" "$t" shadow16_mrays max)"
  TABLE="$TABLE| $t | $wb | $eh / $em | $(ratio "$wb" "$eh") | $wp / $wp8 | $e1 / $e16 | $(ratio "$wp" "$e1") / $(ratio "$wp8" "$e16") | $ws / $ws8 | $s1 / $s16 | $(ratio "$ws" "$s1") / $(ratio "$ws8" "$s16") |
"
done
# A table of primary and shadow rays per second, whitted's single rays and 8-ray packets against
# Embree's single rays and 16-ray packets:
#   rays_table UNIT EMBREE_NAME WHITTED_KEY_INFIX EMBREE_KEY_PREFIX EMBREE_KEY_INFIX
# (whitted's keys are primary<infix>_mrays and primary8<infix>_mrays, Embree's
# <prefix>primary1<infix>_mrays and <prefix>primary16<infix>_mrays).
rays_table() {
  local unit="$1" name="$2" wi="$3" ep="$4" ei="$5"
  echo "| threads | whitted primary $unit, 1 / 8 | $name 1 / 16 | ratio, 1 to 1 / 8 to 16 | whitted shadow $unit, 1 / 8 | $name 1 / 16 | ratio, 1 to 1 / 8 to 16 |"
  echo "|---|---|---|---|---|---|---|"
  local t k w w8 e1 e16 row
  for t in $THREAD_LIST; do
    row="| $t |"
    for k in primary shadow; do
      w="$(best "$OUT/whitted.txt" "$t" "${k}${wi}_mrays" max)"
      w8="$(best "$OUT/whitted.txt" "$t" "${k}8${wi}_mrays" max)"
      e1="$(best "$OUT/embree.txt" "$t" "${ep}${k}1${ei}_mrays" max)"
      e16="$(best "$OUT/embree.txt" "$t" "${ep}${k}16${ei}_mrays" max)"
      row="$row $w / $w8 | $e1 / $e16 | $(ratio "$w" "$e1") / $(ratio "$w8" "$e16") |"
    done
    echo "$row"
  done
}
CPU_TABLE="$(rays_table "Mrays per CPU-s" Embree _cpu "" _cpu)
"
ROBUST_TABLE="$(rays_table Mrays/s "Embree robust" "" robust_ "")
"
w1="$(head -1 "$OUT/whitted.txt")"; e1l="$(head -1 "$OUT/embree.txt")"
MEM="| | bytes per triangle |
|---|---|
| whitted BVH of the mesh (nodes, leaf face numbers, leaf-ordered vertex offsets) | $(val "$w1" bvh_bytes_per_tri) |
| whitted mesh (positions + index triples) | $(val "$w1" mesh_bytes_per_tri) |
| whitted \`Primitive\` array (the mesh is one primitive) | $(val "$w1" prim_bytes_per_tri) |
| whitted, everything above | $(val "$w1" total_bytes_per_tri) |
| Embree, everything it allocates for the high-quality scene incl. its vertex and index buffers | $(val "$e1l" bytes_per_tri) |
"
COUNTS="whitted: $(val "$w1" primary_hits) of $(val "$w1" primary_rays) primary rays hit (packets $(val "$w1" primary8_hits)), $(val "$w1" shadow_occluded) of $(val "$w1" shadow_rays) shadow rays occluded (packets $(val "$w1" shadow8_occluded)); Embree: $(val "$e1l" primary_hits) hit (packets $(val "$e1l" primary_hits16)), $(val "$e1l" shadow_occluded) occluded (packets $(val "$e1l" shadow_occluded16))."
es="$(cat "$OUT/embree_sah.txt")"
TREE="whitted's tree: $(val "$w1" nodes) inner nodes, $(val "$w1" leaves) leaves, depth $(val "$w1" depth), SAH cost $(val "$w1" sah_cost) (whitted's own cost model, C_trav = C_isect = 1, a leaf costing one test per block of $LEAF_BLOCK triangles, at most one block per leaf).

Embree does not expose a scene's tree; its SAH builder's, through the builder API (\`rtcBuildBVH\`, benches/embree/sah_embree.c) with whitted's constraints (8 children, leaves of at most one block of $LEAF_BLOCK triangles, SAH block size $LEAF_BLOCK, both costs 1), costs under the same model: $(val "$es" medium_sah_cost) at medium quality ($(val "$es" medium_inner) inner nodes, $(val "$es" medium_leaves) leaves, built in $(val "$es" medium_build_s) s on $MAX_THREADS thread(s)) and $(val "$es" high_sah_cost) at high quality with spatial splits ($(val "$es" high_refs) triangle references, $(val "$es" high_inner) inner nodes, $(val "$es" high_leaves) leaves, $(val "$es" high_build_s) s with the harness's scalar clipping callback). Lower is a cheaper tree: $(ratio "$(val "$w1" sah_cost)" "$(val "$es" medium_sah_cost)") of Embree's medium-quality cost."

REPORT="# whitted BVH vs Embree 3: 1M-triangle height field, 1920x1080

Date: $(date -u +%Y-%m-%dT%H:%MZ). Host: $(hostname). Load average before / after: $LOAD_BEFORE / $LOAD_AFTER (other work on the machine depresses and scatters the figures; the rounds alternate the two programs so both meet it).

## Rays per second and build time (best of $REPEAT runs × $ROUNDS alternating rounds)

$TABLE
Ratios above 1 mean whitted is faster (for build: below 1 means whitted builds faster). Each program traces the same rays one at a time and in packets of consecutive rays: whitted's \`Geometry::intersect\`/\`occluded\` and \`intersect_packet\`/\`occluded_packet\` (eight rays, one per lane of AVX2's 256-bit vectors), Embree's \`rtcIntersect1\`/\`rtcOccluded1\` and \`rtcIntersect16\`/\`rtcOccluded16\`. The first ratio compares single rays, the second packets.

## Rays per CPU-second (best of the same runs)

The same runs divided by the CPU time the process used (all its threads) instead of the wall time; steadier when other work shares the cores, since time spent waiting for a core is not counted. whitted reads it from \`/proc/self/stat\` (10 ms resolution), the harness from \`CLOCK_PROCESS_CPUTIME_ID\`.

$CPU_TABLE
$COUNTS

## Against Embree's watertight mode (same runs)

whitted's triangle test is always watertight (Woop, Benthin and Wald's, with pbrt-v4's conservative error bounds); Embree's is only with \`RTC_SCENE_FLAG_ROBUST\`: by default a ray through a shared edge or vertex can miss both triangles (compare the hit counts). The targets are stated against Embree's default, in the tables above; this is the like-for-like comparison, with the rays per wall-clock second, in a second high-quality scene built with the flag. Embree robust: $(val "$e1l" robust_primary_hits) primary rays hit, $(val "$e1l" robust_shadow_occluded) shadow rays occluded.

$ROBUST_TABLE
$TREE

## Memory

$MEM
## Glass dragon, the full Whitted integrator's rays by kind (scenes/dragon_glass.toml, depth 5)

whitted renders the scene once with its ray log on (\`trace_ray_log\`: every ray exactly as traced), then each program traces each kind's rays alone, shadow rays for any hit (\`Geometry::occluded\`, \`rtcOccluded1\`), the others for the closest (\`Geometry::intersect\`, \`rtcIntersect1\`); Embree gets the scene's triangles in world space and the floor plane as a square twice as wide as the farthest hit on it. One ray at a time: secondary rays do not travel in coherent packets.

$KIND_TABLE
## Machine and versions

\`\`\`
$(lscpu | sed -n '1,/^L3/p')
$(rustc --version) / $(cargo --version)
$(gcc --version | head -1)
Embree: $(dpkg-query -W -f='${Package} ${Version}' libembree-dev 2>/dev/null || echo unknown)
\`\`\`

## Commands

\`\`\`
benches/bvh_vs_embree.sh --repeat $REPEAT --rounds $ROUNDS --threads \"$THREAD_LIST\"
\${CARGO_TARGET_DIR:-target}/release/examples/bvh_bench --threads $THREADS_CSV --repeat $REPEAT --out DIR
DIR/bvh_embree DIR THREADS $REPEAT   # gcc -O3 -march=native -fopenmp benches/embree/bvh_embree.c -lembree3
\${CARGO_TARGET_DIR:-target}/release/examples/rays_by_kind scenes/dragon_glass.toml --threads $THREADS_CSV --repeat $REPEAT --out DIR/dragon
DIR/bvh_embree --kinds DIR/dragon THREADS $REPEAT
DIR/sah_embree DIR $MAX_THREADS 1 $LEAF_BLOCK   # gcc -O3 -march=native benches/embree/sah_embree.c -lembree3 -lm
\`\`\`
"
echo "$REPORT"
if [ "$RECORD" = 1 ]; then
  mkdir -p benches/results
  F="benches/results/$(date -u +%Y-%m-%d)-$(hostname)-bvh-vs-embree.md"
  # A second run on the same day gets -2, -3, ... rather than overwriting the first record.
  n=2
  while [ -e "$F" ]; do
    F="benches/results/$(date -u +%Y-%m-%d)-$(hostname)-bvh-vs-embree-$n.md"
    n=$((n + 1))
  done
  echo "$REPORT" > "$F"
  echo "recorded $F" >&2
fi
