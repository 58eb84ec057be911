"""Stable-Baselines3's own env checker on the registered ids, when SB3 is
installed in the interpreter running the suite (it is not in the default venv:
docs/python.md, "Stable-Baselines3", says how to make one that has it)."""
import warnings

import gymnasium
import pytest

import aeropilot

@pytest.fixture
def sb3_env_checker():
    # Inside the tests, so that a suite without SB3 reports them skipped (a
    # module-level skip leaves pytest nothing collected: exit code 5).
    return pytest.importorskip(
        "stable_baselines3.common.env_checker",
        reason="stable-baselines3 is not installed here (docs/python.md, Stable-Baselines3)")


@pytest.mark.parametrize("env_id", sorted(aeropilot.ENV_IDS))
def test_sb3_check_env_passes_with_warnings_as_errors(sb3_env_checker, target, env_id):
    env = gymnasium.make(env_id, target=target)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            sb3_env_checker.check_env(env.unwrapped)
    finally:
        env.close()
