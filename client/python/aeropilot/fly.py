"""Flies a few episodes with constant autopilot gains, or a trained actor, and prints their returns.

    python -m aeropilot.fly --target 127.0.0.1:50051 --episodes 3 --gains 1.2,0.01,5,-0.25
    python -m aeropilot.fly --target 127.0.0.1:50051 --policy runs/x/best_actor.apck

A policy is asked for an action every ``decision_interval`` control steps (the
checkpoint's, as trained; ``--decision-interval`` overrides it) and the action
is held in between.

Initial conditions not given on the command line are drawn from the envelope
with the episode seeds (--seed, then seed + 1, ...), so a run is repeatable.
"""
import argparse
import sys

import numpy as np

from aeropilot.channel import ClientSecurity
from aeropilot.env import AirframeEnv
from aeropilot.errors import EnvError
from aeropilot.checkpoint import CheckpointError
from aeropilot.policy import Policy


def _gains(text):
    try:
        gains = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 4 comma-separated numbers, got {text!r}")
    if len(gains) != 4:
        raise argparse.ArgumentTypeError(f"expected 4 gains K_DC,K_A,K_I,K_g, got {len(gains)}")
    return gains


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python -m aeropilot.fly", description=__doc__.split("\n")[0])
    p.add_argument("--target", default="localhost:50051", help="env server HOST:PORT")
    p.add_argument("--episodes", type=int, default=3, help="number of episodes")
    p.add_argument("--gains", type=_gains, default=[1.2, 0.01, 5.0, -0.25],
                   help="K_DC,K_A,K_I,K_g held constant (default 1.2,0.01,5,-0.25)")
    p.add_argument("--policy", help="a policy checkpoint (.apck) to fly instead of --gains")
    p.add_argument("--decision-interval", type=int,
                   help="control steps each policy action is held (default: the checkpoint's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument("--alpha0-deg", type=float, help="initial angle of attack (else drawn)")
    p.add_argument("--mach0", type=float, help="initial Mach (else drawn)")
    p.add_argument("--h0-m", type=float, help="initial height [m] (else drawn)")
    p.add_argument("--command-mps2", type=float, help="step command a_zc [m/s^2]")
    p.add_argument("--reward", choices=["shaped", "unshaped"], help="reward variant")
    p.add_argument("--substeps", type=int, help="RK4 substeps per 0.01 s step")
    security = p.add_argument_group("security (as the C++ clients' flags)")
    security.add_argument("--tls", action="store_true", help="TLS with the system roots")
    security.add_argument("--tls-ca", help="PEM CA bundle the server certificate must chain to")
    security.add_argument("--tls-cert", help="PEM client certificate (mTLS)")
    security.add_argument("--tls-key", help="PEM key of the client certificate")
    security.add_argument("--tls-server-name", help="expected name in the server certificate")
    security.add_argument("--auth-token", help="bearer token")
    security.add_argument("--auth-token-file", help="file holding the bearer token")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error("--episodes must be at least 1")
    if args.decision_interval is not None and args.decision_interval < 1:
        p.error("--decision-interval must be at least 1")
    return args


def fly_episode(env, gains, seed):
    """Runs one episode to its end; returns (return, steps, start info, last info, terminated)."""
    _, start = env.reset(seed=seed)
    total, steps, terminated, truncated, info = 0.0, 0, False, False, start
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(gains)
        total += reward
        steps += 1
    return total, steps, start, info, terminated


def fly_policy(env, policy, seed=None, options=None, decision_interval=None):
    """Runs one episode of ``env`` (an AirframeEnv in the policy's action mode)
    with ``policy``, asked at the first step and then every
    ``decision_interval`` steps (default: ``policy.decision_interval``), its
    action held in between. Returns (return, steps, start info, last info, terminated)."""
    interval = policy.decision_interval if decision_interval is None else int(decision_interval)
    if interval < 1:
        raise ValueError(f"decision_interval: expected an integer >= 1, got {decision_interval!r}")
    if env.action_mode != policy.action_mode:
        raise ValueError(f"policy: trained in {policy.action_mode!r} mode, the env is in "
                         f"{env.action_mode!r} mode")
    obs, start = env.reset(seed=seed, options=options)
    total, steps, terminated, truncated, info = 0.0, 0, False, False, start
    while not (terminated or truncated):
        if steps % interval == 0:
            action = env.to_action(policy.act(obs))
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
    return total, steps, start, info, terminated


def main(argv=None):
    args = parse_args(argv)
    defaults = {key: value for key, value in (
        ("alpha0_deg", args.alpha0_deg), ("mach0", args.mach0), ("h0_m", args.h0_m),
        ("command_mps2", args.command_mps2), ("reward", args.reward),
        ("substeps", args.substeps)) if value is not None}
    gains = np.array(args.gains)
    security = ClientSecurity(tls=args.tls, tls_ca=args.tls_ca, tls_cert=args.tls_cert,
                              tls_key=args.tls_key, tls_server_name=args.tls_server_name,
                              auth_token=args.auth_token, auth_token_file=args.auth_token_file)
    returns = []
    try:
        policy = Policy.load(args.policy) if args.policy else None
    except (OSError, CheckpointError) as error:
        print(f"aeropilot.fly: --policy: {error}", file=sys.stderr)
        return 2
    try:
        mode = policy.action_mode if policy else "gains"
        with AirframeEnv(args.target, security=security, action_mode=mode, **defaults) as env:
            what = (f"policy {args.policy} ({policy.action_mode} mode, decision interval "
                    f"{args.decision_interval or policy.decision_interval})" if policy else
                    f"gains K_DC,K_A,K_I,K_g = {','.join(f'{g:g}' for g in gains)}")
            print(f"{what}; server {env.server_spec.server_version or '?'} at {args.target}")
            for k in range(args.episodes):
                if policy:
                    total, steps, start, last, terminated = fly_policy(
                        env, policy, args.seed + k, decision_interval=args.decision_interval)
                else:
                    total, steps, start, last, terminated = fly_episode(env, gains, args.seed + k)
                end = "terminated (diverged)" if terminated else "truncated"
                print(f"episode {k}: seed {start['seed']}  alpha0 {np.degrees(start['alpha']):+7.2f} deg"
                      f"  Mach {start['mach']:.3f}  h {start['h']:8.1f} m  ->  return {total:12.6f}"
                      f"  ({steps} steps, {end}, final a_z {last['az']:8.2f} m/s^2)")
                returns.append(total)
    except EnvError as error:
        print(f"aeropilot.fly: {error}", file=sys.stderr)
        return 1
    except ValueError as error:  # a bad security setting
        print(f"aeropilot.fly: {error}", file=sys.stderr)
        return 2
    print(f"mean return {np.mean(returns):.6f} over {len(returns)} episodes "
          f"(median {np.median(returns):.6f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
