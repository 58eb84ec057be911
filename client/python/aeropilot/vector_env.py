"""VectorAirframeEnv: many airframe episodes over one Session stream, Gymnasium's vector API."""
import collections

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from aeropilot import batch
from aeropilot import options as opts
from aeropilot.actions import ActionMap
from aeropilot.channel import env_stub, open_channel
from aeropilot.errors import EnvError
from aeropilot.observations import ObservationMap
from aeropilot.session import SessionStream
from aeropilot.spec import fetch_spec
from aeropilot.sub_env_seeds import SubEnvSeeds

_UINT64_MAX = 2**64 - 1


class VectorAirframeEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` episodes stepped together, numpy arrays in and out.

    ``VectorAirframeEnv(target, num_envs, action_mode="gains",
    normalize_actions=False, autoreset_mode=AutoresetMode.NEXT_STEP,
    batch_size=None, batch_form="auto", **defaults)`` opens one Session stream
    (``max_episode_steps``, which gymnasium.make_vec passes, is a default
    max_steps); its episodes belong to the stream and are freed when it
    closes. Spaces, options, the finite-observation rule and
    ``normalize_actions`` are AirframeEnv's; ``security`` (an
    aeropilot.ClientSecurity) sets TLS / mTLS and the bearer token.

    ``batch_form`` is the wire form of its batches (env.proto): "columns"
    (packed arrays in and out, no Python code per sub-env; EnvError
    UNIMPLEMENTED from a server without them), "per_episode" (one
    sub-message per sub-env, what servers before columns take), or "auto"
    (the default): columns if the server has them, which a probe at
    construction finds out (a columnar reset of one episode, closed again),
    else per-episode. The attribute ``batch_form`` says which is in use.

    ``reset(seed=None, options=None) -> (obs, infos)``: ``seed`` an int gives
    sub-env i the seed ``seed + i`` (a sequence gives one seed per sub-env);
    ``options``, one dict, applies to every sub-env for this reset, or a
    sequence of num_envs dicts gives each sub-env its own;
    ``options={"reset_mask": mask}`` (a bool array of num_envs) resets only
    those sub-envs (the others keep their episode; their rows of ``obs`` are
    their last observations).
    ``step(actions) -> (obs, rewards, terminations, truncations, infos)``
    with ``actions`` of shape (num_envs, action_dim). ``infos`` is a dict of
    arrays (the state keys of AirframeEnv's info, step, seed, episode_id,
    observation_clipped, autoreset), each key ``k`` with its bool mask ``_k``.
    Observations and rewards are arrays of their own (writable); in the
    columnar form the end flags and the state keys of ``infos`` are read-only
    views of the server's reply (no copy), as are the masks.

    ``autoreset_mode`` (``metadata["autoreset_mode"]``), as Gymnasium's:
    NEXT_STEP: the ``step()`` after a sub-env's episode ended resets it
    instead of stepping it (its action ignored) and returns its reset
    observation with reward 0 and no end flags (``infos["autoreset"]``);
    SAME_STEP: an ended sub-env is reset within the same ``step()``, which
    returns the reset observation, the ended episode's last one in
    ``infos["final_obs"]`` and its info in ``infos["final_info"]`` (masks
    ``_final_obs``/``_final_info``); DISABLED: no reset but
    ``reset(options={"reset_mask": ...})`` (stepping an ended episode is the
    server's FAILED_PRECONDITION). Auto-resets use the constructor's
    defaults; their seeds are drawn from the sub-env's generator if reset()
    was seeded, else the server picks fresh ones.

    Asynchronous stepping, so that a learner computes while the server steps:
    ``step_async(actions)`` then ``step_wait()``; and EnvPool's form,
    ``async_reset()``, then ``recv()`` -> the results of ``batch_size``
    sub-envs (``infos["env_id"]`` says which) and ``send(actions, env_ids)``
    for them, with up to ``num_envs / batch_size`` batches in flight.

    Server errors raise ``EnvError`` (``InvalidArgumentError`` for bad input);
    an error leaves the sub-envs as they were, and the env stays usable. One
    env is for one thread at a time.
    """

    def __init__(self, target="localhost:50051", num_envs=1, *, action_mode="gains",
                 normalize_actions=False, autoreset_mode=AutoresetMode.NEXT_STEP,
                 batch_size=None, batch_form="auto", timeout=30.0, security=None,
                 max_episode_steps=None, **defaults):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: expected a positive integer, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.batch_size = self.num_envs if batch_size is None else int(batch_size)
        if not 1 <= self.batch_size <= self.num_envs:
            raise ValueError(f"batch_size: expected 1 to num_envs ({self.num_envs}), "
                             f"got {batch_size!r}")
        if batch_form not in batch.FORMS:
            raise ValueError(f"batch_form: expected one of {', '.join(batch.FORMS)}, "
                             f"got {batch_form!r}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {"render_modes": [], "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.action_mode = opts.check_options({"action_mode": action_mode})["action_mode"]
        self._defaults = opts.check_options({**defaults, "action_mode": action_mode}, "defaults")
        self.target = target
        self._channel = open_channel(target, security)
        self._session = None
        try:
            stub = env_stub(self._channel)
            self.server_spec = fetch_spec(stub, target, timeout)
            if max_episode_steps is not None:
                # gymnasium.make_vec passes the registered TimeLimit: here the
                # server truncates, so it becomes max_steps (unless that is given).
                self._defaults.setdefault("max_steps", opts.check_options(
                    {"max_steps": max_episode_steps}, "max_episode_steps")["max_steps"])
            self._session = SessionStream(stub, target)
            self._form = batch.choose_form(self._session, batch_form)
        except BaseException:
            if self._session is not None:
                self._session.close()
            self._channel.close()
            raise
        self.batch_form = self._form.name
        self._default_options = opts.to_proto(self._defaults)  # what auto-resets use
        self._actions = ActionMap(self.server_spec.action_space(action_mode), normalize_actions)
        self._observations = ObservationMap(self.server_spec.observation_space(action_mode),
                                            self.server_spec.observation_names(action_mode)[0])
        self.single_action_space = self._actions.space
        self.single_observation_space = self._observations.space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._observation_dim = self.single_observation_space.shape[0]
        n = self.num_envs
        self._all = np.arange(n)
        self._ids = np.zeros(n, dtype=np.uint64)  # the server's episode ids
        self._seeds = np.zeros(n, dtype=np.uint64)  # each sub-env's episode seed
        self._seed_streams = SubEnvSeeds(n)        # per sub-env, as AirframeEnv.np_random
        self._obs = np.tile(self._observations.centre, (n, 1))  # last observations
        self._needs_reset = np.zeros(n, dtype=bool)  # NEXT_STEP: reset on the next step
        self._in_flight = np.zeros(n, dtype=bool)
        self._pending = collections.deque()       # tickets of send()/async_reset()
        self._step_ticket = None                  # ticket of step_async()
        self._reset_done = False

    # -- Gymnasium vector API -----------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        self._require_idle()
        options = dict(options) if hasattr(options, "items") else options
        mask = None
        if options is not None and hasattr(options, "items") and "reset_mask" in options:
            mask = _check_mask(options.pop("reset_mask"), self.num_envs)
        env_ids = self._all if mask is None else np.flatnonzero(mask)
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))  # the vector env's own np_random, as Gymnasium's
        seeds, seeded = self._reset_seeds(seed, env_ids)
        ticket = self._send_reset(env_ids, self._reset_options(options, env_ids), seeds, seeded)
        obs, _, _, _, infos = self._wait(ticket)
        self._reset_done = True
        if mask is None:
            return obs, infos
        return self._obs.copy(), batch.scatter_infos(infos, env_ids, self.num_envs)

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def step_async(self, actions):
        """Sends the step of every sub-env; ``step_wait()`` returns its results."""
        self._require_idle()
        self._require_reset()
        self._step_ticket = self._send_step(self._all, self._user_actions(actions))

    def step_wait(self):
        """The results of the last ``step_async()``, as ``step()`` returns them."""
        if self._step_ticket is None:
            raise RuntimeError("VectorAirframeEnv.step_wait() without step_async()")
        ticket, self._step_ticket = self._step_ticket, None
        return self._wait(ticket)

    # -- EnvPool's asynchronous API --------------------------------------------------------

    def async_reset(self, seed=None, options=None):
        """Sends the reset of every sub-env, in batches of ``batch_size``
        (``recv()`` returns them one batch at a time)."""
        self._require_idle()
        seeds, seeded = self._reset_seeds(seed, self._all)
        options = self._reset_options(options, self._all)
        for start in range(0, self.num_envs, self.batch_size):
            rows = slice(start, min(start + self.batch_size, self.num_envs))
            self._pending.append(self._send_reset(
                self._all[rows], options if not isinstance(options, list) else options[rows],
                seeds[rows], seeded[rows]))
        self._reset_done = True

    def send(self, actions, env_ids=None):
        """Sends the steps of sub-envs ``env_ids`` (default: all) with ``actions``
        (one row each); a sub-env may have one batch in flight at a time."""
        if self._step_ticket is not None:
            raise RuntimeError("VectorAirframeEnv.send() while a step_async() is pending")
        self._require_reset()
        env_ids = self._all if env_ids is None else _check_env_ids(env_ids, self.num_envs)
        busy = np.flatnonzero(self._in_flight[env_ids])
        if busy.size:
            raise ValueError(f"env_ids[{busy[0]}]: sub-env {env_ids[busy[0]]} has a batch in "
                             "flight; recv() it first")
        self._pending.append(self._send_step(env_ids, self._user_actions(actions, len(env_ids))))

    def recv(self):
        """The oldest batch sent: (obs, rewards, terminations, truncations, infos)
        for its sub-envs, ``infos["env_id"]`` their indices."""
        if not self._pending:
            raise RuntimeError("VectorAirframeEnv.recv() with nothing sent "
                               "(async_reset() or send() first)")
        ticket = self._pending.popleft()
        obs, rewards, terminated, truncated, infos = self._wait(ticket)
        infos["env_id"] = ticket.env_ids.copy()
        infos["_env_id"] = np.ones(len(ticket.env_ids), dtype=bool)
        return obs, rewards, terminated, truncated, infos

    def close_extras(self, **kwargs):
        """Ends the stream (the server frees its episodes)."""
        try:
            self._session.close()
        finally:
            self._channel.close()

    @property
    def episode_ids(self):
        return self._ids.copy()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        return (f"VectorAirframeEnv(target={self.target!r}, num_envs={self.num_envs}, "
                f"autoreset_mode={self.autoreset_mode.value}, batch_form={self.batch_form!r}, "
                f"defaults={self._defaults!r})")

    # -- Sending and receiving --------------------------------------------------------------
    # A batch is one request, or two (a NEXT_STEP batch's resets and steps)
    # sent back to back; each part is (kind, positions: its rows within the
    # batch, the episode ids it was sent for, request id).

    def _send_reset(self, env_ids, options, seeds, seeded):
        sent_ids = self._ids[env_ids]
        request = self._form.reset(sent_ids, options, seeds, seeded)
        positions = np.arange(len(env_ids))
        return self._send(env_ids, [("reset", positions, sent_ids, request)], positions)

    def _send_step(self, env_ids, physical):
        """Steps env_ids (rows of ``physical``), resetting those NEXT_STEP marked."""
        due = self._needs_reset[env_ids]
        if not due.any():
            sent_ids = self._ids[env_ids]
            return self._send(env_ids, [("step", np.arange(len(env_ids)), sent_ids,
                                         self._form.step(sent_ids, physical))], _NONE)
        to_reset, to_step = np.flatnonzero(due), np.flatnonzero(~due)
        parts = [self._autoreset_part(env_ids, to_reset)]
        if to_step.size:
            sent_ids = self._ids[env_ids[to_step]]
            parts.append(("step", to_step, sent_ids,
                          self._form.step(sent_ids, physical[to_step])))
        return self._send(env_ids, parts, to_reset)

    def _autoreset_part(self, env_ids, positions):
        sub_envs = env_ids[positions]
        sent_ids = self._ids[sub_envs]
        seeds, seeded = self._seed_streams.draw(sub_envs)
        return ("reset", positions, sent_ids,
                self._form.reset(sent_ids, self._default_options, seeds, seeded))

    def _send(self, env_ids, parts, reset_positions):
        # Every part goes out before any answer is read (one round trip).
        sent = [(kind, positions, sent_ids, self._session.send_request(request))
                for kind, positions, sent_ids, request in parts]
        self._in_flight[env_ids] = True
        return _Ticket(env_ids, sent, reset_positions)

    def _wait(self, ticket):
        env_ids = ticket.env_ids
        replies = [self._session.receive() for _ in ticket.sent]
        self._in_flight[env_ids] = False
        error, parts = None, []
        for (kind, positions, sent_ids, _), reply in zip(ticket.sent, replies):
            if isinstance(reply, EnvError):
                error = error or batch.name_sub_env(reply, env_ids[positions])
                continue
            rows = self._form.unpack(kind, reply, sent_ids, self._observation_dim)
            if kind == "reset":
                # Stored even if another part failed: the episodes were reset.
                self._store_reset(env_ids[positions], rows)
            parts.append((positions, rows))
        if error is not None:
            raise error
        return self._outcome(env_ids, batch.merge(parts, len(env_ids)), ticket.reset_positions)

    def _outcome(self, env_ids, rows, reset_positions):
        """(obs, rewards, terminated, truncated, infos) of a batch's Rows, the
        observation rule and auto-reset applied."""
        obs, clipped = self._observations.finite_rows(
            rows.observations, lambda: self._previous_obs(env_ids, reset_positions))
        infos = batch.state_infos(rows)
        infos["seed"] = self._seeds[env_ids]
        infos["observation_clipped"] = clipped
        autoreset = np.zeros(len(env_ids), dtype=bool)
        autoreset[reset_positions] = True
        infos["autoreset"] = autoreset
        # Gymnasium's ClipReward (any VectorizeTransformReward) writes the rewards in place.
        rewards = rows.rewards if rows.rewards.flags.writeable else rows.rewards.copy()
        terminated, truncated = rows.terminated, rows.truncated
        ended = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and ended.any():
            obs, infos = self._reset_same_step(env_ids, ended, obs, infos)
        elif self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._needs_reset[env_ids] = ended
        self._obs[env_ids] = obs
        return obs, rewards, terminated, truncated, batch.with_masks(infos)

    def _reset_same_step(self, env_ids, ended, obs, infos):
        """SAME_STEP: resets the ended sub-envs now; their results replace the ended ones'."""
        positions = np.flatnonzero(ended)
        final_obs = np.zeros_like(obs)
        final_obs[positions] = obs[positions]
        final_info = batch.with_masks(batch.scatter_infos(
            batch.take_infos(infos, positions), positions, len(env_ids)))
        _, _, sent_ids, request = self._autoreset_part(env_ids, positions)
        self._session.send_request(request)
        reply = self._session.receive()
        if isinstance(reply, EnvError):
            raise batch.name_sub_env(reply, env_ids[positions])
        rows = self._form.unpack("reset", reply, sent_ids, self._observation_dim)
        self._store_reset(env_ids[positions], rows)
        reset_obs, clipped = self._observations.finite_rows(
            rows.observations, lambda: np.tile(self._observations.centre, (len(positions), 1)))
        reset_infos = batch.state_infos(rows)
        reset_infos["seed"] = self._seeds[env_ids[positions]]
        reset_infos["observation_clipped"] = clipped
        obs[positions] = reset_obs
        infos = batch.replace_rows(infos, reset_infos, positions)
        infos["final_obs"] = final_obs
        infos["final_info"] = final_info
        infos["_final_obs"] = ended.copy()
        infos["_final_info"] = ended.copy()
        return obs, infos

    # -- Internals -------------------------------------------------------------------

    def _previous_obs(self, env_ids, reset_positions):
        """The fallback of the observation rule: each row's last observation
        (the box's centre for a reset)."""
        previous = self._obs[env_ids]
        previous[reset_positions] = self._observations.centre
        return previous

    def _user_actions(self, actions, rows=None):
        rows = self.num_envs if rows is None else rows
        actions = np.asarray(actions, dtype=np.float64)
        expected = (rows,) + self.single_action_space.shape
        if actions.shape != expected:
            if actions.size != np.prod(expected):
                raise ValueError(f"actions: expected shape {expected}, got {actions.shape}")
            actions = actions.reshape(expected)
        return self._actions.to_server(actions)

    def _reset_seeds(self, seed, env_ids):
        """(uint64 seeds, bool seeded) of a reset of ``env_ids``: the given
        seeds (which seed the sub-envs' generators), else draws from the
        generators of sub-envs seeded before, else unseeded (the server's pick)."""
        given = self._seed_list(seed)
        seeds = np.zeros(len(env_ids), dtype=np.uint64)
        explicit = np.zeros(len(env_ids), dtype=bool)
        if given is not None:
            values = [given[i] for i in env_ids.tolist()]
            explicit = np.array([v is not None for v in values], dtype=bool)
            chosen = [v for v in values if v is not None]
            if chosen:
                seeds[explicit] = np.array(chosen, dtype=np.uint64)
                self._seed_streams.seed(env_ids[explicit], chosen)
        seeded = explicit.copy()
        if not explicit.all():
            drawn, from_generator = self._seed_streams.draw(env_ids[~explicit])
            seeds[~explicit] = drawn
            seeded[~explicit] = from_generator
        return seeds, seeded

    def _seed_list(self, seed):
        """None, or one seed (int or None) per sub-env."""
        if seed is None:
            return None
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            base = opts.check_seed(seed)
            if base + self.num_envs - 1 > _UINT64_MAX:
                opts.check_seed(base + self.num_envs - 1, "seed + i")  # raises, naming it
            return list(range(base, base + self.num_envs))
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seeds)}")
        return [opts.check_seed(s, f"seed[{i}]") for i, s in enumerate(seeds)]

    def _reset_options(self, options, env_ids):
        """The EpisodeOptions of a reset of ``env_ids``: one message for every
        row (``options`` None or a dict), or a list of one per row."""
        if options is None or hasattr(options, "items"):
            checked = self._check_mode(opts.check_options(options), "options")
            return opts.to_proto({**self._defaults, **checked}) if checked else \
                self._default_options
        options = list(options)
        if len(options) != self.num_envs:
            raise ValueError(f"options: expected a dict or {self.num_envs} dicts, got {len(options)}")
        checked = [self._check_mode(opts.check_options(o, f"options[{i}]"), f"options[{i}]")
                   for i, o in enumerate(options)]
        return [opts.to_proto({**self._defaults, **checked[i]}) for i in env_ids.tolist()]

    def _check_mode(self, options, where):
        mode = options.get("action_mode", self.action_mode)
        if mode != self.action_mode:
            raise ValueError(f"{where}: action_mode is fixed at construction "
                             f"({self.action_mode!r}), got {mode!r}")
        return options

    def _store_reset(self, env_ids, rows):
        self._ids[env_ids] = rows.episode_ids
        self._seeds[env_ids] = rows.seeds
        self._needs_reset[env_ids] = False

    def _require_reset(self):
        if self.closed:
            raise RuntimeError("VectorAirframeEnv is closed")
        if not self._reset_done:
            raise RuntimeError("VectorAirframeEnv: reset() (or async_reset()) before stepping")

    def _require_idle(self):
        if self.closed:
            raise RuntimeError("VectorAirframeEnv is closed")
        if self._step_ticket is not None or self._pending:
            raise RuntimeError("VectorAirframeEnv: a step_async()/send() is pending; "
                               "step_wait()/recv() it first")


_Ticket = collections.namedtuple("_Ticket", ("env_ids", "sent", "reset_positions"))
_NONE = np.zeros(0, dtype=np.int64)  # no positions


def _check_mask(mask, n):
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
        raise ValueError(f"options['reset_mask']: expected a bool numpy array of shape ({n},), "
                         f"got {mask!r}")
    if not mask.any():
        raise ValueError("options['reset_mask']: no sub-env selected")
    return mask


def _check_env_ids(env_ids, n):
    env_ids = np.asarray(env_ids)
    if env_ids.ndim != 1 or not np.issubdtype(env_ids.dtype, np.integer) or env_ids.size == 0:
        raise ValueError(f"env_ids: expected a non-empty 1-D array of sub-env indices, got {env_ids!r}")
    if env_ids.min() < 0 or env_ids.max() >= n:
        raise ValueError(f"env_ids: indices must be in [0, {n}), got {env_ids.tolist()}")
    if np.unique(env_ids).size != env_ids.size:
        raise ValueError(f"env_ids: each sub-env at most once, got {env_ids.tolist()}")
    return env_ids.astype(np.int64)
