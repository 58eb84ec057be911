#!/usr/bin/env python3
"""Python client benchmark: AirframeEnv.step latency and VectorAirframeEnv throughput.

    .venv/bin/python bench/python_step_bench.py [--target HOST:PORT] [--steps 20000]

Run by any interpreter that has the aeropilot package installed (the project's
venv; bench/python_grpc_compare.py runs it under PyPI's and Debian's grpcio).
--only latency prints the single-env table alone, --json its figures as JSON.

Without --target it starts build/bin/aeropilot-env-server (or $AEROPILOT_BIN_DIR's) on a
free loopback port and stops it at the end. Prints Markdown tables:
  - AirframeEnv.step latency (p50, p99, mean) over --steps steps, for the unary and the
    private-Session transports, and the bare generated stub's unary Step for comparison
    (what the wrapper costs on top of gRPC);
  - VectorAirframeEnv env-steps/s for each --num-envs (one Session stream);
  - with --asyncio, grpc.aio's unary Step and Session stream for one env (the alternative
    client stack, to see whether it beats the synchronous one).
Episodes are reset when they end; resets are not timed.
"""
import argparse
import os
import pathlib
import re
import subprocess
import sys
import threading
import time

import numpy as np

import aeropilot
from aeropilot.channel import env_stub, open_channel
from aeropilot.v1 import env_pb2

REPO = pathlib.Path(__file__).resolve().parents[1]

GAINS = np.array([1.2, 0.01, 5.0, -0.25])
START = {"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0}


def start_server(bin_dir):
    binary = pathlib.Path(bin_dir) / "aeropilot-env-server"
    proc = subprocess.Popen([str(binary), "--address", "127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    found = {}
    ready = threading.Event()

    def read():
        for line in proc.stdout:
            m = re.search(r"listening on (\S+):(\d+)", line)
            if m and "target" not in found:
                found["target"] = f"{m.group(1)}:{m.group(2)}"
                ready.set()
        ready.set()

    threading.Thread(target=read, daemon=True).start()
    ready.wait(20)
    if "target" not in found:
        proc.kill()
        sys.exit(f"{binary} did not start")
    return proc, found["target"]


def percentiles_us(samples_ns, cpu_s):
    """p50, p99, mean wall [us] and this process's CPU time (all threads) per call [us]."""
    us = np.asarray(samples_ns) / 1e3
    return np.percentile(us, 50), np.percentile(us, 99), us.mean(), cpu_s / len(us) * 1e6


def env_step_latency(target, transport, steps, warmup):
    with aeropilot.AirframeEnv(target, transport=transport, **START) as env:
        env.reset(seed=0)
        samples, cpu = [], 0.0
        clock = time.perf_counter_ns
        for k in range(warmup + steps):
            c0 = time.process_time()
            t0 = clock()
            _, _, terminated, truncated, _ = env.step(GAINS)
            t1 = clock()
            if k >= warmup:
                samples.append(t1 - t0)
                cpu += time.process_time() - c0
            if terminated or truncated:
                env.reset()
    return percentiles_us(samples, cpu)


def stub_step_latency(target, steps, warmup):
    with open_channel(target) as channel:
        stub = env_stub(channel)
        reset = env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item(
            options=env_pb2.EpisodeOptions(seed=0, **START))])
        episode_id = stub.Reset(reset).episodes[0].episode_id
        request = env_pb2.StepRequest(steps=[env_pb2.StepRequest.Item(
            episode_id=episode_id, action=GAINS.tolist())])
        again = env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item(
            episode_id=episode_id, options=env_pb2.EpisodeOptions(seed=0, **START))])
        samples, cpu = [], 0.0
        clock = time.perf_counter_ns
        for k in range(warmup + steps):
            c0 = time.process_time()
            t0 = clock()
            result = stub.Step(request).results[0]
            t1 = clock()
            if k >= warmup:
                samples.append(t1 - t0)
                cpu += time.process_time() - c0
            if result.truncated or result.terminated:
                stub.Reset(again)
        stub.Close(env_pb2.CloseRequest(episode_ids=[episode_id]))
    return percentiles_us(samples, cpu)


