"""The env server's dm_env_rpc transport, driven by DeepMind's own client.

dm_env_rpc's compliance classes (CreateDestroyWorld, JoinLeaveWorld, Reset,
ResetWorld, Step), a DmEnvAdaptor episode checked against EnvService's for the
same options, and the transport's own rules (docs/protocol.md, "dm_env_rpc"),
all against the aeropilot-env-server that conftest starts.
"""

import grpc
import numpy as np
import pytest

from conftest import SERVER, ServerProcess, wait_for

try:
    import dm_env
    from dm_env_rpc.v1 import compliance
    from dm_env_rpc.v1 import connection as dm_connection
    from dm_env_rpc.v1 import dm_env_adaptor
    from dm_env_rpc.v1 import dm_env_rpc_pb2
    from dm_env_rpc.v1 import dm_env_rpc_pb2_grpc
    from dm_env_rpc.v1 import error
    from dm_env_rpc.v1 import tensor_utils
except ImportError as missing:  # the build skips the transport without it too
    pytest.skip(f"dm_env_rpc transport not built: this Python has no dm-env-rpc ({missing}); "
                "bash tools/install_deps.sh makes the project's venv",
                allow_module_level=True)

from aeropilot.v1 import env_pb2, env_pb2_grpc  # noqa: E402

INVALID_ARGUMENT = grpc.StatusCode.INVALID_ARGUMENT.value[0]
NOT_FOUND = grpc.StatusCode.NOT_FOUND.value[0]
FAILED_PRECONDITION = grpc.StatusCode.FAILED_PRECONDITION.value[0]
RESOURCE_EXHAUSTED = grpc.StatusCode.RESOURCE_EXHAUSTED.value[0]

