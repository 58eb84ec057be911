#!/usr/bin/env bash
# Training speed of the image's trainer against the native build's, side by
# side in one run: the default recipe (trainer/configs/aeropilot.yaml,
# --seed 1) trained ROUNDS times by each of
#   native     the native build's aeropilot-train on the host,
#   container  the same native binary inside a container of the image
#              (bind-mounted; the image has the same Debian libraries),
#   image      the image's own aeropilot-train,
# rotating which goes first, all against one native env server on loopback
# (containers with --network host). native vs container is what running in a
# container costs (cgroup, mount namespace); container vs image is what the
# image's build costs. An experiment, not a test: prints a Markdown table for
# docs/benchmarks.md with the medians and the ratios to native.
#
# Usage: deploy/measure_image_speed.sh [BUILD_DIR]      (default: build)
#   BUILD_DIR/bin must hold aeropilot-train and aeropilot-env-server:
#   cmake --build build -j2 --target aeropilot-train aeropilot-env-server
# Env: AEROPILOT_IMAGE (aeropilot:latest), ROUNDS (3), EPISODES (the
#      config's 1000), OUT (a mktemp dir; summaries kept there),
#      CGROUP_PARENT (e.g. /aeropilot-speed: the containers' cgroup; by
#      default Docker's /docker, one CPU share for all containers together,
#      which on a host busy with other processes starves them; a cgroup of
#      their own at the root competes as one process, as the native run).
# One brace group: bash parses it completely before running it.
{
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
IMAGE=${AEROPILOT_IMAGE:-aeropilot:latest}
ROUNDS=${ROUNDS:-3}
OUT=${OUT:-$(mktemp -d /tmp/aeropilot-image-speed.XXXXXX)}
mkdir -p "$OUT"
chmod 0777 "$OUT"  # the image's trainer writes here as uid 10001
for p in aeropilot-train aeropilot-env-server; do
  [[ -x $BUILD/bin/$p ]] || { echo "no $BUILD/bin/$p (build it first)" >&2; exit 1; }
done
docker image inspect "$IMAGE" >/dev/null || { echo "no image $IMAGE" >&2; exit 1; }

server_pid=""
trap '[[ -n $server_pid ]] && kill "$server_pid" 2>/dev/null; wait 2>/dev/null || true' EXIT
"$BUILD/bin/aeropilot-env-server" --address 127.0.0.1:0 >"$OUT/env-server.out" 2>"$OUT/env-server.log" &
server_pid=$!
address=""
for _ in $(seq 100); do
  address=$(grep -ao 'listening on 127.0.0.1:[0-9]*' "$OUT/env-server.out" | head -1 | cut -d' ' -f3 || true)
  [[ -n $address ]] && break
  sleep 0.1
done
[[ -n $address ]] || { echo "env server did not start (see $OUT/env-server.log)" >&2; exit 1; }

cgroup=()
[[ -n ${CGROUP_PARENT:-} ]] && cgroup=(--cgroup-parent "$CGROUP_PARENT")
flags=(--target "$address" --seed 1 --quiet ${EPISODES:+--episodes "$EPISODES"})
run() {  # kind round
  local dir=$OUT/$1-$2 t0
  t0=$(date +%s.%N)
  if [[ $1 == native ]]; then
    "$BUILD/bin/aeropilot-train" --config trainer/configs/aeropilot.yaml --out "$dir" "${flags[@]}" \
      >"$dir.log" 2>&1
  elif [[ $1 == container ]]; then
    docker run --rm --network host "${cgroup[@]}" -v "$OUT:/out" -v "$(cd "$BUILD/bin" && pwd):/native:ro" \
      -v "$PWD/trainer/configs:/configs:ro" "$IMAGE" /native/aeropilot-train \
      --config /configs/aeropilot.yaml --out "/out/$1-$2" "${flags[@]}" >"$dir.log" 2>&1
  else
    docker run --rm --network host "${cgroup[@]}" -v "$OUT:/out" "$IMAGE" aeropilot-train \
      --config /usr/local/share/aeropilot/configs/aeropilot.yaml --out "/out/$1-$2" "${flags[@]}" \
      >"$dir.log" 2>&1
  fi
  awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { print a - b }' >"$dir.process_s"
}
echo "env server $address; containers in cgroup ${CGROUP_PARENT:-/docker}; $(nproc) cores; load average $(cut -d' ' -f1-3 /proc/loadavg) at start" >&2
for round in $(seq "$ROUNDS"); do
  case $((round % 3)) in
    1) order=(native container image) ;;
    2) order=(image native container) ;;
    0) order=(container image native) ;;
  esac
  for kind in "${order[@]}"; do
    run "$kind" "$round"
    echo "round $round $kind: $(tail -1 "$OUT/$kind-$round.log")" >&2
  done
done
echo "load average $(cut -d' ' -f1-3 /proc/loadavg) at the end" >&2

/usr/bin/python3 - "$OUT" "$ROUNDS" "$IMAGE" <<'EOF'
import json, pathlib, statistics, sys
out, rounds, image = pathlib.Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
rows = {}
for kind in ("native", "container", "image"):
    runs = []
    for r in range(1, rounds + 1):
        s = json.loads((out / f"{kind}-{r}" / "summary.json").read_text())
        assert s["stop_reason"] == "completed", (kind, r, s["stop_reason"])
        runs.append({"updates_per_s": s["updates_per_s"], "wall_s": s["wall_s"],
                     "update_s": s["time_s"]["update"],
                     "process_s": float((out / f"{kind}-{r}.process_s").read_text()),
                     "final_average": s["final_average"]})
    rows[kind] = runs
med = {k: {m: statistics.median(r[m] for r in v) for m in v[0]} for k, v in rows.items()}
print(f"| trainer | updates/s (median of {rounds}) | update time s | run wall s (summary) | process wall s | final average |")
print("|---|---|---|---|---|---|")
labels = {"native": "native build, on the host", "container": f"native binary in a container of {image}",
          "image": f"image {image}"}
for kind, label in labels.items():
    m = med[kind]
    print(f"| {label} | {m['updates_per_s']:.0f} | {m['update_s']:.1f} | {m['wall_s']:.1f} | {m['process_s']:.1f} | "
          f"{', '.join(format(r['final_average'], '.2f') for r in rows[kind])} |")
for kind in ("container", "image"):
    a, b = med[kind], med["native"]
    print(f"| {kind} / native | {a['updates_per_s'] / b['updates_per_s']:.2f}x | {a['update_s'] / b['update_s']:.2f}x | "
          f"{a['wall_s'] / b['wall_s']:.2f}x | {a['process_s'] / b['process_s']:.2f}x | |")
for kind, runs in rows.items():
    print(f"{kind}: " + ", ".join(f"{r['updates_per_s']:.0f}" for r in runs) + " updates/s", file=sys.stderr)
EOF
echo "summaries and logs: $OUT" >&2
}
