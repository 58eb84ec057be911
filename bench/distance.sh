#!/usr/bin/env bash
# The Session pipeline over a link slower than loopback (issue 14, "Distance"):
# trainer throughput, the C++ Session path and a Python VectorAirframeEnv loop,
# each against one env server reached directly (loopback) and through a proxy
# that adds 1, 5 and 20 ms of round-trip latency.
#
#   bench/distance.sh [BUILD_DIR] [--rtts "1 5 20"] [--seconds S] [--out DIR]
#
# The latency comes from Toxiproxy (Shopify's TCP proxy for latency and fault
# injection, `latency` toxics of RTT/2 on each direction), not `tc netem`:
# this machine's kernel has no sch_netem ("Specified qdisc kind is unknown"),
# so the qdisc the issue names cannot run here. Toxiproxy delays every chunk
# it forwards by the toxic's latency, which is what a long link does to a
# request/response pipeline; it does not model bandwidth limits or loss.
# It is built once from the Go module proxy into .tools/ (not committed).
#
# Writes DIR/distance.json (strict JSON) and prints a Markdown table; the
# figures in docs/scaling.md come from it.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
build="$repo/build"
rtts="1 5 20"
seconds=4
out="$repo/out/distance"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rtts) rtts="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -*) echo "distance.sh: unknown option $1" >&2; exit 2 ;;
    *) build="$(cd "$1" && pwd)"; shift ;;
  esac
done
bin="$build/bin"
python="${AEROPILOT_PYTHON:-$repo/.venv/bin/python}"
for b in aeropilot-env-server aeropilot-train env_grpc_bench; do
  [[ -x "$bin/$b" ]] || { echo "distance.sh: $bin/$b not built" >&2; exit 2; }
done
mkdir -p "$out"
work="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

toxiproxy="$repo/.tools/toxiproxy/server"
if [[ ! -x "$toxiproxy" ]]; then
  echo "=== building Toxiproxy v2.11.0 into .tools/toxiproxy (Go module proxy)"
  GOBIN="$repo/.tools/toxiproxy" go install github.com/Shopify/toxiproxy/v2/cmd/server@v2.11.0
fi

free_port() {
  "$python" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}
wait_listening() {  # FILE: until the server printed its port; prints HOST:PORT
  for _ in $(seq 200); do
    if grep -qo 'listening on [^ ]*' "$1" 2>/dev/null; then
      grep -o 'listening on [^ ]*' "$1" | head -1 | cut -d' ' -f3
      return
    fi
    sleep 0.05
  done
  echo "distance.sh: server did not start:" >&2; cat "$1" >&2; exit 1
}

# One env server for everything (the bench's cases hold ~21k episodes at once).
"$bin/aeropilot-env-server" --address 127.0.0.1:0 --max-episodes 65536 >"$work/env.log" 2>&1 &
pids+=($!)
direct="$(wait_listening "$work/env.log")"

api_port="$(free_port)"
"$toxiproxy" -host 127.0.0.1 -port "$api_port" >"$work/toxiproxy.log" 2>&1 &
pids+=($!)
api="http://127.0.0.1:$api_port"
for _ in $(seq 100); do curl -sf "$api/version" >/dev/null && break; sleep 0.1; done

proxy_for() {  # RTT_MS: a proxy with RTT_MS of round trip; prints HOST:PORT
  # Toxiproxy's latency is whole milliseconds per direction: the request
  # direction gets floor(RTT/2), the reply direction the rest.
  local rtt=$1 port up down
  port="$(free_port)"
  up=$((rtt / 2))
  down=$((rtt - up))
  curl -sf -X POST "$api/proxies" \
    -d "{\"name\":\"rtt$rtt\",\"listen\":\"127.0.0.1:$port\",\"upstream\":\"$direct\"}" >/dev/null
  local stream ms
  for stream in upstream downstream; do
    ms=$up; [[ $stream == downstream ]] && ms=$down
    curl -sf -X POST "$api/proxies/rtt$rtt/toxics" -d "{\"name\":\"lat_$stream\",\"type\":\"latency\",\"stream\":\"$stream\",\"attributes\":{\"latency\":$ms,\"jitter\":0}}" >/dev/null
  done
  echo "127.0.0.1:$port"
}