GAINS = {"K_DC": 1.2, "K_A": 0.01, "K_I": 5.0, "K_g": -0.25}
START = {"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0}


def pack(settings):
    return {name: tensor_utils.pack_tensor(value) for name, value in settings.items()}


@pytest.fixture(scope="module")
def dm_target(server):
    """The server's address, once it is known to serve dm_env_rpc."""
    channel = grpc.insecure_channel(server.target)
    try:
        dm_connection.Connection(channel).send(dm_env_rpc_pb2.LeaveWorldRequest())
    except grpc.RpcError as e:
        if e.code() == grpc.StatusCode.UNIMPLEMENTED:
            pytest.skip(f"dm_env_rpc transport not built into {SERVER} (the build found no "
                        "dm-env-rpc in AEROPILOT_PYTHON; see its CMake message)")
        raise
    finally:
        channel.close()
    return server.target


@pytest.fixture(scope="class")
def class_target(request, dm_target):
    request.cls.target = dm_target


class Connected:
    """A fresh dm_env_rpc connection per test; closing the channel ends the stream."""

    def setUp(self):
        super().setUp()
        self._channel = grpc.insecure_channel(self.target)
        self._connection = dm_connection.Connection(self._channel)

    def tearDown(self):
        try:
            super().tearDown()
        finally:
            self._connection.close()
            self._channel.close()

    @property
    def connection(self):
        return self._connection

    def new_world(self, **settings):
        return self._connection.send(
            dm_env_rpc_pb2.CreateWorldRequest(settings=pack(settings))).world_name


# Settings each of which must be refused (with the valid ones of the test).
INVALID_WORLD_SETTINGS = {
    "mach0": 5.0,                # outside the sim's bounds
    "alpha0_deg": np.nan,        # not finite
    "max_steps": 0,              # integer outside its bounds
    "substeps": 2.5,             # an integer option given a float
    "seed": -1,                  # negative seed
    "action_mode": "wings",      # not an ActionMode
    "reward": 7,                 # not a RewardVariant number
    "aero_scale": [1.0, 1.0],    # 2 of 9 factors
    "wind_mps": 3.0,             # not an option
}


@pytest.mark.usefixtures("class_target")
class TestCreateDestroyWorld(Connected, compliance.CreateDestroyWorld):
    required_world_settings = {}  # every option has a default
    invalid_world_settings = pack(INVALID_WORLD_SETTINGS)
    has_multiple_world_support = True


@pytest.mark.usefixtures("class_target")
class TestJoinLeaveWorld(Connected, compliance.JoinLeaveWorld):
    invalid_join_settings = pack({"mach0": 3.0})  # JoinWorld takes no settings

    def setUp(self):
        super().setUp()
        self._world = self.new_world(**START)  # freed with the stream

    @property
    def world_name(self):
        return self._world


@pytest.mark.usefixtures("class_target")
class TestReset(Connected, compliance.Reset):
    def setUp(self):
        super().setUp()
        self._world = self.new_world()

    def join_world(self):
        return self._connection.send(
            dm_env_rpc_pb2.JoinWorldRequest(world_name=self._world)).specs


@pytest.mark.usefixtures("class_target")
class TestResetWorld(Connected, compliance.ResetWorld):
    required_reset_world_settings = pack({"seed": 7})

    def setUp(self):
        super().setUp()
        self._world = self.new_world()

    @property
    def world_name(self):
        return self._world


@pytest.mark.usefixtures("class_target")
class TestStep(Connected, compliance.Step):
    def setUp(self):
        super().setUp()
        world = self.new_world(**START)
        self._specs = self._connection.send(
            dm_env_rpc_pb2.JoinWorldRequest(world_name=world)).specs

    @property
    def specs(self):
        return self._specs

    @property
    def required_actions(self):
        uids = {spec.name: uid for uid, spec in self._specs.actions.items()}
        return {uids[name]: tensor_utils.pack_tensor(value) for name, value in GAINS.items()}


@pytest.mark.usefixtures("class_target")
class TestStepFinMode(TestStep):
    """The same Step checks on a fin-mode world (one action, six observations)."""

    def setUp(self):
        Connected.setUp(self)
        world = self.new_world(action_mode="fin", **START)
        self._specs = self._connection.send(
            dm_env_rpc_pb2.JoinWorldRequest(world_name=world)).specs

    @property
    def required_actions(self):
        (uid,) = self._specs.actions.keys()
        return {uid: tensor_utils.pack_tensor(0.01)}


# ---------------------------------------------------------------------------
# The transport's own rules.

@pytest.fixture
def connection(dm_target):
    channel = grpc.insecure_channel(dm_target)
    yield dm_connection.Connection(channel)
    channel.close()


def env_service_rewards(target, options, action, steps):
    """Rewards and last observation of an EnvService episode (unary Reset/Step)."""
    with grpc.insecure_channel(target) as channel:
        stub = env_pb2_grpc.EnvServiceStub(channel)
        reset = stub.Reset(env_pb2.ResetRequest(episodes=[
            env_pb2.ResetRequest.Item(options=env_pb2.EpisodeOptions(**options))]), timeout=10)
        episode_id = reset.episodes[0].episode_id
        rewards, observation = [], None
        for _ in range(steps):
            item = env_pb2.StepRequest.Item(episode_id=episode_id, action=action)
            result = stub.Step(env_pb2.StepRequest(steps=[item]), timeout=10).results[0]
            rewards.append(result.reward)
            observation = list(result.observation)
        stub.Close(env_pb2.CloseRequest(episode_ids=[episode_id]), timeout=10)
        return rewards, observation


def test_adaptor_episode_matches_env_service(connection, dm_target):
    """200 constant-gain steps through DmEnvAdaptor: the same rewards as EnvService's."""
    world = dm_env_adaptor.create_world(connection, {**START, "max_steps": 200})
    env = dm_env_adaptor.join_world(connection, world, {})
    assert set(env.action_spec()) == set(GAINS)
    assert set(env.observation_spec()) == {"alpha", "mach", "h"}
    first = env.reset()
    assert first.step_type == dm_env.StepType.FIRST and first.reward is None
    assert first.observation["alpha"] == 0.0
    assert first.observation["mach"] == pytest.approx(3.0)
    rewards = []
    for i in range(200):
        step = env.step(GAINS)
        rewards.append(step.reward)
        if i < 199:
            assert step.step_type == dm_env.StepType.MID, i
    # max_steps reached: truncated -> INTERRUPTED -> LAST with discount 1 (no divergence)
    assert step.step_type == dm_env.StepType.LAST and step.discount == 1.0
    env.close()

    expected, last_observation = env_service_rewards(
        dm_target, {**START, "max_steps": 200}, list(GAINS.values()), 200)
    assert len(expected) == 200
    assert abs(sum(rewards) - sum(expected)) <= 1e-9, (sum(rewards), sum(expected))
    assert rewards == expected  # the same core: bit for bit, step by step
    assert [step.observation[k] for k in ("alpha", "mach", "h")] == last_observation


def test_step_after_the_last_begins_a_new_sequence(connection):
    """A diverged episode is TERMINATED (discount 0); the next step starts anew."""
    world = dm_env_adaptor.create_world(connection,
                                        {**START, "alpha_limit_deg": 1.0, "max_steps": 1000})
    env = dm_env_adaptor.join_world(connection, world, {})
    env.reset()
    for steps in range(1, 1001):
        step = env.step(GAINS)
        if step.last():
            break
    assert step.step_type == dm_env.StepType.LAST and step.discount == 0.0, steps
    assert steps < 1000  # ended by the alpha limit, not by max_steps
    assert abs(step.observation["alpha"]) > np.radians(1.0)
    restart = env.step(GAINS)  # its actions are ignored
    assert restart.step_type == dm_env.StepType.FIRST
    assert restart.observation["alpha"] == 0.0
    env.close()


@pytest.mark.parametrize("name", sorted(INVALID_WORLD_SETTINGS))
def test_bad_world_setting_is_invalid_argument_naming_it(connection, name):
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.CreateWorldRequest(
            settings=pack({**START, name: INVALID_WORLD_SETTINGS[name]})))
    assert e.value.code == INVALID_ARGUMENT, e.value
    assert e.value.message.startswith(f"settings.{name}"), e.value.message