def asyncio_step_latency(target, steps, warmup):
    """p50/p99/mean of grpc.aio unary Step and of one Session stream round trip."""
    import asyncio

    import grpc.aio
    from aeropilot.v1 import env_pb2_grpc

    options = env_pb2.EpisodeOptions(seed=0, **START)
    out = {}

    async def run():
        async with grpc.aio.insecure_channel(target) as channel:
            stub = env_pb2_grpc.EnvServiceStub(channel)
            created = await stub.Reset(env_pb2.ResetRequest(
                episodes=[env_pb2.ResetRequest.Item(options=options)]))
            episode_id = created.episodes[0].episode_id
            again = env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item(
                episode_id=episode_id, options=options)])
            step = env_pb2.StepRequest(steps=[env_pb2.StepRequest.Item(
                episode_id=episode_id, action=GAINS.tolist())])
            samples, cpu = [], 0.0
            for k in range(warmup + steps):
                c0, t0 = time.process_time(), time.perf_counter_ns()
                result = (await stub.Step(step)).results[0]
                t1 = time.perf_counter_ns()
                if k >= warmup:
                    samples.append(t1 - t0)
                    cpu += time.process_time() - c0
                if result.truncated:
                    await stub.Reset(again)
            out["grpc.aio unary Step"] = percentiles_us(samples, cpu)

            call = stub.Session()
            await call.write(env_pb2.SessionRequest(request_id=1, reset=env_pb2.ResetRequest(
                episodes=[env_pb2.ResetRequest.Item(options=options)])))
            episode_id = (await call.read()).reset.episodes[0].episode_id
            again = env_pb2.SessionRequest(reset=env_pb2.ResetRequest(episodes=[
                env_pb2.ResetRequest.Item(episode_id=episode_id, options=options)]))
            step = env_pb2.SessionRequest(step=env_pb2.StepRequest(steps=[
                env_pb2.StepRequest.Item(episode_id=episode_id, action=GAINS.tolist())]))
            samples, cpu = [], 0.0
            for k in range(warmup + steps):
                c0, t0 = time.process_time(), time.perf_counter_ns()
                await call.write(step)
                result = (await call.read()).step.results[0]
                t1 = time.perf_counter_ns()
                if k >= warmup:
                    samples.append(t1 - t0)
                    cpu += time.process_time() - c0
                if result.truncated:
                    await call.write(again)
                    await call.read()
            await call.done_writing()
            out["grpc.aio Session stream round trip"] = percentiles_us(samples, cpu)

    asyncio.run(run())
    return out


def vector_throughput(target, num_envs, min_env_steps, min_seconds):
    with aeropilot.VectorAirframeEnv(target, num_envs, **START) as venv:
        venv.reset(seed=0)
        actions = np.tile(GAINS, (num_envs, 1))
        for _ in range(3):
            venv.step(actions)
        calls, t0 = 0, time.perf_counter()
        while True:
            venv.step(actions)  # includes the auto-resets every 201st call
            calls += 1
            elapsed = time.perf_counter() - t0
            if calls * num_envs >= min_env_steps and elapsed >= min_seconds:
                break
    return calls * num_envs / elapsed, elapsed / calls * 1e3


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--target", help="a running env server (default: start one)")
    p.add_argument("--bin-dir", default=os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
    p.add_argument("--steps", type=int, default=20000, help="timed AirframeEnv.step calls")
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--num-envs", default="1,16,256,1024,4096")
    p.add_argument("--vector-env-steps", type=int, default=200000,
                   help="at least this many env-steps per vector measurement")
    p.add_argument("--vector-seconds", type=float, default=2.0)
    p.add_argument("--asyncio", action="store_true", help="also time grpc.aio unary and stream")
    p.add_argument("--only", choices=["latency"], help="only the single-env latency table")
    p.add_argument("--json", action="store_true", help="print the latency figures as JSON")
    args = p.parse_args()

    proc = None
    target = args.target
    if target is None:
        proc, target = start_server(args.bin_dir)
    try:
        if args.json:
            import json

            import google.protobuf
            import grpc
            figures = {"grpcio": grpc.__version__, "python": sys.version.split()[0],
                       "protobuf": google.protobuf.__version__,
                       "stub": stub_step_latency(target, args.steps, args.warmup),
                       "env": env_step_latency(target, "unary", args.steps, args.warmup)}
            print(json.dumps(figures))
            return
        print(f"# Python client benchmark against {target}  "
              f"(python {sys.version.split()[0]}, grpcio {__import__('grpc').__version__}, "
              f"{os.cpu_count()} cpus, load average {os.getloadavg()[0]:.1f} at start)\n")
        print("| single-env path | p50 [us] | p99 [us] | mean [us] | client CPU per step [us] |")
        print("|---|---|---|---|---|")
        paths = [
            ("bare stub unary Step", lambda: stub_step_latency(target, args.steps, args.warmup)),
            ("AirframeEnv.step (unary)",
             lambda: env_step_latency(target, "unary", args.steps, args.warmup)),
            ("AirframeEnv.step (session)",
             lambda: env_step_latency(target, "session", args.steps, args.warmup))]
        for name, measure in paths:
            stats = measure()
            print(f"| {name} | {stats[0]:.1f} | {stats[1]:.1f} | {stats[2]:.1f} | {stats[3]:.1f} |",
                  flush=True)
        if args.asyncio:
            for name, stats in asyncio_step_latency(target, args.steps, args.warmup).items():
                print(f"| {name} | {stats[0]:.1f} | {stats[1]:.1f} | {stats[2]:.1f} | "
                      f"{stats[3]:.1f} |", flush=True)
        if args.only == "latency":
            return
        print("\n| VectorAirframeEnv num_envs | env-steps/s | ms per step() |")
        print("|---|---|---|")
        for n in (int(x) for x in args.num_envs.split(",")):
            rate, ms = vector_throughput(target, n, args.vector_env_steps, args.vector_seconds)
            print(f"| {n} | {rate:,.0f} | {ms:.3f} |", flush=True)
        print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(timeout=10)


if __name__ == "__main__":
    main()
