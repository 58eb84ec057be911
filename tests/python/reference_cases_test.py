"""The six public reference episodes, flown through the server from Python,
reproduce the independent implementation within cases.json's tolerances."""
import csv

import numpy as np
import pytest

import aeropilot

from conftest import REFERENCE_DIR

CASES = ["pub01_nominal", "pub02_high_alpha", "pub03_low_q", "pub04_unshaped",
         "pub05_gain_ramp", "pub06_aero_perturbed"]


def read_reference(case):
    with open(REFERENCE_DIR / case["file"]) as f:
        rows = list(csv.DictReader(f))
    return {key: np.array([float(r[key]) if r[key] else np.nan for r in rows])
            for key in rows[0]}


def fly(target, case):
    options = {key: case[key] for key in ("alpha0_deg", "mach0", "h0_m", "command_mps2",
                                          "reward", "substeps", "aero_scale")}
    gains = case["gains"] if case["gains_mode"] == "per_step" else [case["gains"]] * 200
    with aeropilot.AirframeEnv(target) as env:
        _, info = env.reset(seed=0, options=options)
        infos, rewards = [info], []
        for k, action in enumerate(gains):
            _, reward, terminated, truncated, info = env.step(action)
            assert not terminated
            assert truncated == (k == 199)
            infos.append(info)
            rewards.append(reward)
    return {key: np.array([i[key] for i in infos]) for key in ("t", "alpha", "az", "az_ref")}, \
        np.array(rewards)


@pytest.mark.parametrize("case_id", CASES)
def test_reference_case(target, reference_cases, case_id):
    case = reference_cases[case_id]
    tol = case["tolerance"]
    ours, rewards = fly(target, case)
    ref = read_reference(case)
    np.testing.assert_allclose(ours["t"], ref["t"], atol=1e-12)
    assert np.max(np.abs(ours["az"] - ref["az"])) <= tol["az_mps2"]
    assert np.max(np.abs(ours["alpha"] - ref["alpha"])) <= tol["alpha_rad"]
    assert np.max(np.abs(ours["az_ref"] - ref["az_ref"])) <= tol["az_mps2"]
    np.testing.assert_allclose(rewards, ref["reward"][1:], rtol=1e-6, atol=1e-9)
    total = rewards.sum()
    assert abs(total - case["return"]) <= max(tol["return_abs"], tol["return_rel"] * abs(case["return"])), \
        f"return {total} vs reference {case['return']}"


def test_unshaped_reward_differs_from_shaped(target, reference_cases):
    """The reward variant is honoured: pub01 scored against a_zc is far worse."""
    case = dict(reference_cases["pub01_nominal"])
    _, shaped = fly(target, case)
    case["reward"] = "unshaped"
    ours, unshaped = fly(target, case)
    assert np.all(ours["az_ref"] == case["command_mps2"])
    assert unshaped.sum() < shaped.sum() - 1.0