def test_bad_world_setting_messages(connection):
    def message(**settings):
        with pytest.raises(error.DmEnvRpcError) as e:
            connection.send(dm_env_rpc_pb2.CreateWorldRequest(settings=pack(settings)))
        return e.value.message

    # The bounds are the sim's option table's (EnvService's GetSpec publishes the same).
    assert message(mach0=5.0) == "settings.mach0: 5 is outside [2, 4]"
    assert message(action_mode="wings") == ("settings.action_mode: 'wings' is not one of "
                                            "gains, fin (ActionMode)")
    assert "unknown setting" in message(wind_mps=3.0)
    assert message(aero_scale=[1.0, 1.0]).startswith(
        "settings.aero_scale: 2 factors given, expected 0 or 9")


def test_settings_take_enum_names_and_numbers(connection):
    for mode in ("fin", 2):
        world = connection.send(dm_env_rpc_pb2.CreateWorldRequest(
            settings=pack({"action_mode": mode, "reward": "unshaped"}))).world_name
        specs = connection.send(dm_env_rpc_pb2.JoinWorldRequest(world_name=world)).specs
        assert [s.name for _, s in sorted(specs.actions.items())] == ["delta_c"]
        assert [s.name for _, s in sorted(specs.observations.items())] == [
            "alpha", "q", "mach", "h", "az", "az_ref", "reward"]
        connection.send(dm_env_rpc_pb2.LeaveWorldRequest())


def test_action_specs_carry_the_sim_bounds_and_are_enforced(connection):
    world = connection.send(dm_env_rpc_pb2.CreateWorldRequest()).world_name
    specs = connection.send(dm_env_rpc_pb2.JoinWorldRequest(world_name=world)).specs
    bounds = {s.name: (s.min.doubles.array[0], s.max.doubles.array[0])
              for s in specs.actions.values()}
    assert bounds == {"K_DC": (-3.0, 3.0), "K_A": (-0.05, 0.05), "K_I": (-100.0, 100.0),
                      "K_g": (-2.0, 2.0)}
    uid = {s.name: u for u, s in specs.actions.items()}
    actions = {uid[k]: tensor_utils.pack_tensor(v) for k, v in GAINS.items()}
    connection.send(dm_env_rpc_pb2.StepRequest(actions=actions))  # begins the sequence
    actions[uid["K_I"]] = tensor_utils.pack_tensor(150.0)
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.StepRequest(actions=actions))
    assert e.value.code == INVALID_ARGUMENT
    assert e.value.message == f"actions[{uid['K_I']}] (K_I): 150 is outside [-100, 100]"
    del actions[uid["K_I"]]
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.StepRequest(actions=actions))
    assert e.value.message.startswith(f"actions[{uid['K_I']}] (K_I): missing")


def test_reset_settings_apply_to_later_sequences_but_keep_the_action_mode(connection):
    world = connection.send(dm_env_rpc_pb2.CreateWorldRequest(
        settings=pack(START))).world_name
    specs = connection.send(dm_env_rpc_pb2.JoinWorldRequest(world_name=world)).specs
    alpha = next(u for u, s in specs.observations.items() if s.name == "alpha")
    connection.send(dm_env_rpc_pb2.ResetRequest(settings=pack({"alpha0_deg": 5.0})))
    first = connection.send(dm_env_rpc_pb2.StepRequest(requested_observations=[alpha]))
    assert first.state == dm_env_rpc_pb2.RUNNING
    assert tensor_utils.unpack_tensor(first.observations[alpha]) == pytest.approx(np.radians(5))
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.ResetRequest(settings=pack({"action_mode": "fin"})))
    assert e.value.code == INVALID_ARGUMENT
    assert e.value.message.startswith("settings.action_mode: a world keeps the action mode")
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.ResetWorldRequest(world_name=world,
                                                         settings=pack({"mach0": 9.0})))
    assert e.value.code == INVALID_ARGUMENT and e.value.message.startswith("settings.mach0")


