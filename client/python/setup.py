"""Builds the aeropilot package with its protobuf/gRPC stubs generated from the
repository's proto/aeropilot/v1/*.proto (never committed, never stale: a new
build regenerates them).

The generator is grpcio-tools when the build environment has it (pip's
isolated build installs it from pyproject.toml's build requirements), else
the system protoc and grpc_python_plugin (Debian: protobuf-compiler,
protobuf-compiler-grpc) for `pip install --no-build-isolation` against
Debian's python3-grpcio. The runtime floors of grpcio and protobuf are the
generator's versions: generated code refuses an older runtime.

The proto directory is ../../proto (a build from the repository checkout) or
$AEROPILOT_PROTO_DIR.
"""
import glob
import os
import pathlib
import shutil
import subprocess
import sys

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = pathlib.Path(__file__).resolve().parent
PROTO_DIR = pathlib.Path(os.environ.get("AEROPILOT_PROTO_DIR", HERE.parent.parent / "proto"))
# gymnasium 1.1: vector.AutoresetMode (AirframeEnv alone also runs on 1.0).
BASE_DEPENDENCIES = ["numpy>=1.21", "gymnasium>=1.1"]


def _protos():
    protos = sorted(glob.glob(str(PROTO_DIR / "aeropilot" / "v1" / "*.proto")))
    if not protos:
        sys.exit(f"aeropilot setup.py: no .proto files under {PROTO_DIR}/aeropilot/v1 "
                 "(build from the repository checkout, or set AEROPILOT_PROTO_DIR)")
    return protos


def _generator():
    """(command prefix for protoc, runtime requirements the output needs)."""
    try:
        import grpc_tools
        from grpc_tools import protoc  # noqa: F401
        import google.protobuf
    except ImportError:
        grpc_tools = None
    if grpc_tools is not None:
        from importlib.metadata import version
        tools_version = version("grpcio-tools")
        include = pathlib.Path(grpc_tools.__file__).parent / "_proto"
        return ([sys.executable, "-m", "grpc_tools.protoc", f"-I{include}"],
                [f"grpcio>={tools_version}", f"protobuf>={google.protobuf.__version__}"])
    protoc, plugin = shutil.which("protoc"), shutil.which("grpc_python_plugin")
    if not protoc or not plugin:
        sys.exit("aeropilot setup.py: neither grpcio-tools nor protoc + grpc_python_plugin "
                 "found to generate the stubs (pip install grpcio-tools, or apt-get install "
                 "protobuf-compiler protobuf-compiler-grpc)")
    return ([protoc, f"--plugin=protoc-gen-grpc_python={plugin}"], ["grpcio", "protobuf"])


class BuildWithStubs(build_py):
    """build_py that first writes aeropilot/_proto/aeropilot/v1/*_pb2*.py into
    the build tree (aeropilot/__init__.py makes them importable as aeropilot.v1)."""

    def run(self):
        super().run()
        command, _ = _generator()
        out = pathlib.Path(self.build_lib) / "aeropilot" / "_proto"
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        subprocess.run([*command, f"-I{PROTO_DIR}", f"--python_out={out}",
                        f"--grpc_python_out={out}", *_protos()], check=True)
        (out / "aeropilot" / "v1" / "__init__.py").write_text("")


setup(cmdclass={"build_py": BuildWithStubs},
      install_requires=BASE_DEPENDENCIES + _generator()[1])
