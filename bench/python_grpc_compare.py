"""Python step latency with PyPI's grpcio against Debian's, in one run, each beside
the bare unary call of the same library.

    .venv/bin/python bench/python_grpc_compare.py [--steps 5000] [--repeats 5]

Runs bench/python_step_bench.py --json under three interpreters against one env
server it starts (build/bin or $AEROPILOT_BIN_DIR):
  - "PyPI": a plain venv (--pypi-venv, made on first use) with `pip install
    ./client/python`: PyPI's current grpcio and protobuf;
  - "Debian": a venv of Debian's /usr/bin/python3 seeing python3-grpcio 1.51 and
    python3-protobuf (--debian-venv, made on first use, gymnasium from PyPI);
  - "project venv": .venv as tools/install_deps.sh makes it (Debian's grpcio, PyPI's
    protobuf, which dm-env-rpc pulls in).
The package is reinstalled into the first two on every run. The runs alternate so
that the machine's drifting load falls on all; the table gives the median over
--repeats of each figure.
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from python_step_bench import start_server  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]


def debian_venv(path):
    """The Debian venv, made on first use; the package reinstalled on every run."""
    python = path / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    if not python.exists():
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(path)],
                       check=True)
        subprocess.run(pip + ["gymnasium"], check=True)
    # No grpcio-tools in Debian's site: setup.py generates the stubs with the system protoc.
    subprocess.run(pip + ["--no-deps", "--no-build-isolation", str(REPO / "client" / "python")],
                   check=True, env={**os.environ, "PATH": "/usr/bin:/bin"})
    return python


def pypi_venv(path):
    """The all-PyPI venv, made on first use; the package reinstalled on every run."""
    python = path / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(path)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                    str(REPO / "client" / "python")], check=True)
    return python


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bin-dir", default=os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
    p.add_argument("--project-python", default=str(REPO / ".venv" / "bin" / "python"))
    p.add_argument("--pypi-venv", type=pathlib.Path, default=REPO / "build" / "bench-pypi-venv")
    p.add_argument("--debian-venv", type=pathlib.Path, default=REPO / "build" / "bench-debian-venv")
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--python", action="append", default=[], metavar="NAME=PATH",
                   help="a further interpreter to time (with the package installed)")
    args = p.parse_args()
    pythons = {"PyPI": str(pypi_venv(args.pypi_venv)),
               "Debian": str(debian_venv(args.debian_venv)),
               "project venv": args.project_python}
    pythons.update(entry.split("=", 1) for entry in args.python)
    proc, target = start_server(args.bin_dir)
    runs = {name: [] for name in pythons}
    try:
        load0 = os.getloadavg()[0]
        for _ in range(args.repeats):
            for name, python in pythons.items():
                out = subprocess.run([python, str(REPO / "bench" / "python_step_bench.py"),
                                      "--target", target, "--steps", str(args.steps), "--json"],
                                     check=True, capture_output=True, text=True).stdout
                runs[name].append(json.loads(out))
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    print(f"# {args.repeats} alternating runs of {args.steps} steps each, {os.cpu_count()} cpus, "
          f"load average {load0:.1f} -> {os.getloadavg()[0]:.1f}\n")
    print("| grpcio (protobuf) | bare unary Step p50 [us] | AirframeEnv.step p50 [us] | "
          "wrapper overhead (p50) | client CPU per step: bare / AirframeEnv [us] | "
          "CPU overhead |")
    print("|---|---|---|---|---|---|")
    for name, figures in runs.items():
        stub_p50 = np.median([f["stub"][0] for f in figures])
        env_p50 = np.median([f["env"][0] for f in figures])
        stub_cpu = np.median([f["stub"][3] for f in figures])
        env_cpu = np.median([f["env"][3] for f in figures])
        print(f"| {name}: {figures[0]['grpcio']} ({figures[0].get('protobuf', '?')}) | "
              f"{stub_p50:.1f} | {env_p50:.1f} | {100 * (env_p50 / stub_p50 - 1):+.0f} % | "
              f"{stub_cpu:.1f} / {env_cpu:.1f} | {100 * (env_cpu / stub_cpu - 1):+.0f} % |")


if __name__ == "__main__":
    main()
