"""Servers under a memory limit like the manifests', for hostile-client tests.

`LimitedServer` starts aeropilot-env-server or aeropilot-eval-server on a free
loopback port inside a memory cgroup the test creates (cgroup v2, else the v1
memory controller), so an allocation past the limit gets the process
OOM-killed as it would be in its pod. Where no cgroup can be made (not root,
no writable hierarchy) it falls back to RLIMIT_AS, under which an allocation
past the limit fails instead (std::bad_alloc): still a crash, so the same
assertions hold. `memory_mode` says which one is in force.

The attack tests assert, after each attack: the server is alive, it still
answers another client, and its memory is back under a stated bound.
"""
import os
import pathlib
import resource
import subprocess
import sys
import time
import uuid

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "support"))
from server_output import ServerOutput  # noqa: E402 (after the path it needs)

BIN_DIR = pathlib.Path(os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
ENV_SERVER = BIN_DIR / "aeropilot-env-server"
EVAL_SERVER = BIN_DIR / "aeropilot-eval-server"

# deploy/k8s gives the servers these memory limits.
ENV_SERVER_MEMORY = 1 << 30
EVAL_SERVER_MEMORY = 2 << 30

_START_TIMEOUT_S = 20.0
_V2_ROOTS = (pathlib.Path("/sys/fs/cgroup"), pathlib.Path("/sys/fs/cgroup/unified"))
_V1_ROOT = pathlib.Path("/sys/fs/cgroup/memory")


class MemoryCgroup:
    """A memory cgroup of its own (v2 or v1), removed by `remove()`."""

    def __init__(self, limit_bytes):
        self.path, self.version = None, None
        name = f"aeropilot-test-{uuid.uuid4().hex[:12]}"
        for root in _V2_ROOTS:
            controllers = root / "cgroup.controllers"
            if controllers.exists() and "memory" in controllers.read_text().split():
                path = root / name
                try:
                    path.mkdir()
                    (path / "memory.max").write_text(str(limit_bytes))
                    if (path / "memory.swap.max").exists():
                        (path / "memory.swap.max").write_text("0")
                except OSError:
                    _rmdir(path)
                    continue
                self.path, self.version = path, 2
                return
        if (_V1_ROOT / "memory.limit_in_bytes").exists():
            path = _V1_ROOT / name
            try:
                path.mkdir()
                (path / "memory.limit_in_bytes").write_text(str(limit_bytes))
            except OSError:
                _rmdir(path)
                return
            self.path, self.version = path, 1

    @property
    def usable(self):
        return self.path is not None

    def add_self(self):
        """Moves the calling process (a child before exec) into the cgroup."""
        (self.path / "cgroup.procs").write_text(str(os.getpid()))

    def usage_bytes(self):
        name = "memory.current" if self.version == 2 else "memory.usage_in_bytes"
        return int((self.path / name).read_text())

    def peak_bytes(self):
        """Peak since creation (None where the kernel does not keep it)."""
        name = "memory.peak" if self.version == 2 else "memory.max_usage_in_bytes"
        p = self.path / name
        return int(p.read_text()) if p.exists() else None

    def oom_kills(self):
        name = "memory.events" if self.version == 2 else "memory.oom_control"
        for line in (self.path / name).read_text().splitlines():
            key, _, value = line.partition(" ")
            if key == "oom_kill":
                return int(value)
        return 0

    def remove(self):
        if self.path is not None:
            _rmdir(self.path)


def _rmdir(path):
    for _ in range(50):
        try:
            path.rmdir()
            return
        except FileNotFoundError:
            return
        except OSError:
            time.sleep(0.1)  # processes still leaving


class LimitedServer:
    """A server process under `memory_bytes`, on a free loopback port.

    `args` are extra flags; `nofile` lowers RLIMIT_NOFILE (the EMFILE tests).
    `target` is its HOST:PORT; `output` its stdout+stderr lines so far.
    """

    def __init__(self, binary, args=(), memory_bytes=ENV_SERVER_MEMORY, nofile=None):
        if not pathlib.Path(binary).exists():
            pytest.skip(f"{binary} not built (set AEROPILOT_BIN_DIR to the directory holding it)")
        self.memory_bytes = memory_bytes
        self.cgroup = MemoryCgroup(memory_bytes)
        self.memory_mode = f"cgroup v{self.cgroup.version}" if self.cgroup.usable else "RLIMIT_AS"
        cgroup = self.cgroup

        def limit_child():
            if cgroup.usable:
                cgroup.add_self()
            else:
                resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
            if nofile is not None:
                resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))

        env = dict(os.environ)
        if not cgroup.usable:
            env["MALLOC_ARENA_MAX"] = "2"  # address space, not memory, is what RLIMIT_AS counts
        self.process = subprocess.Popen(
            [str(binary), "--address", "127.0.0.1:0", *args], stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, preexec_fn=limit_child, env=env)
        self._reader = ServerOutput(self.process)
        self.output = self._reader.lines
        self.target = self._reader.wait_listening(_START_TIMEOUT_S)
        if self.target is None:
            self.stop()
            raise RuntimeError(f"{binary} did not print 'listening on HOST:PORT':\n" + self.log())

    def log(self):
        return "".join(self.output)

    def alive(self):
        return self.process.poll() is None

    def rss_bytes(self):
        """Resident set size now (from /proc), whatever the limit mode."""
        with open(f"/proc/{self.process.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
        return 0

    def oom_killed(self):
        return self.cgroup.usable and self.cgroup.oom_kills() > 0

    def describe(self):
        """One line for assertion messages: mode, state, memory."""
        state = "alive" if self.alive() else f"exited {self.process.returncode}"
        rss = self.rss_bytes() if self.alive() else 0
        return (f"{self.memory_mode} limit {self.memory_bytes >> 20} MiB, {state}, "
                f"rss {rss >> 20} MiB, oom kills {self.cgroup.oom_kills() if self.cgroup.usable else 'n/a'}")

    def stop(self, timeout=20):
        """SIGTERM, then the exit code (killed after `timeout` s)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._reader.join(timeout=5)
        self.cgroup.remove()
        return self.process.returncode


def wait_for(predicate, timeout=5.0):
    """Polls `predicate` until it holds (True) or `timeout` seconds pass (False)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True
