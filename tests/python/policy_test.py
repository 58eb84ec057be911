"""aeropilot.Policy: the numpy forward pass of docs/checkpoint-format.md, its
rejection of malformed checkpoints, and agreement with the C++ Policy
(the eval service flying the same checkpoint: aeropilot-evaluate)."""
import json
import math
import struct
import subprocess

import numpy as np
import pytest

import aeropilot
from aeropilot import checkpoint

from conftest import EVALUATE, eval_server  # noqa: F401 (a fixture)
# Sign-aware linear map of the default recipe (docs/checkpoint-format.md).
GAINS_MAP = [{"name": "K_DC", "low": 0.0, "high": 3.0, "scale": "linear"},
             {"name": "K_A", "low": 0.0, "high": 0.05, "scale": "linear"},
             {"name": "K_I", "low": 0.0, "high": 100.0, "scale": "linear"},
             {"name": "K_g", "low": -2.0, "high": 0.0, "scale": "linear"}]
PAPER_SCALE = [math.radians(20.0), 4.0, 14000.0]
NOMINAL = np.array([1.2, 0.01, 5.0, -0.25])


def policy_bytes(layers, weights, biases, action_map=GAINS_MAP, offset=None, scale=PAPER_SCALE,
                 action_mode="gains", kind="aeropilot.policy"):
    tensors = {}
    for l, (w, b) in enumerate(zip(weights, biases)):
        tensors[f"actor/w{l}"] = np.asarray(w, dtype=np.float32)
        tensors[f"actor/b{l}"] = np.asarray(b, dtype=np.float32)
    metadata = {"kind": kind, "policy": {
        "layers": layers, "hidden_activation": "relu", "output_activation": "tanh",
        "normalisation": {"offset": offset or [0.0] * layers[0], "scale": scale},
        "action_map": action_map, "action_mode": action_mode, "info": {"test": True}}}
    return checkpoint.serialize(metadata, tensors)


def near_nominal_policy(seed=0, hidden=16):
    """A 3-hidden-4 actor whose gains vary a little with the state around NOMINAL."""
    rng = np.random.default_rng(seed)
    low = np.array([d["low"] for d in GAINS_MAP])
    high = np.array([d["high"] for d in GAINS_MAP])
    u0 = 2.0 * (NOMINAL - low) / (high - low) - 1.0
    w0 = rng.normal(0.0, 0.5, (hidden, 3))
    b0 = rng.normal(0.0, 0.1, hidden)
    w1 = rng.normal(0.0, 0.01, (4, hidden))
    return [3, hidden, 4], [w0, w1], [b0, np.arctanh(u0)]


def test_forward_pass_matches_the_documented_formula():
    rng = np.random.default_rng(1)
    layers = [3, 5, 4, 4]
    weights = [rng.normal(size=(layers[l + 1], layers[l])) for l in range(3)]
    biases = [rng.normal(size=layers[l + 1]) for l in range(3)]
    action_map = GAINS_MAP[:3] + [{"name": "K_g", "low": -2.0, "high": -0.1, "scale": "log"}]
    policy = aeropilot.Policy.from_bytes(policy_bytes(layers, weights, biases, action_map))
    assert policy.layers == layers and policy.action_mode == "gains"
    assert policy.info == {"test": True}
    obs = np.array([[0.1, 3.0, 10000.0], [-0.3, 2.2, 13000.0], [0.0, 4.0, 6000.0]])
    # The formula of docs/checkpoint-format.md, written out in float64.
    for o, a in zip(obs, policy.act(obs)):
        x = o / np.array(PAPER_SCALE)
        for l in range(3):
            x = weights[l].astype(np.float32).astype(np.float64) @ x + \
                biases[l].astype(np.float32).astype(np.float64)
            x = np.tanh(x) if l == 2 else np.maximum(x, 0.0)
        s = (x + 1.0) / 2.0
        expected = [d["low"] + (d["high"] - d["low"]) * s[i] for i, d in enumerate(GAINS_MAP[:3])]
        expected.append(-math.exp(math.log(2.0) + (math.log(0.1) - math.log(2.0)) * s[3]))
        np.testing.assert_allclose(a, expected, rtol=1e-5)
        np.testing.assert_allclose(policy(o), a)  # single observation, same answer