# What runs against each target. The trainer: the default recipe with updates
# from the first step (warm-ups off, so every env step pays its update), 48
# episodes, for each (episodes per Session message, streams) setting.
train_settings="16x1 16x4 64x1 64x4"
train() {  # TARGET LABEL SETTING -> env steps/s and updates/s of the run (JSON object)
  local target=$1 label=$2 setting=$3 per=${3%x*} streams=${3#*x}
  local dir="$work/train-$label-$setting"
  "$bin/aeropilot-train" --config "$repo/trainer/configs/aeropilot.yaml" --target "$target" \
    --seed 1 --episodes 48 --episodes-per-worker "$per" --workers-per-target "$streams" \
    --set agent.warmup_steps=0 --set agent.critic_warmup_updates=0 \
    --checkpoint-every 1000000 --out "$dir" --quiet >"$dir.log" 2>&1 ||
    { echo "distance.sh: trainer failed against $label:" >&2; cat "$dir.log" >&2; exit 1; }
  "$python" - "$dir/summary.json" "$per" "$streams" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["episodes_abandoned"] == 0 and s["stop_reason"] == "completed", s
print(json.dumps({"episodes_per_message": int(sys.argv[2]), "streams": int(sys.argv[3]),
                  "env_steps": s["env_steps"], "wall_s": s["wall_s"],
                  "wait_env_s": s["time_s"]["wait_env"],
                  "env_steps_per_s": s["env_steps_per_s"], "updates_per_s": s["updates_per_s"]}))
PY
}

vector_env() {  # TARGET NUM_ENVS -> env-steps/s of a VectorAirframeEnv loop (JSON object)
  "$python" - "$1" "$2" "$seconds" <<'PY'
import json, sys, time
import numpy as np
import aeropilot
target, n, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
env = aeropilot.VectorAirframeEnv(target, num_envs=n)
env.reset(seed=1)
actions = np.tile([1.2, 0.01, 5.0, -0.25], (n, 1))
for _ in range(5):
    env.step(actions)
steps, t0 = 0, time.perf_counter()
while time.perf_counter() - t0 < seconds:
    env.step(actions)
    steps += n
wall = time.perf_counter() - t0
env.close()
print(json.dumps({"num_envs": n, "env_steps_per_s": steps / wall}))
PY
}

session_bench() {  # TARGET LABEL -> env_grpc_bench's Session cases (its JSON)
  "$bin/env_grpc_bench" --target "$1" --only Session --seconds "$seconds" --rounds 2 \
    --json "$work/bench-$2.json" >"$work/bench-$2.log" 2>&1 ||
    { echo "distance.sh: env_grpc_bench failed against $2:" >&2; cat "$work/bench-$2.log" >&2; exit 1; }
  "$python" -c 'import json, sys; print(json.dumps(json.load(open(sys.argv[1]))))' "$work/bench-$2.json"
}

results="$out/results.jsonl"  # one JSON object a line
: >"$results"
measure() {  # LABEL RTT_MS TARGET (a failing measurement stops the script)
  local label=$1 rtt=$2 target=$3 s n r
  echo "=== $label (round trip +$rtt ms)"
  for s in $train_settings; do
    r="$(train "$target" "$label" "$s")"
    echo "{\"link\":\"$label\",\"rtt_ms\":$rtt,\"kind\":\"trainer\",\"result\":$r}" >>"$results"
  done
  for n in 256 1024; do
    r="$(vector_env "$target" "$n")"
    echo "{\"link\":\"$label\",\"rtt_ms\":$rtt,\"kind\":\"vector_env\",\"result\":$r}" >>"$results"
  done
  r="$(session_bench "$target" "$label")"
  echo "{\"link\":\"$label\",\"rtt_ms\":$rtt,\"kind\":\"session_bench\",\"result\":$r}" >>"$results"
}

measure loopback 0 "$direct"
proxy="$(proxy_for 0)"
measure proxy+0ms 0 "$proxy"
for rtt in $rtts; do
  proxy="$(proxy_for "$rtt")"
  measure "proxy+${rtt}ms" "$rtt" "$proxy"
done

"$python" - "$results" "$out/distance.json" <<'PY'
import json, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
with open(sys.argv[2], "w") as f:
    json.dump({"rows": rows}, f, indent=1, allow_nan=False)
links = list(dict.fromkeys(r["link"] for r in rows))
print("| link | " + " | ".join(links) + " |")
print("|---|" + "---|" * len(links))
def cell(link, kind, pick):
    for r in rows:
        if r["link"] == link and r["kind"] == kind and pick(r["result"]):
            return r["result"]
keys = [("trainer", f"{p}x{s}") for p, s in ((16, 1), (16, 4), (64, 1), (64, 4))]
for kind, setting in keys:
    p, s = (int(x) for x in setting.split("x"))
    vals = [cell(l, kind, lambda r: r["episodes_per_message"] == p and r["streams"] == s) for l in links]
    print(f"| trainer, {p} episodes x {s} streams: env steps/s (updates/s) | " +
          " | ".join(f"{v['env_steps_per_s']:.0f} ({v['updates_per_s']:.0f})" for v in vals) + " |")
for n in (256, 1024):
    vals = [cell(l, "vector_env", lambda r: r["num_envs"] == n) for l in links]
    print(f"| VectorAirframeEnv, {n} envs: env steps/s | " +
          " | ".join(f"{v['env_steps_per_s']:.0f}" for v in vals) + " |")
for case in ("Session 1 stream x 1", "Session columns 1 stream x 256",
             "Session columns 1 stream x 4096", "Session columns 2 streams x 4096"):
    vals = []
    for l in links:
        r = cell(l, "session_bench", lambda r: True)
        vals.append(next(c["steps_per_s"] for c in r["cases"] if c["name"] == case))
    print(f"| C++ {case}: env steps/s | " + " | ".join(f"{v:.0f}" for v in vals) + " |")
print(f"\nwritten: {sys.argv[2]}")
PY
