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