def test_unsquash_is_the_action_map_alone():
    action_map = GAINS_MAP[:3] + [{"name": "K_g", "low": -2.0, "high": -0.1, "scale": "log"}]
    policy = aeropilot.Policy.from_bytes(policy_bytes(*near_nominal_policy(), action_map))
    obs = np.array([[0.1, 3.0, 10000.0], [-0.3, 2.2, 13000.0]])
    np.testing.assert_array_equal(policy.unsquash(policy.squashed(obs)), policy.act(obs))
    # u = -1, 0, 1: the low bound, the middle (geometric for a log scale), the high bound.
    gains = policy.unsquash(np.array([[-1.0] * 4, [0.0] * 4, [1.0] * 4]))
    np.testing.assert_allclose(gains[:, 0], [0.0, 1.5, 3.0])
    np.testing.assert_allclose(gains[:, 3], [-2.0, -math.sqrt(0.2), -0.1])


def test_load_from_file_and_trainer_state_kind(tmp_path):
    layers, weights, biases = near_nominal_policy()
    path = tmp_path / "state.apck"
    path.write_bytes(policy_bytes(layers, weights, biases, kind="aeropilot.trainer_state"))
    policy = aeropilot.Policy.load(path)
    np.testing.assert_allclose(policy.act([0.0, 3.0, 10000.0]), NOMINAL, rtol=0.05)


def corrupt(data, at, value):
    data = bytearray(data)
    data[at:at + len(value)] = value
    return bytes(data)


