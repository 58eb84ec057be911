"""aeropilot-eval against a real aeropilot-eval-server: report.json with the
required keys, the Markdown summary and the PNG figures; bad --policy values."""
import json
import os
import pathlib
import re
import subprocess
import sys
import threading

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
BIN_DIR = pathlib.Path(os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
EVAL_SERVER = BIN_DIR / "aeropilot-eval-server"
_LISTENING = re.compile(r"listening on (\S+):(\d+)")


@pytest.fixture(scope="module")
def eval_server():
    if not EVAL_SERVER.exists():
        pytest.skip(f"{EVAL_SERVER} not built (set AEROPILOT_BIN_DIR to the directory holding it)")
    proc = subprocess.Popen([str(EVAL_SERVER), "--address", "127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    found, target, output = threading.Event(), [], []

    def read():
        for line in proc.stdout:
            output.append(line)
            m = _LISTENING.search(line)
            if m and not target:
                target.append(f"{m.group(1)}:{m.group(2)}")
                found.set()
        found.set()

    threading.Thread(target=read, daemon=True).start()
    assert found.wait(20) and target, "eval server did not start:\n" + "".join(output)
    yield target[0]
    proc.terminate()
    assert proc.wait(timeout=15) == 0, "eval server did not exit cleanly:\n" + "".join(output)


def run_cli(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO / "client" / "python") + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "aeropilot.evaluation", *args], env=env,
                          capture_output=True, text=True, timeout=300)


def test_report_has_the_required_keys(eval_server, tmp_path):
    out = tmp_path / "report"
    r = run_cli("--target", eval_server, "--policy", "baseline",
                "--policy", "const=gains:1.2,0.01,5,-0.25", "--out", str(out),
                "--count", "20", "--samples", "20", "--bundle-samples", "5",
                "--figure-scenarios", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert list(report["policies"]) == ["baseline", "const"]
    for name, p in report["policies"].items():
        for key in ("median_return", "fraction_stable"):
            assert isinstance(p["evaluate"][key], float), (name, key)
            assert isinstance(p["robustness"][key], float), (name, key)
        assert p["evaluate"]["episodes"] == 20
        assert [m["height_m"] for m in p["margins"]] == [6000.0, 8000.0, 10000.0]
        for m in p["margins"]:
            assert set(m) >= {"height_m", "gm_db", "pm_deg", "gm_pass", "pm_pass"}
            assert m["gm_pass"] is True and m["pm_pass"] is True, (name, m)
    # The classical design gives up reward for margins: constant gains score better.
    assert (report["policies"]["const"]["evaluate"]["median_return"]
            > report["policies"]["baseline"]["evaluate"]["median_return"])
    summary = (out / "summary.md").read_text()
    assert "| `baseline` |" in summary and "| `const` |" in summary
    for fig in report["figures"]:
        data = (out / fig).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", fig
    assert {"responses.png", "metrics_table.png", "margins_baseline.png",
            "uncertainty_const.png"} <= set(report["figures"])


def test_bad_policy_is_refused_with_the_reason(eval_server, tmp_path):
    r = run_cli("--target", eval_server, "--policy", "gains:1,2,3", "--out", str(tmp_path))
    assert r.returncode == 2
    assert "needs 4 comma-separated values" in r.stderr
    r = run_cli("--target", eval_server, "--policy", str(tmp_path / "missing.apck"),
                "--out", str(tmp_path))
    assert r.returncode == 2
    assert "not 'baseline'" in r.stderr


def test_server_errors_reach_the_user(eval_server, tmp_path):
    bad = tmp_path / "bad.apck"
    bad.write_bytes(b"not a checkpoint")
    r = run_cli("--target", eval_server, "--policy", str(bad), "--out", str(tmp_path / "o"),
                "--count", "2", "--quiet")
    assert r.returncode == 1
    assert "INVALID_ARGUMENT" in r.stderr and "policy.checkpoint" in r.stderr
