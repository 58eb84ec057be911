"""Fixtures: an aeropilot-env-server on a free loopback port.

The package under test is the one installed in the interpreter running pytest
(the project's venv, AEROPILOT_PYTHON; the build reinstalls it on every change).
The server binary is looked up in $AEROPILOT_BIN_DIR (default: the repository's
build/bin). Tests skip, saying why, only when that binary does not exist.
"""
import json
import os
import pathlib
import subprocess
import sys
import time

import pytest

import aeropilot

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "support"))
from server_output import ServerOutput  # noqa: E402 (after the path it needs)

BIN_DIR = pathlib.Path(os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
SERVER = BIN_DIR / "aeropilot-env-server"
EVAL_SERVER = BIN_DIR / "aeropilot-eval-server"
EVALUATE = BIN_DIR / "aeropilot-evaluate"
REFERENCE_DIR = pathlib.Path(os.environ.get("AEROPILOT_REFERENCE_DIR",
                                            REPO / "tests" / "data" / "reference"))
_START_TIMEOUT_S = 20.0


class ServerProcess:
    """A running aeropilot-env-server on `address`; ``target`` is its HOST:PORT (or unix:PATH)."""

    def __init__(self, args=(), address="127.0.0.1:0"):
        self.process = subprocess.Popen(
            [str(SERVER), "--address", address, *args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self._reader = ServerOutput(self.process)
        self.output = self._reader.lines
        self.target = self._reader.wait_listening(_START_TIMEOUT_S)
        if self.target is None:
            self.stop()
            raise RuntimeError(f"{SERVER} did not print 'listening on HOST:PORT':\n"
                               + self._reader.text())

    def alive(self):
        return self.process.poll() is None

    def stop(self):
        """SIGTERM, then the exit code (killed after 10 s)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._reader.join(timeout=5)
        return self.process.returncode


def wait_for(predicate, timeout=5.0):
    """Polls `predicate` until it holds (True) or `timeout` seconds pass (False)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


@pytest.fixture(scope="session")
def server():
    if not SERVER.exists():
        pytest.skip(f"{SERVER} not built (set AEROPILOT_BIN_DIR to the directory holding it)")
    proc = ServerProcess()
    yield proc
    code = proc.stop()
    assert code == 0, "env server did not exit cleanly on SIGTERM:\n" + "".join(proc.output)


@pytest.fixture
def target(server):
    assert server.alive(), "env server died:\n" + "".join(server.output)
    yield server.target
    assert server.alive(), "env server died during the test:\n" + "".join(server.output)


@pytest.fixture(scope="session")
def reference_cases():
    path = REFERENCE_DIR / "cases.json"
    assert path.exists(), f"{path} missing: the reference set is committed under tests/data/reference"
    with open(path) as f:
        return {case["id"]: case for case in json.load(f)["cases"]}


@pytest.fixture(params=["unary", "session"])
def env(request, target):
    """An AirframeEnv over each transport."""
    with aeropilot.AirframeEnv(target, transport=request.param) as e:
        yield e


@pytest.fixture(scope="module")
def eval_server():
    if not EVAL_SERVER.exists():
        pytest.skip(f"{EVAL_SERVER} not built (set AEROPILOT_BIN_DIR to the directory holding it)")
    proc = subprocess.Popen([str(EVAL_SERVER), "--address", "127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output = ServerOutput(proc)
    target = output.wait_listening(_START_TIMEOUT_S)
    assert target, "eval server did not start:\n" + output.text()
    yield target
    proc.terminate()
    assert proc.wait(timeout=15) == 0, "eval server did not exit cleanly:\n" + output.text()
