#!/usr/bin/env bash
# What the live view costs: the same small run (PushBot, 6 conditions, 2 local agents) with and
# without `--foxglove`, the view watched the whole time by a Foxglove WebSocket client subscribed
# to every channel (tests/python/foxglove_live.py), alternating, REPEATS times each. Prints each
# run's wall time (`wall_s` of run-summary.json) and the mean ratio. Needs the release binaries
# (cargo build --release) and target/python (scripts/check.sh makes it).
set -euo pipefail
cd "$(dirname "$0")/.."
REPEATS=${REPEATS:-3}
CONDITIONS=${CONDITIONS:-walking-0-45,walking-45-90,jogging-0-60,jogging-45-30,walking-0-90,jogging-45-0}
MAX_EVALS=${MAX_EVALS:-120}
PY=${PUSHOFF_PYTHON:-target/python/bin/python3}
BIN=target/release
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
$BIN/pushoff-agent --help >/dev/null
cp sim-agents/skills/default.json "$work/skills.json"
free_port() { "$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
one() {
  local live=$1 out="$work/out-$2" port view args
  port=$(free_port)
  args=(run --listen "tcp/127.0.0.1:$port" --local-agents 2 --exit-when-done --robots pushbot
        --conditions "$CONDITIONS" --max-evals "$MAX_EVALS"
        --skills "$work/skills.json" --out "$out")
  if [ "$live" = yes ]; then
    view=$(free_port)
    $BIN/pushoff-server "${args[@]}" --foxglove "127.0.0.1:$view" > "$work/log-$2" 2>&1 &
    local server=$!
    for _ in $(seq 100); do grep -q "live view on" "$work/log-$2" && break; sleep 0.1; done
    "$PY" tests/python/foxglove_live.py "ws://127.0.0.1:$view" 600 /never > "$work/seen-$2" 2>/dev/null &
    local watcher=$!
    wait $server
    kill $watcher 2>/dev/null || true
  else
    $BIN/pushoff-server "${args[@]}" > "$work/log-$2" 2>&1
  fi
  "$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["wall_s"])' "$out/run-summary.json"
}
off=(); on=()
for k in $(seq "$REPEATS"); do
  off+=("$(one no "off$k")")
  on+=("$(one yes "on$k")")
  echo "repeat $k: without --foxglove ${off[-1]} s, with --foxglove (watched) ${on[-1]} s"
done
"$PY" - "${off[*]}" "${on[*]}" <<'PY'
import sys
off = [float(x) for x in sys.argv[1].split()]
on = [float(x) for x in sys.argv[2].split()]
m_off, m_on = sum(off) / len(off), sum(on) / len(on)
print(f"mean wall time: without {m_off:.2f} s, with --foxglove watched {m_on:.2f} s: {100 * (m_on / m_off - 1):+.1f} % (target <= +5 %)")
PY
