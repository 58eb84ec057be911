#!/usr/bin/env python3
"""Python client benchmark: AirframeEnv.step latency and VectorAirframeEnv throughput.

    .venv/bin/python bench/python_step_bench.py [--target HOST:PORT] [--steps 20000]
        [--num-envs 256,1024,4096] [--vector-seconds 6] [--rounds 3] [--profile 4096]

Run by any interpreter that has the aeropilot package installed (the project's
venv; bench/python_grpc_compare.py runs it under PyPI's and Debian's grpcio).
--only latency (or vector) prints one table alone, --json the latency figures as JSON.

Without --target it starts build/bin/aeropilot-env-server (or $AEROPILOT_BIN_DIR's) on a
free loopback port and stops it at the end. Prints Markdown tables:
  - AirframeEnv.step latency (p50, p99, mean) over --steps steps, for the unary and the
    private-Session transports, and the bare generated stub's unary Step for comparison
    (what the wrapper costs on top of gRPC);
  - VectorAirframeEnv env-steps/s for each --num-envs (one Session stream each), in the
    per-episode and the columnar form of the batch, with this process's and the server's
    CPU per env-step, beside the C++ client's Session stream of the same size and form on
    the same server (bench/env_grpc_bench --target, run between the rounds; --cxx-bench
    none skips it). All cases are open at once and stepped in --rounds interleaved slices, so that
    the machine's drifting load falls on all alike; each figure is the median of the
    rounds. Auto-resets (every 201st step) are included;
  - with --profile N, cProfile's functions by own time for the columnar loop at N envs;
  - with --asyncio, grpc.aio's unary Step and Session stream for one env (the alternative
    client stack, to see whether it beats the synchronous one).
Episodes are reset when they end; resets are not timed.
"""
import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import aeropilot
from aeropilot.channel import env_stub, open_channel
from aeropilot.v1 import env_pb2

REPO = pathlib.Path(__file__).resolve().parents[1]

