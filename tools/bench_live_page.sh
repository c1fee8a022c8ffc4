#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Benchmark of plumbd's live page (issue 14), printing one table: the first render of the page
# in headless Chromium (navigation start -> the status painted, from the page's own
# performance.now(), and the wall time of a `chromium --dump-dom`), and plumbd's CPU use
# (utime + stime from /proc/<pid>/stat, % of one core) over a window without any client and
# over the same window with the page open in headless Chromium (polling /api/status at 1 Hz).
# plumbd runs the embedded default config (role all, the synthetic 8-camera room at 1280x1024,
# the tracker, collecting without end) with prerender_frames so that the renderer's CPU does not
# drown the difference; in a private network namespace (LCM over loopback multicast).
#   PLUMB_BUILD_DIR  build folder (default: build/)   BENCH_SECONDS  each window (default 30)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_BUILD_DIR:-$root/build}"
seconds="${BENCH_SECONDS:-30}"
work="$(mktemp -d /tmp/plumb_bench_live.XXXXXX)"
trap 'rm -rf "$work"' EXIT

cat >"$work/run.sh" <<EOS
set -euo pipefail
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
"$build/daemon/plumbd" --config default --state-dir "$work/state" \\
    --set collection.instants_per_camera=10000000 --set collection.max_instants=10000000 \\
    --set backends.synthetic.prerender_frames=60 --set http.port=8470 \\
    --set security.control_socket=none >"$work/plumbd.log" 2>&1 &
pid=\$!
trap 'kill -TERM \$pid 2>/dev/null || true; wait \$pid 2>/dev/null || true' EXIT
for _ in \$(seq 100); do
  grep -q "live page at" "$work/plumbd.log" && break
  sleep 0.1
done
sleep 5  # Warm-up: the cameras' first (rendered) loop.
ticks=\$(getconf CLK_TCK)
cpu() { awk '{print \$14 + \$15}' /proc/\$pid/stat; }
measure() {
  local a b
  a=\$(cpu); sleep "$seconds"; b=\$(cpu)
  awk -v a="\$a" -v b="\$b" -v t="\$ticks" -v s="$seconds" 'BEGIN {printf "%.1f", 100 * (b - a) / t / s}'
}
chromium_flags=(--headless --no-sandbox --disable-gpu --user-data-dir="$work/chromium")
start=\$(date +%s.%N)
chromium "\${chromium_flags[@]}" --dump-dom http://127.0.0.1:8470/ >"$work/dom.html" 2>/dev/null
end=\$(date +%s.%N)
render_ms=\$(grep -o 'data-first-render-ms="[0-9.]*"' "$work/dom.html" | grep -o '[0-9.]*' || echo "?")
dump_s=\$(awk -v a="\$start" -v b="\$end" 'BEGIN {printf "%.2f", b - a}')
idle=\$(measure)
chromium "\${chromium_flags[@]}" --remote-debugging-port=9333 http://127.0.0.1:8470/ \\
    >/dev/null 2>&1 &
browser=\$!
sleep 3
open=\$(measure)
kill \$browser 2>/dev/null || true
wait \$browser 2>/dev/null || true
printf "| %-46s | %10s |\n" "measure" "value"
printf "|%s|%s|\n" "------------------------------------------------" "------------"
printf "| %-46s | %10s |\n" "first render of the status (page's clock), ms" "\$render_ms"
printf "| %-46s | %10s |\n" "chromium --dump-dom wall time, s" "\$dump_s"
printf "| %-46s | %10s |\n" "plumbd CPU, no client, % of a core" "\$idle"
printf "| %-46s | %10s |\n" "plumbd CPU, page open, % of a core" "\$open"
awk -v a="\$idle" -v b="\$open" 'BEGIN {printf "| %-46s | %10.1f |\n", "difference, % of a core", b - a}'
EOS
if [[ $(id -u) -eq 0 ]]; then
  unshare -n bash "$work/run.sh"
else
  unshare -rn bash "$work/run.sh"
fi
