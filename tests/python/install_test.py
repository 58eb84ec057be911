"""The documented install: a venv made with --system-site-packages and
`pip install --no-deps --no-build-isolation ./client/python` (after the stubs
were generated) gives an importable package with its generated modules."""
import shutil
import subprocess
import sys

import pytest

from conftest import REPO


def test_venv_install_is_importable_and_talks_to_a_server(tmp_path, target):
    if subprocess.run([sys.executable, "-c", "import ensurepip"]).returncode != 0:
        pytest.skip("python3-venv is not installed (apt-get install python3-venv)")
    # Install from a copy: pip builds in the source tree, which other runs share.
    source = tmp_path / "src"
    shutil.copytree(REPO / "client" / "python", source,
                    ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, capture_output=True, timeout=120)
    pip = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "--no-deps",
                          "--no-build-isolation", str(source)],
                         capture_output=True, text=True, timeout=300)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    probe = (
        "import aeropilot, aeropilot.v1.env_pb2, aeropilot.v1.eval_pb2\n"
        "assert 'site-packages' in aeropilot.__file__, aeropilot.__file__\n"
        f"spec = aeropilot.get_spec({target!r})\n"
        "print(spec.episode_steps)\n")
    done = subprocess.run([str(venv / "bin" / "python"), "-c", probe], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "200"