GAINS = np.array([1.2, 0.01, 5.0, -0.25])
START = {"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0}


def start_server(bin_dir, args=()):
    binary = pathlib.Path(bin_dir) / "aeropilot-env-server"
    proc = subprocess.Popen([str(binary), "--address", "127.0.0.1:0", *args],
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


def server_cpu_s(proc):
    """CPU seconds (user + system) the server process has used; None if not ours."""
    if proc is None:
        return None
    with open(f"/proc/{proc.pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class VectorCase:
    """One VectorAirframeEnv (num_envs, batch form) stepped in timed slices;
    totals of env-steps, wall, this process's CPU and the server's CPU."""

    def __init__(self, target, num_envs, form, server):
        self.name, self.num_envs, self.form = f"{form} x {num_envs}", num_envs, form
        self.venv = aeropilot.VectorAirframeEnv(target, num_envs, batch_form=form, **START)
        assert self.venv.batch_form == form, (form, self.venv.batch_form)
        self.venv.reset(seed=0)
        self.actions = np.tile(GAINS, (num_envs, 1))
        self.server = server
        self.steps = self.wall = self.cpu = self.server_cpu = 0.0
        self.rates = []

    def slice(self, seconds):
        """Steps for at least ``seconds`` (auto-resets every 201st call included)."""
        calls, s0, c0, t0 = 0, server_cpu_s(self.server), time.process_time(), time.perf_counter()
        while True:
            self.venv.step(self.actions)
            calls += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= seconds:
                break
        self.steps += calls * self.num_envs
        self.wall += elapsed
        self.cpu += time.process_time() - c0
        if s0 is not None:
            self.server_cpu += server_cpu_s(self.server) - s0
        self.rates.append(calls * self.num_envs / elapsed)

    def close(self):
        self.venv.close()


# "Session 1 stream x 256" (per-episode) and "Session columns 1 stream x 256".
_CXX_SESSION = re.compile(r"^Session (columns )?(\d+) streams? x (\d+)$")


def cxx_session_case(binary, target, seconds, proc, form, n):
    """One run of bench/env_grpc_bench's one-stream Session case of ``form``
    and ``n`` episodes against ``target``, alone (so that the server's CPU over
    the run is that case's, its set-up included): (env-steps/s, client CPU
    us/step, server CPU us/step or None), or None if the bench has no such case."""
    name = (f"Session columns 1 stream x {n}" if form == "columns"
            else f"Session 1 stream x {n}")
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        s0 = server_cpu_s(proc)
        subprocess.run([str(binary), "--target", target, "--only", name,
                        "--seconds", str(seconds), "--rounds", "1", "--json", out.name],
                       check=True, stdout=subprocess.DEVNULL)
        spent = None if s0 is None else server_cpu_s(proc) - s0
        report = json.load(open(out.name))
    case = next((c for c in report["cases"] if c["name"] == name), None)
    if case is None or case["steps_per_s"] <= 0:
        return None
    steps = case["steps_per_s"] * seconds
    return (case["steps_per_s"], case["cpu_us_per_step"],
            None if spent is None else spent / steps * 1e6)


def vector_table(target, proc, args):
    """VectorAirframeEnv per-episode form against columnar, interleaved in
    --rounds rounds, with bench/env_grpc_bench's C++ Session cases run against
    the same server between the rounds; medians of the rounds."""
    sizes = [int(x) for x in args.num_envs.split(",")]
    forms = args.forms.split(",")
    cases = [VectorCase(target, n, form, proc) for n in sizes for form in forms]
    slice_s = args.vector_seconds / args.rounds
    cxx = pathlib.Path(args.cxx_bench) if args.cxx_bench else None
    if cxx is not None and not cxx.exists():
        print(f"({cxx} not built: no C++ figures)")
        cxx = None
    cxx_rates, cxx_cpu, cxx_server = {}, {}, {}
    cxx_keys = [(form, n) for n in sizes for form in forms]
    try:
        for case in cases:
            case.slice(0.2)  # warm up
            case.steps = case.wall = case.cpu = case.server_cpu = 0.0
            case.rates = []
        for _ in range(args.rounds):
            for case in cases:
                case.slice(slice_s)
            for key in list(cxx_keys) if cxx is not None else []:
                found = cxx_session_case(cxx, target, slice_s, proc, *key)
                if found is None:
                    cxx_keys.remove(key)  # not a case of this bench
                    continue
                for table, value in zip((cxx_rates, cxx_cpu, cxx_server), found):
                    table.setdefault(key, []).append(value)
    finally:
        for case in cases:
            case.close()

    print("\n| path | num_envs | env-steps/s (median) | rounds | client CPU us/step "
          "| server CPU us/step | vs C++, same form: wall | per CPU |")
    print("|---|---|---|---|---|---|---|---|")

    def cxx_figures(form, n):
        """(rate, client CPU, server CPU or None) medians of the C++ case, or None."""
        if (form, n) not in cxx_rates:
            return None
        server = cxx_server[(form, n)]
        return (float(np.median(cxx_rates[(form, n)])), float(np.median(cxx_cpu[(form, n)])),
                None if None in server else float(np.median(server)))

    for n in sizes:
        for case in (c for c in cases if c.num_envs == n):
            rate, client = float(np.median(case.rates)), case.cpu / case.steps * 1e6
            server = case.server_cpu / case.steps * 1e6 if proc is not None else None
            ref = cxx_figures(case.form, n)
            wall = f"{100 * rate / ref[0]:.0f} %" if ref else "-"
            per_cpu = (f"{100 * (ref[1] + ref[2]) / (client + server):.0f} %"
                       if ref and ref[2] is not None and server is not None else "-")
            print(f"| Python VectorAirframeEnv, {case.form} | {n} | {rate:,.0f} | "
                  f"{' / '.join(f'{r:,.0f}' for r in case.rates)} | {client:.2f} | "
                  f"{'-' if server is None else f'{server:.2f}'} | {wall} | {per_cpu} |",
                  flush=True)
        for form in forms:
            ref = cxx_figures(form, n)
            if ref:
                print(f"| C++ env_grpc_bench Session, {form} | {n} | {ref[0]:,.0f} | "
                      f"{' / '.join(f'{r:,.0f}' for r in cxx_rates[(form, n)])} | "
                      f"{ref[1]:.2f} | {'-' if ref[2] is None else f'{ref[2]:.2f}'} | | |",
                      flush=True)
    print("\n(per CPU: the C++ case's client + server CPU per env-step over the Python "
          "case's, i.e. the Python throughput for the CPU the C++ client needs)")


def profile_columns(target, num_envs, seconds, out_path):
    """cProfile of the columnar step loop at ``num_envs``: the functions by own
    time, written to ``out_path`` (and the top lines printed)."""
    import cProfile
    import io
    import pstats

    with aeropilot.VectorAirframeEnv(target, num_envs, batch_form="columns", **START) as venv:
        venv.reset(seed=0)
        actions = np.tile(GAINS, (num_envs, 1))
        for _ in range(5):
            venv.step(actions)
        profiler = cProfile.Profile()
        calls, t0 = 0, time.perf_counter()
        profiler.enable()
        while time.perf_counter() - t0 < seconds:
            venv.step(actions)
            calls += 1
        profiler.disable()
        wall = time.perf_counter() - t0
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    stats.sort_stats("tottime").print_stats(25)
    pathlib.Path(out_path).write_text(text.getvalue())
    print(f"\ncProfile, columns x {num_envs}: {calls} step() calls in {wall:.2f} s "
          f"({wall / calls * 1e3:.2f} ms each); by own time ({out_path}):")
    print("\n".join(text.getvalue().splitlines()[:30]))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--target", help="a running env server (default: start one)")
    p.add_argument("--bin-dir", default=os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
    p.add_argument("--steps", type=int, default=20000, help="timed AirframeEnv.step calls")
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--num-envs", default="256,1024,4096")
    p.add_argument("--vector-seconds", type=float, default=6.0,
                   help="stepping time of each vector case, over all rounds")
    p.add_argument("--forms", default="per_episode,columns",
                   help="VectorAirframeEnv batch forms to measure")
    p.add_argument("--rounds", type=int, default=3,
                   help="interleaved rounds of the vector cases (medians are printed)")
    p.add_argument("--cxx-bench", help="bench/env_grpc_bench binary for the C++ Session "
                   "figures (default: BIN_DIR/env_grpc_bench; 'none' to skip)")
    p.add_argument("--profile", metavar="NUM_ENVS",
                   help="also cProfile the columnar step loop at these sub-env counts "
                        "(comma-separated)")
    p.add_argument("--profile-out", default="build/python_step_profile_{n}.txt")
    p.add_argument("--asyncio", action="store_true", help="also time grpc.aio unary and stream")
    p.add_argument("--only", choices=["latency", "vector"], help="only one of the tables")
    p.add_argument("--json", action="store_true", help="print the latency figures as JSON")
    args = p.parse_args()
    if args.cxx_bench is None:
        args.cxx_bench = str(pathlib.Path(args.bin_dir) / "env_grpc_bench")
    elif args.cxx_bench == "none":
        args.cxx_bench = None

    proc = None
    target = args.target
    if target is None:
        proc, target = start_server(args.bin_dir, ["--max-episodes", "32768"])
    try:
        if args.json:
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
        if args.only != "vector":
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
                print(f"| {name} | {stats[0]:.1f} | {stats[1]:.1f} | {stats[2]:.1f} | "
                      f"{stats[3]:.1f} |", flush=True)
            if args.asyncio:
                for name, stats in asyncio_step_latency(target, args.steps, args.warmup).items():
                    print(f"| {name} | {stats[0]:.1f} | {stats[1]:.1f} | {stats[2]:.1f} | "
                          f"{stats[3]:.1f} |", flush=True)
        if args.only != "latency":
            vector_table(target, proc, args)
            for n in (args.profile.split(",") if args.profile else []):
                profile_columns(target, int(n), args.vector_seconds / args.rounds,
                                args.profile_out.format(n=n))
        print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(timeout=10)


if __name__ == "__main__":
    main()
