#!/usr/bin/env bash
# Soak check: plays `raytro --loop` for MINUTES minutes and samples its
# resident memory (VmRSS) every INTERVAL seconds, then prints the samples
# after the warm-up and whether they stay within 1% of the first.
#
#   docs/soak.sh [MINUTES] [INTERVAL] [-- RAYTRO_ARGS...]
#
# Defaults: 30 minutes, 30-s samples, `--loop --size 640x360`. RAYTRO picks
# the binary [target/release/raytro]. Without DISPLAY it starts its own Xvfb
# (24 bits) and openbox. The first minute is warm-up (caches, thread stacks,
# the window's buffers) and is not judged. Exit status 0 when flat, 1 when not.
set -euo pipefail

minutes=${1:-30}
interval=${2:-30}
shift $(( $# < 2 ? $# : 2 ))
[ "${1:-}" = "--" ] && shift
args=("$@")
[ ${#args[@]} -gt 0 ] || args=(--loop --size 640x360)
raytro=${RAYTRO:-target/release/raytro}
[ -x "$raytro" ] || { echo "soak: $raytro is not built (cargo build --release)" >&2; exit 1; }

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT

if [ -z "${DISPLAY:-}" ]; then
  fd=$(mktemp)
  Xvfb -displayfd 3 -screen 0 1280x720x24 -nolisten tcp 3>"$fd" >/dev/null 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do [ -s "$fd" ] && break; sleep 0.1; done
  export DISPLAY=":$(tr -d '\n' <"$fd")"
  rm -f "$fd"
  openbox --sm-disable >/dev/null 2>&1 &
  pids+=($!)
  sleep 1
fi

"$raytro" "${args[@]}" &
app=$!
pids+=("$app")
rss() { awk '/^VmRSS:/ { print $2 }' "/proc/$app/status" 2>/dev/null; }

echo "soak: $raytro ${args[*]} on $DISPLAY for $minutes min, VmRSS every $interval s"
sleep 60
first=$(rss)
[ -n "$first" ] || { echo "soak: raytro exited during warm-up" >&2; exit 1; }
low=$first high=$first samples=()
end=$(( $(date +%s) + minutes * 60 ))
elapsed=0
echo "  $elapsed s: $first KB"
while [ "$(date +%s)" -lt "$end" ]; do
  sleep "$interval"
  elapsed=$(( elapsed + interval ))
  now=$(rss)
  [ -n "$now" ] || { echo "soak: raytro exited after $elapsed s" >&2; exit 1; }
  echo "  $elapsed s: $now KB"
  (( now < low )) && low=$now
  (( now > high )) && high=$now
done
spread=$(awk -v l="$low" -v h="$high" -v f="$first" 'BEGIN { printf "%.2f", 100 * (h - l) / f }')
echo "soak: first $first KB, last $now KB, min $low KB, max $high KB: spread $spread% of the first"
awk -v s="$spread" 'BEGIN { exit !(s <= 1.0) }' && echo "soak: flat within 1%" || { echo "soak: NOT flat within 1%"; exit 1; }