def test_pipelined_requests_get_one_response_each_in_order(dm_target):
    """Requests sent without waiting (dm_env_rpc allows it): answered in order, an error
    in the middle answered in-band while the stream goes on."""
    world = "world-unknown"
    requests = [
        dm_env_rpc_pb2.EnvironmentRequest(create_world=dm_env_rpc_pb2.CreateWorldRequest()),
        dm_env_rpc_pb2.EnvironmentRequest(
            join_world=dm_env_rpc_pb2.JoinWorldRequest(world_name=world)),
        dm_env_rpc_pb2.EnvironmentRequest(step=dm_env_rpc_pb2.StepRequest()),
        dm_env_rpc_pb2.EnvironmentRequest(leave_world=dm_env_rpc_pb2.LeaveWorldRequest()),
        dm_env_rpc_pb2.EnvironmentRequest(
            destroy_world=dm_env_rpc_pb2.DestroyWorldRequest(world_name=world)),
    ]
    with grpc.insecure_channel(dm_target) as channel:
        stub = dm_env_rpc_pb2_grpc.EnvironmentStub(channel)
        answers = [r.WhichOneof("payload") for r in stub.Process(iter(requests), timeout=10)]
    assert answers == ["create_world", "error", "error", "leave_world", "error"]


def test_protocol_state_errors(connection):
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.StepRequest())
    assert e.value.code == FAILED_PRECONDITION
    world = connection.send(dm_env_rpc_pb2.CreateWorldRequest()).world_name
    connection.send(dm_env_rpc_pb2.JoinWorldRequest(world_name=world))
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.DestroyWorldRequest(world_name=world))
    assert e.value.code == FAILED_PRECONDITION  # dm_env_rpc: never destroy the joined world
    connection.send(dm_env_rpc_pb2.LeaveWorldRequest())
    connection.send(dm_env_rpc_pb2.DestroyWorldRequest(world_name=world))
    with pytest.raises(error.DmEnvRpcError) as e:
        connection.send(dm_env_rpc_pb2.JoinWorldRequest(world_name=world))
    assert e.value.code == NOT_FOUND


def test_worlds_belong_to_their_stream(dm_target):
    with grpc.insecure_channel(dm_target) as a, grpc.insecure_channel(dm_target) as b:
        world = dm_connection.Connection(a).send(dm_env_rpc_pb2.CreateWorldRequest()).world_name
        with pytest.raises(error.DmEnvRpcError) as e:
            dm_connection.Connection(b).send(dm_env_rpc_pb2.JoinWorldRequest(world_name=world))
        assert e.value.code == NOT_FOUND


def live_episodes(target):
    with grpc.insecure_channel(target) as channel:
        return env_pb2_grpc.EnvServiceStub(channel).Stats(
            env_pb2.StatsRequest(), timeout=10).live_episodes


def test_stream_end_frees_its_worlds_and_the_session_limit_applies(dm_target):
    proc = ServerProcess(["--max-episodes-per-session", "3"])
    try:
        channel = grpc.insecure_channel(proc.target)
        conn = dm_connection.Connection(channel)
        for _ in range(3):
            conn.send(dm_env_rpc_pb2.CreateWorldRequest())
        assert live_episodes(proc.target) == 3
        with pytest.raises(error.DmEnvRpcError) as e:
            conn.send(dm_env_rpc_pb2.CreateWorldRequest())
        assert e.value.code == RESOURCE_EXHAUSTED
        assert "per-session limit of 3" in e.value.message
        channel.close()
        assert wait_for(lambda: live_episodes(proc.target) == 0), live_episodes(proc.target)
    finally:
        assert proc.stop() == 0, "".join(proc.output)


def test_bearer_token_guards_the_transport(dm_target):
    """The port's access control (docs/security.md) covers dm_env_rpc too."""
    token = "dm-env-rpc-test-token-0123"
    proc = ServerProcess(["--auth-token", token])
    try:
        for metadata in (None, [("authorization", f"Bearer {token}")]):
            with grpc.insecure_channel(proc.target) as channel:
                conn = dm_connection.Connection(channel, metadata)
                if metadata is None:
                    with pytest.raises(grpc.RpcError) as e:
                        conn.send(dm_env_rpc_pb2.CreateWorldRequest())
                    assert e.value.code() == grpc.StatusCode.UNAUTHENTICATED
                else:
                    assert conn.send(dm_env_rpc_pb2.CreateWorldRequest()).world_name
    finally:
        assert proc.stop() == 0, "".join(proc.output)
