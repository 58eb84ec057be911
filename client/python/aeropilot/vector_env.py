"""VectorAirframeEnv: many airframe episodes over one Session stream."""
import re

import numpy as np

from aeropilot import options as opts
from aeropilot import results
from aeropilot.channel import env_stub, open_channel
from aeropilot.errors import EnvError, error_from_status
from aeropilot.session import SessionStream
from aeropilot.spaces import Box
from aeropilot.spec import fetch_spec
from aeropilot.v1 import env_pb2

_SEED_DRAW_HIGH = 2**63


class VectorAirframeEnv:
    """``num_envs`` episodes stepped together, numpy arrays in and out.

    ``VectorAirframeEnv(target, num_envs, **defaults)`` opens one Session
    stream; its episodes belong to the stream and are freed when it closes.
    ``defaults`` are episode options as for AirframeEnv; ``security`` (an
    aeropilot.ClientSecurity) sets TLS / mTLS and the bearer token.

    ``reset(seed=None, options=None) -> (obs, infos)``: ``seed`` an int gives
    sub-env i the seed ``seed + i`` (a sequence gives one seed per sub-env);
    ``options``, one dict, applies to every sub-env for this reset, or a
    sequence of num_envs dicts gives each sub-env its own.
    ``step(actions) -> (obs, rewards, terminated, truncated, infos)`` with
    ``actions`` of shape (num_envs, action_dim); obs has shape (num_envs,
    obs_dim); rewards, terminated and truncated are arrays of num_envs;
    infos is a dict of arrays (the full-state keys of AirframeEnv's info, plus
    step, seed, episode_id and ``autoreset``).

    Auto-reset is Gymnasium's next-step mode: when a sub-env's episode ends
    (terminated or truncated), the following ``step()`` call resets that
    sub-env instead of stepping it, ignoring its action, and returns its
    reset observation with reward 0 and terminated = truncated = False
    (``infos["autoreset"]`` is True for it). Like Gymnasium's own auto-reset,
    this reset uses the constructor's defaults only (not reset()'s options,
    except that the current action_mode is kept);
    its seed is drawn from the sub-env's generator if reset() was seeded,
    else the server picks a fresh one.

    Server errors raise ``EnvError`` (``InvalidArgumentError`` for bad input);
    an error leaves the sub-envs as they were, and the env stays usable. One
    env is for one thread at a time.
    """

    metadata = {"render_modes": [], "autoreset_mode": "NextStep"}
    render_mode = None

    def __init__(self, target="localhost:50051", num_envs=1, *, timeout=30.0, security=None,
                 **defaults):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: expected a positive integer, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self._defaults = opts.check_options(defaults, "defaults")
        self.target = target
        self._channel = open_channel(target, security)
        try:
            stub = env_stub(self._channel)
            self.server_spec = fetch_spec(stub, target, timeout)
            self._session = SessionStream(stub, target)
        except BaseException:
            self._channel.close()
            raise
        self._set_spaces(self._defaults.get("action_mode", "gains"))
        self._ids = [0] * self.num_envs
        self._seeds = np.zeros(self.num_envs, dtype=np.uint64)
        self._rngs = [None] * self.num_envs
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._reset_done = False
        self._closed = False

    def reset(self, *, seed=None, options=None):
        self._require_open()
        seeds = self._seed_list(seed)
        merged = [{**self._defaults, **o} for o in self._options_list(options)]
        modes = {o.get("action_mode", "gains") for o in merged}
        if len(modes) > 1:
            raise ValueError(f"options: every sub-env needs the same action_mode, got {sorted(modes)}")
        for i, s in enumerate(seeds):
            if s is not None:
                self._rngs[i] = np.random.default_rng(s)
            elif self._rngs[i] is not None:
                seeds[i] = int(self._rngs[i].integers(0, _SEED_DRAW_HIGH))
        indices = list(range(self.num_envs))
        request = self._reset_request(indices, merged, seeds)
        reply = self._session.call("reset", request)
        self._set_spaces(modes.pop())
        self._store_reset(indices, reply.episodes)
        self._needs_reset[:] = False
        self._reset_done = True
        obs = self._stack_observations(reply.episodes)
        infos = results.batch_infos(reply.episodes)
        infos["autoreset"] = np.zeros(self.num_envs, dtype=bool)
        return obs, infos

    def step(self, actions):
        self._require_open()
        if not self._reset_done:
            raise RuntimeError("VectorAirframeEnv.step() called before reset()")
        actions = np.asarray(actions, dtype=np.float64)
        expected = self.action_space.shape
        if actions.shape != expected:
            if actions.size != np.prod(expected):
                raise ValueError(f"actions: expected shape {expected}, got {actions.shape}")
            actions = actions.reshape(expected)
        to_reset = np.flatnonzero(self._needs_reset).tolist()
        to_step = np.flatnonzero(~self._needs_reset).tolist()

        # Both requests go out before either answer is read (one round trip).
        sent = []
        if to_reset:
            seeds = [int(self._rngs[i].integers(0, _SEED_DRAW_HIGH))
                     if self._rngs[i] is not None else None for i in to_reset]
            # The batch keeps one action mode even if reset() changed it.
            autoreset_options = {**self._defaults, "action_mode": self.action_mode}
            request = self._reset_request(to_reset, [autoreset_options] * len(to_reset), seeds)
            sent.append(("reset", to_reset, self._session.send("reset", request)))
        if to_step:
            rows, ids = actions.tolist(), self._ids
            request = env_pb2.SessionRequest()
            add = request.step.steps.add  # built in place: no per-item objects or copy
            for i in to_step:
                add(episode_id=ids[i], action=rows[i])
            sent.append(("step", to_step, self._session.send_request(request)))
        replies = [self._session.receive() for _ in sent]

        first_error = next((self._name_sub_env(r, indices) for (_, indices, _), r
                            in zip(sent, replies) if isinstance(r, EnvError)), None)
        ordered = [None] * self.num_envs
        for (kind, indices, _), reply in zip(sent, replies):
            if isinstance(reply, EnvError):
                continue
            items = reply.episodes if kind == "reset" else reply.results
            if kind == "reset":
                # Kept marked for reset if the step failed: the next step()
                # resets them again and returns the observation the user missed.
                self._store_reset(indices, items)
            if first_error is None:
                for i, item in zip(indices, items):
                    ordered[i] = item
        if first_error is not None:
            raise first_error

        obs = self._stack_observations(ordered)
        rewards, terminated, truncated = results.batch_outcomes(ordered)
        autoreset = np.zeros(self.num_envs, dtype=bool)
        autoreset[to_reset] = True
        # A reset's result carries reward 0 and no end flags already.
        rewards[autoreset] = 0.0
        terminated[autoreset] = False
        truncated[autoreset] = False
        self._needs_reset = terminated | truncated
        infos = results.batch_infos(ordered)
        infos["seed"] = self._seeds.copy()
        infos["autoreset"] = autoreset
        return obs, rewards, terminated, truncated, infos

    def close(self):
        """Ends the stream (the server frees its episodes); safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._session.close()
        finally:
            self._channel.close()

    @property
    def unwrapped(self):
        return self

    @property
    def episode_ids(self):
        return np.array(self._ids, dtype=np.uint64)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        return (f"VectorAirframeEnv(target={self.target!r}, num_envs={self.num_envs}, "
                f"defaults={self._defaults!r})")

    # -- Internals -------------------------------------------------------------------

    def _seed_list(self, seed):
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            base = opts.check_seed(seed)
            return [opts.check_seed(base + i, "seed + i") for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seeds)}")
        return [opts.check_seed(s, f"seed[{i}]") for i, s in enumerate(seeds)]

    @staticmethod
    def _name_sub_env(error, indices):
        """The server counts items within the request; when only some sub-envs were
        in it, say which sub-env item k was."""
        match = re.match(r"(steps|episodes)\[(\d+)\]", error.message)
        if indices == list(range(len(indices))) or not match or int(match.group(2)) >= len(indices):
            return error
        return error_from_status(error.code, f"{error.message} ({match.group(0)} is sub-env "
                                             f"{indices[int(match.group(2))]})")

    def _options_list(self, options):
        if options is None or hasattr(options, "items"):
            return [opts.check_options(options)] * self.num_envs
        options = list(options)
        if len(options) != self.num_envs:
            raise ValueError(f"options: expected a dict or {self.num_envs} dicts, got {len(options)}")
        return [opts.check_options(o, f"options[{i}]") for i, o in enumerate(options)]

    def _reset_request(self, indices, options, seeds):
        """Reset items for sub-envs ``indices``, with options[k] and seeds[k] for the k-th."""
        return env_pb2.ResetRequest(episodes=[
            env_pb2.ResetRequest.Item(episode_id=self._ids[i],
                                      options=opts.to_proto(o, s))
            for i, o, s in zip(indices, options, seeds)])

    def _store_reset(self, indices, episodes):
        for i, episode in zip(indices, episodes):
            self._ids[i] = episode.episode_id
            self._seeds[i] = episode.seed

    def _stack_observations(self, items):
        return results.batch_observations(items, self.single_observation_space.shape[0])

    def _set_spaces(self, action_mode):
        self.action_mode = action_mode
        self.single_observation_space = self.server_spec.observation_space(action_mode)
        self.single_action_space = self.server_spec.action_space(action_mode)
        n = self.num_envs
        self.observation_space = _batched(self.single_observation_space, n)
        self.action_space = _batched(self.single_action_space, n)

    def _require_open(self):
        if self._closed:
            raise RuntimeError("VectorAirframeEnv is closed")


def _batched(space, n):
    return Box(np.tile(space.low, (n, 1)), np.tile(space.high, (n, 1)),
               dtype=space.dtype, names=space.names, units=space.units)
