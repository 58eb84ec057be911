"""Trains Stable-Baselines3's TD3 on aeropilot/Airframe-v0 through a remote env server.

    .venv/bin/pip install "./client/python[sb3]"     # stable-baselines3 and torch (see docs/python.md)
    build/bin/aeropilot-env-server --address 127.0.0.1:50051 &
    .venv/bin/python examples/sb3_td3.py --target 127.0.0.1:50051 --steps 50000 --out runs/sb3_td3

Runs SB3's own env checker first, then trains TD3 (gains mode, actions normalised to
[-1, 1]; the reward conventions of docs/results.md: each step's reward floored at -10, an
episode past |alpha| 60 deg ends with -10 per remaining step), and flies the final actor
deterministically from 20 seeded starts (seeds 1000000..1000019, initial conditions drawn by
the server from each seed), printing the training time and the median return.
--compare-policy flies a checkpoint of the C++ trainer from the same starts (at its decision
interval) for the figure beside it.
"""
import argparse
import time

import gymnasium
import numpy as np

import aeropilot

# docs/results.md's conventions, as the trainer's divergence: section maps them.
RESULTS_CONVENTIONS = {"alpha_limit_deg": 60.0, "reward_floor": -10.0,
                       "diverged_step_reward": -10.0}
EVAL_SEED = 1000000


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--target", default="127.0.0.1:50051")
    p.add_argument("--steps", type=int, default=50000, help="environment steps of training")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--out", help="directory for the SB3 model (model.zip)")
    p.add_argument("--compare-policy", help="an aeropilot-train checkpoint to fly on the same starts")
    p.add_argument("--compare-decision-interval", type=int,
                   help="override the checkpoint's decision interval (a format-1 file says 1 "
                        "even when it was trained with action_repeat 10)")
    args = p.parse_args()

    from stable_baselines3 import TD3
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.noise import NormalActionNoise

    env = gymnasium.make("aeropilot/Airframe-v0", target=args.target, **RESULTS_CONVENTIONS)
    check_env(env.unwrapped)  # SB3's own checker (raises on a failure)
    n = env.action_space.shape[0]
    model = TD3("MlpPolicy", env, seed=args.seed, verbose=0, learning_starts=1000,
                action_noise=NormalActionNoise(np.zeros(n), 0.1 * np.ones(n)))
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    seconds = time.perf_counter() - t0
    if args.out:
        model.save(f"{args.out}/model")

    returns = []
    for k in range(args.eval_episodes):
        obs, _ = env.reset(seed=EVAL_SEED + k)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
    env.close()
    print(f"TD3: {args.steps} steps in {seconds:.0f} s; median return over "
          f"{len(returns)} fixed starts {np.median(returns):.4f} (mean {np.mean(returns):.4f})")
    if args.compare_policy:
        policy = aeropilot.Policy.load(args.compare_policy)
        with aeropilot.AirframeEnv(args.target, action_mode=policy.action_mode,
                                   **RESULTS_CONVENTIONS) as single:
            interval = args.compare_decision_interval or policy.decision_interval
            theirs = [aeropilot.fly_policy(single, policy, seed=EVAL_SEED + k,
                                           decision_interval=interval)[0]
                      for k in range(args.eval_episodes)]
        print(f"{args.compare_policy} (decision interval {interval}): median "
              f"return over the same starts {np.median(theirs):.4f} (mean {np.mean(theirs):.4f})")


if __name__ == "__main__":
    main()
