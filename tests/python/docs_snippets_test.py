"""The Python snippets of docs/python.md and README.md run against a real server
(those that need a file the test does not have, a checkpoint under runs/, are left out)."""
import re

import pytest

from conftest import REPO

DOCS = [REPO / "docs" / "python.md", REPO / "README.md"]


def snippets():
    for path in DOCS:
        for k, code in enumerate(re.findall(r"```python\n(.*?)```", path.read_text(), re.S)):
            if "runs/" not in code:
                yield pytest.param(code, id=f"{path.name}-{k}")


@pytest.mark.parametrize("code", list(snippets()))
def test_snippet_runs(code, target):
    exec(compile(code.replace("127.0.0.1:50051", target), "<snippet>", "exec"), {})


def test_the_documents_have_snippets():
    assert len(list(snippets())) >= 6


def test_the_documented_pdoc_command_builds_the_api_reference(tmp_path):
    """docs/python.md's pdoc command (the docs extra), into a scratch directory."""
    import shlex
    import subprocess
    import sys
    line = next(l for l in (REPO / "docs" / "python.md").read_text().splitlines()
                if l.startswith(".venv/bin/pdoc "))
    args = shlex.split(line)[1:]
    args[args.index("-o") + 1] = str(tmp_path)
    done = subprocess.run([sys.executable, "-m", "pdoc", *args], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    page = (tmp_path / "aeropilot.html").read_text()
    for name in ("AirframeEnv", "VectorAirframeEnv", "Policy.decision_interval", "fly_policy"):
        assert f'id="{name}"' in page, name
    assert (tmp_path / "aeropilot" / "observations.html").exists()
