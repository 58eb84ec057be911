"""deploy/k8s/check_manifests.py: the shipped manifests pass, and each kind of
inconsistency it promises to find is found in a broken copy of them."""
import pathlib
import shutil
import sys

import pytest
import yaml

DEPLOY = pathlib.Path(__file__).resolve().parents[2] / "deploy"
sys.path.insert(0, str(DEPLOY / "k8s"))
import check_manifests  # noqa: E402  (found through the path above)


@pytest.fixture
def k8s(tmp_path):
    """A copy of deploy/k8s beside a copy of the Dockerfile (the checker reads ../Dockerfile)."""
    shutil.copy(DEPLOY / "Dockerfile", tmp_path / "Dockerfile")
    return pathlib.Path(shutil.copytree(DEPLOY / "k8s", tmp_path / "k8s"))


def edit_pod(directory, file_name, change):
    path = directory / file_name
    docs = list(yaml.safe_load_all(path.read_text()))
    for doc in docs:
        if doc and doc.get("kind") in ("Deployment", "Job"):
            change(doc["spec"]["template"]["spec"])
    path.write_text(yaml.safe_dump_all(docs))


def container_args(pod_spec):
    return pod_spec["containers"][0]["args"]


def test_the_shipped_manifests_are_consistent():
    assert check_manifests.check(DEPLOY / "k8s") == []


def test_the_copy_is_consistent_before_it_is_broken(k8s):
    assert check_manifests.check(k8s) == []


def test_a_drain_longer_than_the_termination_grace_is_found(k8s):
    def longer_drain(spec):
        args = container_args(spec)
        args[args.index("--drain-s") + 1] = "30"
    edit_pod(k8s, "eval-server.yaml", longer_drain)
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "eval-server" in problems[0]
    assert "--drain-s + --shutdown-grace-s = 40 s" in problems[0]
    assert "terminationGracePeriodSeconds 20" in problems[0]


def test_the_server_defaults_count_when_the_flags_are_absent(k8s):
    def defaults_only(spec):
        args = container_args(spec)
        for flag in ("--drain-s", "--shutdown-grace-s"):
            i = args.index(flag)
            del args[i:i + 2]
        spec["terminationGracePeriodSeconds"] = 5  # the default grace alone is 5 s
    edit_pod(k8s, "env-server.yaml", defaults_only)
    problems = check_manifests.check(k8s)
    assert any("= 5 s does not fit in terminationGracePeriodSeconds 5" in p for p in problems), problems


def test_a_server_bound_to_loopback_is_found(k8s):
    def loopback(spec):
        args = container_args(spec)
        args[args.index("--address") + 1] = "127.0.0.1:50051"
    edit_pod(k8s, "env-server.yaml", loopback)
    assert any("must bind 0.0.0.0" in p for p in check_manifests.check(k8s))


def test_a_program_the_image_does_not_ship_is_found(k8s):
    edit_pod(k8s, "eval-server.yaml", lambda spec: container_args(spec).__setitem__(0, "aeropilot-nope"))
    assert any("runs aeropilot-nope, which the image does not ship" in p
               for p in check_manifests.check(k8s))


def test_a_manifest_missing_from_the_kustomization_is_found(k8s):
    shutil.copy(k8s / "eval-server.yaml", k8s / "eval-server-copy.yaml")
    assert any("does not list eval-server-copy.yaml" in p for p in check_manifests.check(k8s))
