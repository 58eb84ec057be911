"""Asynchronous stepping benchmark: a learner's inference overlapped with the
server's stepping (VectorAirframeEnv send/recv) against the synchronous loop.

    .venv/bin/python bench/python_async_bench.py [--target HOST:PORT] [--num-envs 256]
        [--batches 2,4] [--hidden 256] [--seconds 3]

Without --target it starts build/bin/aeropilot-env-server (or $AEROPILOT_BIN_DIR's) on a
free loopback port. The "learner" is a numpy actor (obs -> hidden -> hidden -> action,
ReLU/tanh, float32), evaluated on every batch of observations, as a policy's inference
would be. Prints env-steps/s for: the synchronous loop (reset, then policy + step()),
and EnvPool's loop (async_reset, then recv -> policy -> send) with batch_size =
num_envs / b for each b of --batches, so that b batches are in flight.
"""
import argparse
import os
import pathlib
import sys
import time

# One BLAS thread: on a 2-core machine shared with the server, OpenBLAS's
# spinning worker threads made a 256-row inference 10x slower (15 ms, not 1.7).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402

import aeropilot  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from python_step_bench import START, start_server  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]


class NumpyActor:
    def __init__(self, obs_dim, act_dim, hidden, seed=0):
        rng = np.random.default_rng(seed)
        sizes = [obs_dim, hidden, hidden, act_dim]
        self.layers = [(rng.normal(0, 1 / np.sqrt(a), (a, b)).astype(np.float32),
                        np.zeros(b, np.float32)) for a, b in zip(sizes, sizes[1:])]

    def __call__(self, obs):
        x = ((obs - [0.0, 3.0, 10000.0]) / [0.35, 1.0, 4000.0]).astype(np.float32)
        for k, (w, b) in enumerate(self.layers):
            x = x @ w + b
            x = np.tanh(x) if k == len(self.layers) - 1 else np.maximum(x, 0)
        return x


def synchronous(target, num_envs, actor, seconds):
    with aeropilot.VectorAirframeEnv(target, num_envs, normalize_actions=True, **START) as venv:
        obs, _ = venv.reset(seed=0)
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            obs, *_ = venv.step(actor(obs))
            steps += num_envs
        return steps / (time.perf_counter() - t0)


def pipelined(target, num_envs, batch_size, actor, seconds):
    with aeropilot.VectorAirframeEnv(target, num_envs, batch_size=batch_size,
                                     normalize_actions=True, **START) as venv:
        venv.async_reset(seed=0)
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            obs, _, _, _, infos = venv.recv()
            venv.send(actor(obs), infos["env_id"])
            steps += len(obs)
        rate = steps / (time.perf_counter() - t0)
        for _ in range(num_envs // batch_size):
            venv.recv()
        return rate


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--target", help="a running env server (default: start one)")
    p.add_argument("--bin-dir", default=os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--batches", default="2,4", help="numbers of batches in flight")
    p.add_argument("--hidden", type=int, default=256, help="hidden width of the numpy actor")
    p.add_argument("--seconds", type=float, default=2.0, help="per measurement")
    p.add_argument("--repeats", type=int, default=3,
                   help="rounds over all loops, interleaved (the machine's load drifts); "
                        "the median is printed")
    args = p.parse_args()
    proc, target = (None, args.target) if args.target else start_server(args.bin_dir)
    try:
        actor = NumpyActor(3, 4, args.hidden)
        probe = np.zeros((args.num_envs, 3)) + [0.0, 3.0, 10000.0]
        t0 = time.perf_counter()
        for _ in range(50):
            actor(probe)
        infer_ms = (time.perf_counter() - t0) / 50 * 1e3
        print(f"# async stepping against {target} (python {sys.version.split()[0]}, "
              f"{os.cpu_count()} cpus, load average {os.getloadavg()[0]:.1f}); actor 3-"
              f"{args.hidden}-{args.hidden}-4, {infer_ms:.2f} ms per {args.num_envs}-row batch\n")
        loops = [("synchronous step()", args.num_envs,
                  lambda: synchronous(target, args.num_envs, actor, args.seconds))]
        for b in (int(x) for x in args.batches.split(",")):
            size = args.num_envs // b
            loops.append((f"send/recv, {b} batches in flight", size,
                           lambda size=size: pipelined(target, args.num_envs, size, actor,
                                                       args.seconds)))
        rates = [[] for _ in loops]
        for _ in range(args.repeats):
            for k, (_, _, measure) in enumerate(loops):
                rates[k].append(measure())
        medians = [float(np.median(r)) for r in rates]
        print("| loop | num_envs | batch_size | env-steps/s (median) | runs | speed-up |")
        print("|---|---|---|---|---|---|")
        for (name, size, _), median, runs in zip(loops, medians, rates):
            print(f"| {name} | {args.num_envs} | {size} | {median:,.0f} | "
                  f"{' / '.join(f'{r:,.0f}' for r in runs)} | {median / medians[0]:.2f} |")
        print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(timeout=10)


if __name__ == "__main__":
    main()
