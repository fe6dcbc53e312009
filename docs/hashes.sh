#!/usr/bin/env bash
# SHA-256 of the intro's images and soundtrack, one line each: frames at many
# moments and sizes, squares 1 and 8, the per-pixel reference, quality rungs,
# every instruction set this CPU has, 1 and N threads, the 64 KiB build's
# `--frame`, and `render --audio`. A change that should not alter the output
# (a refactoring) must leave every line the same:
#
#     docs/hashes.sh > before.txt; ...; docs/hashes.sh > after.txt; diff before.txt after.txt
#
# docs/hashes.txt is the list at d539120 (before the frame step, the sound
# writer and the time reader were shared by both builds); its isa_frame
# lines, for which the example did not exist yet, each equal the `render`
# line of the same moment, as they must.
#
# Builds nothing; takes the binaries from RAYTRO, RAYTRO_64K and ISA_FRAME
# (defaults: target/release/raytro, target/dist/raytro-64k,
# target/release/examples/isa_frame; `cargo build --release --bin raytro
# --example isa_frame` and `cargo xtask dist` make them).
set -euo pipefail
cd "$(dirname "$0")/.."
raytro=${RAYTRO:-target/release/raytro}
raytro_64k=${RAYTRO_64K:-target/dist/raytro-64k}
isa_frame=${ISA_FRAME:-target/release/examples/isa_frame}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

hash() { sha256sum "$1" | cut -c1-64; }
# One `raytro render` frame: its label, then the render flags.
frame() {
  local label=$1; shift
  "$raytro" render "$@" --out "$tmp/f.png"
  echo "$(hash "$tmp/f.png")  render $label"
}

moments=(0 1.5 3 8.5 16 20 25 31.7 40 47.5 55 60.05 67 75 82 89 95.9)
for t in "${moments[@]}"; do frame "--time $t --size 640x360" --time "$t" --size 640x360; done
for t in 3 31.7 47.5 60.05 75 89; do frame "--time $t --size 1280x720" --time "$t" --size 1280x720; done
for t in 8.5 40 67 95.9; do frame "--time $t --size 333x197" --time "$t" --size 333x197; done
for t in 20 47.5; do
  for square in 1 8; do frame "--time $t --size 320x180 --square $square" --time "$t" --size 320x180 --square "$square"; done
  frame "--time $t --size 320x180 --reference" --time "$t" --size 320x180 --reference
  frame "--time $t --size 320x180 --rule thesis" --time "$t" --size 320x180 --rule thesis
  for q in 3 9; do frame "--time $t --size 640x360 --quality $q" --time "$t" --size 640x360 --quality "$q"; done
done
for n in 1 2 3; do frame "--time 47.5 --size 640x360 --threads $n" --time 47.5 --size 640x360 --threads "$n"; done
"$raytro" render --from 30 --to 30.2 --rate 10 --size 320x180 --out "$tmp/range"
for f in "$tmp"/range/*.png; do echo "$(hash "$f")  render --from 30 --to 30.2 --rate 10 --size 320x180: $(basename "$f")"; done

# Each instruction set's PNG must be the one `raytro render` (the fastest
# set) writes of the same moment above.
for isa in portable sse2 avx2 avx512; do
  for spec in "25 640x360" "47.5 640x360" "60.05 640x360"; do
    set -- $spec
    if [ ! -x "$isa_frame" ]; then
      echo "(no $isa_frame)  isa_frame $isa --time $1 --size $2"
    elif "$isa_frame" "$isa" "$1" "$2" "$tmp/isa.png" 2>/dev/null; then
      echo "$(hash "$tmp/isa.png")  isa_frame $isa --time $1 --size $2"
    else
      echo "(no $isa on this CPU)  isa_frame $isa --time $1 --size $2"
    fi
  done
  if [ -x "$isa_frame" ] && "$isa_frame" "$isa" 47.5 640x360 "$tmp/isa.png" 9 2>/dev/null; then
    echo "$(hash "$tmp/isa.png")  isa_frame $isa --time 47.5 --size 640x360 --quality 9"
  fi
done

for spec in "3 640x360" "25 480x270" "47.5 333x77" "60.05 320x180" "61 640x360" "89 1280x720"; do
  set -- $spec
  env -u DISPLAY "$raytro_64k" --frame "$1" "$2" > "$tmp/64k.ppm"
  echo "$(hash "$tmp/64k.ppm")  raytro-64k --frame $1 $2"
done

"$raytro" render --audio "$tmp/intro.wav"
echo "$(hash "$tmp/intro.wav")  render --audio"
