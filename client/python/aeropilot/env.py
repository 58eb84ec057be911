"""AirframeEnv: one airframe episode on an environment server, Gymnasium API."""
import grpc
import gymnasium
import numpy as np

from aeropilot import options as opts
from aeropilot import results
from aeropilot.channel import env_stub, open_channel
from aeropilot.actions import ActionMap
from aeropilot.errors import EnvError, rpc_errors
from aeropilot.observations import ObservationMap
from aeropilot.session import SessionStream
from aeropilot.spec import fetch_spec
from aeropilot.sub_env_seeds import SEED_DRAW_HIGH
from aeropilot.v1 import env_pb2


class _UnaryTransport:
    """Reset/Step/Close as unary RPCs; the episode lives under the server's idle lease."""

    def __init__(self, stub, target, timeout):
        self._stub, self._target, self._timeout = stub, target, timeout

    def reset(self, request):
        with rpc_errors(self._target):
            return self._stub.Reset(request, timeout=self._timeout)

    def step(self, request):
        # The hot path: a plain try costs less than the rpc_errors context manager.
        try:
            return self._stub.Step(request, timeout=self._timeout)
        except grpc.RpcError:
            with rpc_errors(self._target):
                raise

    def close(self, request):
        with rpc_errors(self._target):
            return self._stub.Close(request, timeout=self._timeout)

    def shutdown(self):
        pass


class _SessionTransport:
    """The same messages over a private Session stream (episode freed with it)."""

    def __init__(self, stub, target, timeout):
        self._session = SessionStream(stub, target)

    def reset(self, request):
        return self._session.call("reset", request)

    def step(self, request):
        return self._session.call("step", request)

    def close(self, request):
        return self._session.call("close", request)

    def shutdown(self):
        self._session.close()


_TRANSPORTS = {"unary": _UnaryTransport, "session": _SessionTransport}


