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

from conftest import eval_server  # noqa: F401 (a fixture)

REPO = pathlib.Path(__file__).resolve().parents[2]
BIN_DIR = pathlib.Path(os.environ.get("AEROPILOT_BIN_DIR", REPO / "build" / "bin"))
EVALUATE = BIN_DIR / "aeropilot-evaluate"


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
        # Gains and tables are asked every step; the report says so, and the limit it used.
        assert p["decision_interval"] == 1 and p["margins_decision_interval"] == 1
        assert p["evaluate"]["default_alpha_limit_deg"] == 90.0
        assert [m["height_m"] for m in p["margins"]] == [6000.0, 8000.0, 10000.0]
        for m in p["margins"]:
            assert set(m) >= {"height_m", "gm_db", "pm_deg", "gm_pass", "pm_pass"}
            assert m["gm_pass"] is True and m["pm_pass"] is True, (name, m)
            assert m["pm_reliable"] is True and m["pm_verdict_basis"] == "nonlinear", (name, m)
    # The classical design gives up reward for margins: constant gains score better.
    assert (report["policies"]["const"]["evaluate"]["median_return"]
            > report["policies"]["baseline"]["evaluate"]["median_return"])
    summary = (out / "summary.md").read_text()
    assert "| `baseline` | 1 |" in summary and "| `const` | 1 |" in summary
    assert "exceeds 90 deg" in summary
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


def test_the_decision_interval_can_be_set_for_every_policy(eval_server, tmp_path):
    out = tmp_path / "report"
    r = run_cli("--target", eval_server, "--policy", "gains:1.2,0.01,5,-0.25", "--out", str(out),
                "--count", "2", "--samples", "2", "--bundle-samples", "2", "--figure-scenarios", "1",
                "--heights", "8000", "--decision-interval", "10", "--quiet")
    assert r.returncode == 0, r.stderr
    p = json.loads((out / "report.json").read_text())["policies"]["gains:1.2,0.01,5,-0.25"]
    assert p["decision_interval"] == 10 and p["robustness"]["decision_interval"] == 10
    assert p["margins_decision_interval"] == 10
    r = run_cli("--target", eval_server, "--policy", "baseline", "--out", str(out),
                "--decision-interval", "0")
    assert r.returncode == 2 and "--decision-interval: must be at least 1" in r.stderr


def test_server_errors_reach_the_user(eval_server, tmp_path):
    bad = tmp_path / "bad.apck"
    bad.write_bytes(b"not a checkpoint")
    r = run_cli("--target", eval_server, "--policy", str(bad), "--out", str(tmp_path / "o"),
                "--count", "2", "--quiet")
    assert r.returncode == 1
    assert "INVALID_ARGUMENT" in r.stderr and "policy.checkpoint" in r.stderr


def test_the_cpp_client_flies_the_projects_evaluation_starts(eval_server, tmp_path):
    """aeropilot-evaluate: starts with env seeds --seed + i and the trainer's divergence
    rule; the first start's return is the removed aeropilot-policy-eval's (measured with the
    build of that time, -march=native: equal here to 1e-12 relative at the fixed x86-64-v3)."""
    if not EVALUATE.exists():
        pytest.skip(f"{EVALUATE} not built")
    out = tmp_path / "eval.json"
    r = subprocess.run([str(EVALUATE), "--address", eval_server, "--gains", "1.2,0.01,5,-0.25",
                        "--count", "4", "--episodes", "--out", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    rep = json.loads(out.read_text())
    assert [e["seed"] for e in rep["per_episode"]] == [1000000, 1000001, 1000002, 1000003]
    assert rep["per_episode"][0]["return"] == pytest.approx(-15.003559143397075, rel=1e-12, abs=0)
    assert rep["decision_interval"] == 1
    assert rep["divergence"] == {"alpha_limit_deg": 60.0, "reward_floor": -10.0,
                                 "diverged_step_reward": -10.0}
    assert set(rep["metrics"]["episode_return"]) == {"median", "p10", "p90", "worst", "mean"}
    r = subprocess.run([str(EVALUATE), "--address", eval_server, "--gains", "1,2,3"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--gains: need 4 comma-separated values" in r.stderr
    r = subprocess.run([str(EVALUATE), "--address", eval_server, "--baseline", "--count", "2",
                        "--alpha-limit-deg", "500"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert ".alpha_limit_deg: 500 is outside [1, 180]" in r.stderr
