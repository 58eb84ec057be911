#!/usr/bin/env python3
"""The library graph of docs/architecture.md, checked on the sources.

Every project include ("folder/file.h") of a C++ file must point into a folder
its own folder may depend on (LAYERS below, the graph as built). The first
rule of the graph: nothing under server/ includes anything under trainer/.
The checker is first run on a small tree with known violations, so a checker
that finds nothing cannot pass.

    include_layering_test.py REPO_ROOT
"""
import pathlib
import re
import sys
import tempfile

# folder -> the project folders its files may include (itself always allowed).
# Generated protocol headers ("aeropilot/v1/...") are outside this graph.
LAYERS = {
    "util": [],
    "server/sim": [],
    "nn": [],
    "rpc": [],
    # Prometheus metrics: endpoint, gRPC interceptor, rejections, scraped values.
    "metrics": [],
    "server/protocol": ["server/sim"],
    "server/env": ["server/sim", "server/protocol", "rpc", "metrics"],
    "server/dm_env_rpc": ["server/env", "server/sim", "server/protocol"],
    # The env server's main registers the transports (EnvService, dm_env_rpc).
    "server/env/main.cc": ["server/env", "server/dm_env_rpc", "rpc", "metrics"],
    "server/eval": ["server/sim", "server/protocol", "nn", "rpc", "metrics"],
    "trainer": ["nn", "rpc"],
    "tools/gainfit": ["server/eval", "server/sim"],
    "tools/baseline": ["server/eval", "server/sim"],
    "deploy/probes": ["rpc"],
}
# Test, benchmark and fuzz code may include any library, but never the inside
# of a binary's main.
FREE = ["tests", "bench", "fuzz"]
# Header-only helpers every layer may use.
UNIVERSAL = ["util"]
PROJECT_ROOTS = ["server", "nn", "rpc", "metrics", "util", "trainer", "tools", "deploy", "tests", "bench", "fuzz"]
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


def owner(path: str) -> str | None:
    """The LAYERS folder a repository path belongs to (the longest match)."""
    best = None
    for folder in list(LAYERS) + FREE:
        if path == folder or path.startswith(folder + "/"):
            if best is None or len(folder) > len(best):
                best = folder
    return best


def violations(root: pathlib.Path) -> list[str]:
    found = []
    for source in sorted(root.rglob("*")):
        if source.suffix not in (".h", ".cc") or not source.is_file():
            continue
        rel = source.relative_to(root).as_posix()
        if rel.startswith(("build", ".git")):
            continue
        layer = owner(rel)
        if layer is None or layer in FREE:
            continue
        allowed = [layer] + LAYERS[layer] + UNIVERSAL
        for included in INCLUDE.findall(source.read_text(errors="replace")):
            if included.split("/")[0] not in PROJECT_ROOTS:
                continue  # a generated or third-party header
            target = owner(included) or included.split("/")[0]
            if target not in allowed:
                found.append(f"{rel}: includes \"{included}\" ({layer} may include {', '.join(allowed)})")
    return found


def self_check() -> None:
    """Known-bad tree: both violations must be found, the good include not."""
    with tempfile.TemporaryDirectory() as tmp:
        root = pathlib.Path(tmp)
        files = {
            "server/eval/bad.cc": '#include "trainer/ddpg/agent.h"\n#include "server/sim/episode.h"\n',
            "server/sim/bad.h": '#include "rpc/server_security.h"\n',
            "trainer/good.cc": '#include "nn/policy.h"\n#include "aeropilot/v1/env.pb.h"\n',
        }
        for name, text in files.items():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_text(text)
        found = violations(root)
        assert len(found) == 2, found
        assert any("server/eval/bad.cc" in v and "trainer/ddpg" in v for v in found), found
        assert any("server/sim/bad.h" in v for v in found), found


def main() -> int:
    self_check()
    root = pathlib.Path(sys.argv[1])
    found = violations(root)
    for v in found:
        print(v)
    print(f"include layering: {len(found)} violation(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