class AirframeEnv(gymnasium.Env):
    """One episode of the missile pitch-autopilot environment, served remotely.

    ``AirframeEnv(target="localhost:50051", action_mode="gains",
    normalize_actions=False, **defaults)``. ``action_mode`` ("gains" or "fin")
    is fixed for the env's life, and with it the spaces. ``defaults`` are
    episode options used by every ``reset`` (keys: alpha0_deg, mach0, h0_m,
    command_mps2, reward "shaped"/"unshaped", substeps, aero_scale (9 factors
    a_a a_n b_n c_n d_n a_m b_m c_m d_m), max_steps, and the divergence rule
    alpha_limit_deg, reward_floor, diverged_step_reward); ``reset(options=...)``
    overrides them for one episode. Unset initial conditions are drawn from the
    envelope with the episode's seed. The server checks every value; its
    message names the field.

    Spaces (``gymnasium.spaces.Box``, from the server's GetSpec): observation
    (alpha [rad], M, h [m]) in gains mode, (alpha, q, M, h, a_z, a_ref) in fin
    mode, float64, with finite bounds (aeropilot.observations: every
    observation is finite and inside the space, a diverged state's included);
    action (K_DC, K_A, K_I, K_g), or (delta_c [rad]) in fin mode, in physical
    units clipped by the server to its bounds, or with ``normalize_actions``
    the same box mapped onto [-1, 1] (float32; the registered ids
    aeropilot/Airframe-v0 and aeropilot/AirframeFin-v0 use that).

    ``step(action) -> (obs, reward, terminated, truncated, info)``: the
    server decides ``terminated`` (diverged: a non-finite state, or |alpha|
    past alpha_limit_deg) and the reward (reward_floor, diverged_step_reward);
    ``truncated``: max_steps (default 200) reached. ``info`` holds the raw
    state (t, alpha, q, theta, mach, h, delta, delta_dot, az, az_ref, x_i,
    az_cmd; SI units, radians; non-finite after a divergence), step, seed,
    episode_id and observation_clipped; reset's info also holds "options",
    every option in effect.

    Seeds follow Gymnasium: ``reset(seed=s)`` runs the episode with seed s
    (same seed, same start and trajectory) and seeds ``np_random``, which
    draws the seeds of later ``reset()`` calls; before any seed is given, the
    server picks a fresh seed (reported in ``info["seed"]``).

    ``transport`` is "unary" (Reset/Step RPCs, the default: fastest for one
    episode, see docs/benchmarks.md) or "session" (a private Session stream).
    ``timeout`` [s] bounds each RPC; ``security`` (an aeropilot.ClientSecurity)
    sets TLS / mTLS and the bearer token. Server errors raise ``EnvError``
    (``InvalidArgumentError``, also a ValueError, for bad input) with the
    server's message; the env stays usable. Use as a context manager or call
    ``close()``. One env is for one thread at a time.
    """

    metadata = {"render_modes": []}

    def __init__(self, target="localhost:50051", *, action_mode="gains",
                 normalize_actions=False, transport="unary", timeout=30.0, security=None,
                 render_mode=None, **defaults):
        if transport not in _TRANSPORTS:
            raise ValueError(f"transport: expected one of {sorted(_TRANSPORTS)}, got {transport!r}")
        if render_mode is not None:
            raise ValueError(f"render_mode: this env renders nothing, got {render_mode!r}")
        self.action_mode = opts.check_options({"action_mode": action_mode})["action_mode"]
        self._defaults = opts.check_options({**defaults, "action_mode": action_mode}, "defaults")
        self.target = target
        self._channel = open_channel(target, security)
        try:
            stub = env_stub(self._channel)
            self.server_spec = fetch_spec(stub, target, timeout)
            self._transport = _TRANSPORTS[transport](stub, target, timeout)
        except BaseException:
            self._channel.close()
            raise
        self._actions = ActionMap(self.server_spec.action_space(action_mode), normalize_actions)
        self._observations = ObservationMap(self.server_spec.observation_space(action_mode),
                                            self.server_spec.observation_names(action_mode)[0])
        self.action_space = self._actions.space
        self.observation_space = self._observations.space
        self._episode_id = 0
        self._episode_seed = None
        self._last_obs = None
        self._step_request = env_pb2.StepRequest(steps=[env_pb2.StepRequest.Item()])
        self._step_item = self._step_request.steps[0]
        self._closed = False

    # -- Gymnasium API -----------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        self._require_open()
        seed = opts.check_seed(seed)
        options = opts.check_options(options)
        if options.get("action_mode", self.action_mode) != self.action_mode:
            raise ValueError(f"options: action_mode is fixed at construction "
                             f"({self.action_mode!r}), got {options['action_mode']!r}")
        merged = {**self._defaults, **options}
        if seed is not None:
            super().reset(seed=seed)
        elif self._np_random is not None:
            seed = int(self._np_random.integers(0, SEED_DRAW_HIGH))
        episode_options = opts.to_proto(merged, seed)
        try:
            result = self._reset(self._episode_id, episode_options)
        except EnvError as error:
            if error.code != grpc.StatusCode.NOT_FOUND or not self._episode_id:
                raise
            # The idle lease expired (or the server restarted): start a new episode.
            self._episode_id = 0
            result = self._reset(0, episode_options)
        self._episode_id = result.episode_id
        self._step_item.episode_id = result.episode_id
        self._episode_seed = result.seed
        self._last_obs = None
        obs, info = self._outcome(result)
        info["options"] = opts.from_proto(result.options)
        return obs, info

    def step(self, action):
        self._require_open()
        if not self._episode_id:
            raise RuntimeError("AirframeEnv.step() called before reset()")
        # One request message per env, refilled in place (cheaper than building one);
        # reset() sets its episode id.
        values = self._step_item.action
        del values[:]
        if self._actions.normalized:
            values.extend(self._actions.to_server(action).ravel().tolist())
        else:
            try:
                values.extend(action)  # lists, tuples and 1-D arrays without numpy calls
            except TypeError:  # nested (e.g. shape (1, 4)) or non-numeric
                del values[:]
                values.extend(np.asarray(action, dtype=np.float64).ravel().tolist())
        result = self._transport.step(self._step_request).results[0]
        obs, info = self._outcome(result)
        return obs, result.reward, result.terminated, result.truncated, info

    def close(self):
        """Ends the episode and the connection; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._episode_id:
                self._transport.close(env_pb2.CloseRequest(episode_ids=[self._episode_id]))
        except EnvError:
            pass  # already expired, or the server is gone: nothing left to free
        finally:
            self._transport.shutdown()
            self._channel.close()

    # -- Conveniences --------------------------------------------------------------

    @property
    def episode_id(self):
        """The server's id of the current episode (0 before the first reset)."""
        return self._episode_id

    def to_action(self, physical):
        """The action of this env's action space that means the physical action
        ``physical`` (identity unless normalize_actions)."""
        return self._actions.from_physical(physical)

    def __repr__(self):
        return f"AirframeEnv(target={self.target!r}, defaults={self._defaults!r})"

    # -- Internals -------------------------------------------------------------------

    def _reset(self, episode_id, episode_options):
        request = env_pb2.ResetRequest(episodes=[
            env_pb2.ResetRequest.Item(episode_id=episode_id, options=episode_options)])
        return self._transport.reset(request).episodes[0]

    def _outcome(self, result):
        """(finite observation, info) of a reset's or step's result."""
        obs, clipped = self._observations.finite_one(result.observation[:], self._last_obs)
        self._last_obs = obs
        info = results.info(result)
        info["seed"] = self._episode_seed
        info["observation_clipped"] = clipped
        return obs.copy(), info

    def _require_open(self):
        if self._closed:
            raise RuntimeError("AirframeEnv is closed")