def test_malformed_checkpoints_are_rejected_with_the_reason():
    layers, weights, biases = near_nominal_policy()
    good = policy_bytes(layers, weights, biases)
    (header_len,) = struct.unpack("<Q", good[8:16])
    header = json.loads(good[16:16 + header_len])
    cases = {
        "bad magic": b"NOTACKPT" + good[8:],
        "truncated header": good[:16 + header_len // 2],
        "runs past the end": good[:-4],
    }
    for reason, data in cases.items():
        with pytest.raises(aeropilot.CheckpointError, match=reason):
            aeropilot.Policy.from_bytes(data)
    header["version"] = 2
    with pytest.raises(aeropilot.CheckpointError, match="version"):
        aeropilot.Policy.from_bytes(checkpoint.MAGIC + struct.pack("<Q", header_len)
                                    + json.dumps(header).encode()[:header_len].ljust(header_len)
                                    + good[16 + header_len:])
    with pytest.raises(aeropilot.CheckpointError, match="actor/w1"):
        aeropilot.Policy.from_bytes(policy_bytes([3, 16, 4], weights[:1] + [weights[1][:3]], biases))
    with pytest.raises(aeropilot.CheckpointError, match="action_map"):
        aeropilot.Policy.from_bytes(policy_bytes(layers, weights, biases, GAINS_MAP[:3]))
    with pytest.raises(aeropilot.CheckpointError, match="kind"):
        aeropilot.Policy.from_bytes(policy_bytes(layers, weights, biases, kind="something"))
    policy = aeropilot.Policy.from_bytes(good)
    with pytest.raises(ValueError, match="observation"):
        policy.act([1.0, 2.0])


def test_python_policy_flies_like_the_cpp_policy(target, eval_server, tmp_path):
    """The numpy actor flown through the env server scores what the C++ Policy
    scores in the eval service on the same starts (same options: the eval
    client's divergence rule, which a stable policy never triggers)."""
    layers, weights, biases = near_nominal_policy(seed=3)
    path = tmp_path / "actor.apck"
    path.write_bytes(policy_bytes(layers, weights, biases))
    report_path = tmp_path / "eval.json"
    done = subprocess.run([str(EVALUATE), "--address", eval_server, "--checkpoint", str(path),
                           "--count", "3", "--seed", "500", "--episodes", "--out", str(report_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    report = json.loads(report_path.read_text())
    assert report["decision_interval"] == 1
    policy = aeropilot.Policy.load(path)
    with aeropilot.AirframeEnv(target) as env:
        assert len(report["per_episode"]) == 3
        for episode in report["per_episode"]:
            obs, _ = env.reset(seed=episode["seed"])
            total, actions, truncated = 0.0, [], False
            while not truncated:
                action = policy.act(obs)
                actions.append(action)
                obs, reward, terminated, truncated, _ = env.step(action)
                assert not terminated
                total += reward
            assert total == pytest.approx(episode["return"], rel=1e-5)
            # The state-dependent gains really vary (not a constant in disguise).
            assert np.ptp(np.array(actions), axis=0).max() > 1e-6


def versioned(format_version=None, decision_interval=None):
    """policy_bytes of near_nominal_policy with metadata.format_version and
    policy.decision_interval set (None: left out)."""
    layers, weights, biases = near_nominal_policy()
    metadata, tensors = checkpoint.parse(policy_bytes(layers, weights, biases))
    if format_version is not None:
        metadata["format_version"] = format_version
    if decision_interval is not None:
        metadata["policy"]["decision_interval"] = decision_interval
    return checkpoint.serialize(metadata, tensors)


def test_decision_interval_of_format_versions_1_and_2(tmp_path):
    assert aeropilot.Policy.from_bytes(versioned()).decision_interval == 1  # no version: 1
    assert aeropilot.Policy.from_bytes(versioned(1)).decision_interval == 1
    path = tmp_path / "v2.apck"
    path.write_bytes(versioned(2, 10))
    policy = aeropilot.Policy.load(path)
    assert policy.decision_interval == 10 and "decision_interval=10" in repr(policy)
    with pytest.raises(aeropilot.CheckpointError, match="policy.decision_interval"):
        aeropilot.Policy.from_bytes(versioned(2))  # version 2 requires it
    for bad in (0, -3, 2.5, True, "10"):
        with pytest.raises(aeropilot.CheckpointError, match="policy.decision_interval"):
            aeropilot.Policy.from_bytes(versioned(2, bad))
    with pytest.raises(aeropilot.CheckpointError,
                       match=r"metadata.format_version: 3 is not supported \(this reader knows 1..2\)"):
        aeropilot.Policy.from_bytes(versioned(3, 10))


def test_fly_policy_holds_each_action_for_the_decision_interval(target):
    """The actor is asked at steps 0, k, 2k, ... only: count its calls, and check
    the flown return against holding by hand."""
    policy = aeropilot.Policy.from_bytes(versioned(2, 10))
    calls = []
    original = policy.act
    policy.act = lambda obs: calls.append(obs) or original(obs)
    with aeropilot.AirframeEnv(target) as env:
        total, steps, _, _, terminated = aeropilot.fly_policy(env, policy, seed=3)
        assert (steps, terminated) == (200, False) and len(calls) == 20
        obs, _ = env.reset(seed=3)
        by_hand = 0.0
        for k in range(200):
            if k % 10 == 0:
                action = original(obs)
            obs, reward, *_ = env.step(action)
            by_hand += reward
        assert total == by_hand
        calls.clear()
        every_step, *_ = aeropilot.fly_policy(env, policy, seed=3, decision_interval=1)
        assert len(calls) == 200 and every_step != total
    with aeropilot.AirframeEnv(target, normalize_actions=True) as env:
        assert aeropilot.fly_policy(env, policy, seed=3)[0] == pytest.approx(total, rel=1e-6)
