"""python -m aeropilot.fly: the README's main job."""
import re
import subprocess
import sys

import numpy as np

import aeropilot



def run_fly(*args):
    # sys.executable is the project's venv, where the package is installed.
    return subprocess.run([sys.executable, "-m", "aeropilot.fly", *args],
                          capture_output=True, text=True, timeout=120)


def test_fly_prints_the_returns_of_its_episodes(target):
    done = run_fly("--target", target, "--episodes", "3", "--gains", "1.2,0.01,5,-0.25",
                   "--seed", "5")
    assert done.returncode == 0, done.stderr
    returns = [float(x) for x in re.findall(r"->\s+return\s+(-?[\d.]+)", done.stdout)]
    assert len(returns) == 3, done.stdout
    # The same episodes flown here give the same returns.
    with aeropilot.AirframeEnv(target) as env:
        for k, printed in enumerate(returns):
            env.reset(seed=5 + k)
            total, truncated = 0.0, False
            while not truncated:
                _, reward, terminated, truncated, _ = env.step(np.array([1.2, 0.01, 5, -0.25]))
                total += reward
                assert not terminated
            assert abs(total - printed) < 1e-5
    assert "mean return" in done.stdout


def test_fly_reference_start_matches_pub01(target, reference_cases):
    done = run_fly("--target", target, "--episodes", "1", "--alpha0-deg", "0", "--mach0", "3",
                   "--h0-m", "10000")
    assert done.returncode == 0, done.stderr
    printed = float(re.search(r"->\s+return\s+(-?[\d.]+)", done.stdout).group(1))
    assert abs(printed - reference_cases["pub01_nominal"]["return"]) < 1e-5


def test_fly_reports_bad_arguments_and_unreachable_servers():
    done = run_fly("--gains", "1,2,3")
    assert done.returncode == 2 and "4 gains" in done.stderr
    done = run_fly("--target", "127.0.0.1:1", "--episodes", "1")
    assert done.returncode == 1 and "127.0.0.1:1" in done.stderr
