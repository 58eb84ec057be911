"""The package as installed: its stubs are generated from proto/ at install time
(so they match the .proto files), and the Debian route (a venv seeing Debian's
python3-grpcio/protobuf/numpy, stubs from the system protoc) still installs."""
import importlib
import shutil
import subprocess
import sys

import pytest
from google.protobuf import descriptor_pb2

import aeropilot
from conftest import REPO

PROTO_DIR = REPO / "proto"


def _compiled(tmp_path, name):
    """The FileDescriptorProto of proto/aeropilot/v1/<name>.proto compiled now."""
    grpc_tools = pytest.importorskip("grpc_tools.protoc")
    out = tmp_path / f"{name}.pb"
    code = grpc_tools.main(["protoc", f"-I{PROTO_DIR}", f"--descriptor_set_out={out}",
                            str(PROTO_DIR / "aeropilot" / "v1" / f"{name}.proto")])
    assert code == 0
    compiled = descriptor_pb2.FileDescriptorSet.FromString(out.read_bytes()).file[0]
    for message in compiled.message_type:  # generated modules leave json_name out
        _drop_json_names(message)
    return compiled


def _drop_json_names(message):
    for field in message.field:
        field.ClearField("json_name")
    for nested in message.nested_type:
        _drop_json_names(nested)


@pytest.mark.parametrize("name", ["env", "eval"])
def test_installed_stubs_match_the_protos(tmp_path, name):
    assert "site-packages" in aeropilot.__file__, (
        f"tests must run the installed package, got {aeropilot.__file__}")
    module = importlib.import_module(f"aeropilot.v1.{name}_pb2")
    installed = descriptor_pb2.FileDescriptorProto.FromString(module.DESCRIPTOR.serialized_pb)
    assert installed == _compiled(tmp_path, name), (
        f"aeropilot.v1.{name}_pb2 is stale against proto/: rebuild (cmake --build ... "
        "--target aeropilot_python_package)")


def test_debian_route_installs_and_talks_to_a_server(tmp_path, target):
    """/usr/bin/python3's venv with system site packages (grpcio 1.51) plus
    gymnasium from PyPI; setup.py falls back to the system protoc."""
    system_python = "/usr/bin/python3"
    if subprocess.run([system_python, "-c", "import ensurepip, grpc, google.protobuf"]).returncode:
        pytest.skip("Debian's python3-venv / python3-grpcio are not installed")
    if not (shutil.which("protoc") and shutil.which("grpc_python_plugin")):
        pytest.skip("protobuf-compiler / protobuf-compiler-grpc are not installed")
    source = tmp_path / "src"  # pip builds in the source tree: build a copy
    shutil.copytree(REPO / "client" / "python", source,
                    ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__", "_proto"))
    venv = tmp_path / "venv"
    subprocess.run([system_python, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, capture_output=True, timeout=120)
    pip = [str(venv / "bin" / "pip"), "install", "-q", "--disable-pip-version-check"]
    done = subprocess.run(pip + ["gymnasium"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    done = subprocess.run(pip + ["--no-deps", "--no-build-isolation", str(source)],
                          capture_output=True, text=True, timeout=300,
                          env={"PATH": "/usr/bin:/bin", "AEROPILOT_PROTO_DIR": str(PROTO_DIR)})
    assert done.returncode == 0, done.stdout + done.stderr
    probe = ("import grpc, aeropilot\n"
             "assert 'site-packages' in aeropilot.__file__, aeropilot.__file__\n"
             f"env = aeropilot.AirframeEnv({target!r})\n"
             "obs, info = env.reset(seed=1)\n"
             "print(grpc.__version__, env.server_spec.episode_steps, obs in env.observation_space)\n")
    done = subprocess.run([str(venv / "bin" / "python"), "-c", probe], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    version, steps, inside = done.stdout.split()
    assert version == subprocess.run([system_python, "-c", "import grpc; print(grpc.__version__)"],
                                     capture_output=True, text=True).stdout.strip()
    assert (steps, inside) == ("200", "True")
