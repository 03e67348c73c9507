#!/usr/bin/env bash
# Regenerates the README gallery, docs/gallery/*.png, from the example scenes in scenes/.
#   bash scripts/gallery.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p whitted-cli
w="${CARGO_TARGET_DIR:-target}/release/whitted"
out=docs/gallery
mkdir -p "$out"
$w render scenes/whitted_1980.toml          -o $out/whitted_1980.png --size 640x360
for d in 0 1 2 3; do
  $w render scenes/depth_sweep.toml         -o $out/depth$d.png --size 320x240 --max-depth $d
done
$w render scenes/ior_comparison.toml        -o $out/ior_comparison.png --size 800x300
for f in none schlick exact; do
  $w render scenes/fresnel.toml             -o $out/fresnel_$f.png --size 320x180 --fresnel $f
done
$w render scenes/nested_dielectrics.toml    -o $out/nested_dielectrics.png --size 640x320
$w render scenes/total_internal_reflection.toml -o $out/total_internal_reflection.png --size 480x360
$w render scenes/whitted_1980.toml          -o $out/whitted_1980_rays.png --size 640x360 --aov rays
