"""Gymnasium ids of the aeropilot environments, registered by ``import aeropilot``.

    import gymnasium, aeropilot
    env = gymnasium.make("aeropilot/Airframe-v0", target="127.0.0.1:50051")

aeropilot/Airframe-v0 learns the autopilot gains, aeropilot/AirframeFin-v0 the
fin command; both with actions normalised to [-1, 1] (aeropilot.actions) and
Gymnasium's TimeLimit at the server's default episode length. Other keyword
arguments of ``make`` are AirframeEnv's (episode options included); a
``max_steps`` other than the default needs ``max_episode_steps=`` too (or
``max_episode_steps=None`` and the server alone truncates).
"""
import gymnasium

# GetSpec's episode_steps, the server's default max_steps (tests/python check
# that they agree; registration happens before any server is reached).
DEFAULT_EPISODE_STEPS = 200

ENV_IDS = {
    "aeropilot/Airframe-v0": {"action_mode": "gains", "normalize_actions": True},
    "aeropilot/AirframeFin-v0": {"action_mode": "fin", "normalize_actions": True},
}
VECTOR_ENTRY_POINT = "aeropilot.vector_env:VectorAirframeEnv"


def register_envs():
    """Registers ENV_IDS (idempotent); ``gymnasium.make_vec(id, num_envs,
    vectorization_mode="vector_entry_point")`` gives a VectorAirframeEnv."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(id=env_id, entry_point="aeropilot.env:AirframeEnv",
                           vector_entry_point=VECTOR_ENTRY_POINT,
                           max_episode_steps=DEFAULT_EPISODE_STEPS,
                           nondeterministic=False, kwargs=dict(kwargs))
