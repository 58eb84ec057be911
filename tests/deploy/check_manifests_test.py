"""deploy/k8s/check_manifests.py: the shipped manifests pass, and each kind of
inconsistency it promises to find is found in a broken copy of them."""
import json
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


def test_plaintext_without_insecure_public_is_found(k8s):
    edit_pod(k8s, "eval-server.yaml", lambda spec: container_args(spec).remove("--insecure-public"))
    assert any("refuses to start without --insecure-public" in p for p in check_manifests.check(k8s))


def test_a_program_the_image_does_not_ship_is_found(k8s):
    edit_pod(k8s, "eval-server.yaml", lambda spec: container_args(spec).__setitem__(0, "aeropilot-nope"))
    assert any("runs aeropilot-nope, which the image does not ship" in p
               for p in check_manifests.check(k8s))


def test_a_manifest_missing_from_the_kustomization_is_found(k8s):
    shutil.copy(k8s / "eval-server.yaml", k8s / "eval-server-copy.yaml")
    assert any("does not list eval-server-copy.yaml" in p for p in check_manifests.check(k8s))


def edit_doc(directory, file_name, kind, change):
    path = directory / file_name
    docs = list(yaml.safe_load_all(path.read_text()))
    for doc in docs:
        if doc and doc.get("kind") == kind:
            change(doc)
    path.write_text(yaml.safe_dump_all(docs))


def container(pod_spec):
    return pod_spec["containers"][0]


def test_a_container_without_memory_limit_is_found(k8s):
    edit_pod(k8s, "eval-server.yaml", lambda spec: container(spec)["resources"].pop("limits"))
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "eval-server/eval-server: no resources.limits.memory" in problems[0]


def test_a_server_without_readiness_probe_is_found(k8s):
    edit_pod(k8s, "env-server.yaml", lambda spec: container(spec).pop("readinessProbe"))
    problems = check_manifests.check(k8s)
    assert problems == ["env-server.yaml: env-server/env-server: no readinessProbe through "
                        "grpc.health.v1 (grpc: {port: ...})"], problems


def test_a_liveness_probe_on_another_port_than_the_server_is_found(k8s):
    def other_port(spec):
        container(spec)["ports"].append({"name": "other", "containerPort": 50052})
        container(spec)["livenessProbe"]["grpc"]["port"] = 50052
    edit_pod(k8s, "eval-server.yaml", other_port)
    problems = check_manifests.check(k8s)
    assert any("livenessProbe on port 50052, but the server listens on 50051" in p for p in problems), problems


def test_an_env_server_memory_request_below_the_measured_need_is_found(k8s):
    def more_episodes(spec):
        args = container_args(spec)
        args[args.index("--max-episodes") + 1] = "65536"  # 17,328 + 65,536 x 0.8648 KiB = 72.3 MiB > 64Mi
    edit_pod(k8s, "env-server.yaml", more_episodes)
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "memory request 64Mi is below the measured 72.3 MiB" in problems[0]
    assert "17328 KiB idle + 65536 episodes x 0.8648 KiB" in problems[0]


def test_an_env_server_memory_limit_without_room_for_a_message_is_found(k8s):
    def bigger_messages(spec):
        args = container_args(spec)
        args[args.index("--max-message-bytes") + 1] = str(128 << 20)
    edit_pod(k8s, "env-server.yaml", bigger_messages)
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "memory limit 256Mi is below 286.8 MiB" in problems[0]


def test_the_memory_rule_reads_the_load_report(k8s, tmp_path):
    report = json.loads(check_manifests.LOAD_REPORT.read_text())
    report["rounds"][0]["rss_kib_per_live_episode"] = 4.0  # 17,328 + 16,384 x 4 KiB = 80.9 MiB
    heavier = tmp_path / "heavier.json"
    heavier.write_text(json.dumps(report))
    assert check_manifests.check(k8s) == []
    problems = check_manifests.check(k8s, load_report=heavier)
    assert any("memory request 64Mi is below the measured 80.9 MiB" in p for p in problems), problems


def test_an_env_server_without_the_sizing_flags_is_found(k8s):
    def no_bound(spec):
        args = container_args(spec)
        i = args.index("--max-episodes")
        del args[i:i + 2]
    edit_pod(k8s, "env-server.yaml", no_bound)
    assert any("state --max-episodes and --max-message-bytes" in p for p in check_manifests.check(k8s))


def test_env_servers_without_a_disruption_budget_are_found(k8s):
    path = k8s / "env-server.yaml"
    docs = [d for d in yaml.safe_load_all(path.read_text()) if d["kind"] != "PodDisruptionBudget"]
    path.write_text(yaml.safe_dump_all(docs))
    problems = check_manifests.check(k8s)
    assert problems == ["env-server.yaml: no PodDisruptionBudget selects the env-server pods "
                        "(a node drain may take them all at once)"], problems


def test_a_disruption_budget_that_allows_no_disruption_is_found(k8s):
    def min_available_all(pdb):
        del pdb["spec"]["maxUnavailable"]
        pdb["spec"]["minAvailable"] = 3
    edit_doc(k8s, "env-server.yaml", "PodDisruptionBudget", min_available_all)
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "PodDisruptionBudget env-server allows no disruption at 3 replicas" in problems[0]


def test_a_disruption_budget_that_selects_nothing_is_found(k8s):
    edit_doc(k8s, "env-server.yaml", "PodDisruptionBudget",
             lambda pdb: pdb["spec"]["selector"]["matchLabels"].update({"app.kubernetes.io/component": "env"}))
    problems = check_manifests.check(k8s)
    assert any("PodDisruptionBudget env-server: selector" in p and "matches no pod template" in p
               for p in problems), problems
    assert any("no PodDisruptionBudget selects the env-server pods" in p for p in problems), problems


def test_a_trainer_without_resume_is_found(k8s):
    def no_resume(spec):
        args = container_args(spec)
        i = args.index("--resume")
        del args[i:i + 2]
    edit_pod(k8s, "trainer-job.yaml", no_resume)
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "aeropilot-train/trainer: no --resume" in problems[0]


def test_a_trainer_run_directory_off_the_volume_is_found(k8s):
    def elsewhere(spec):
        args = container_args(spec)
        for flag in ("--out", "--resume"):
            args[args.index(flag) + 1] = "/tmp/run"
    edit_pod(k8s, "trainer-job.yaml", elsewhere)
    problems = check_manifests.check(k8s)
    assert problems == ["trainer-job.yaml: aeropilot-train/trainer: run directory /tmp/run is not on a "
                        "PersistentVolumeClaim mount (a new pod would start over)"], problems


def test_a_trainer_job_that_never_replaces_its_pod_is_found(k8s):
    edit_doc(k8s, "trainer-job.yaml", "Job", lambda job: job["spec"].update(backoffLimit=0))
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "backoffLimit 0: a failed pod is never replaced" in problems[0]


def test_a_trainer_job_that_may_overlap_two_pods_is_found(k8s):
    edit_doc(k8s, "trainer-job.yaml", "Job", lambda job: job["spec"].pop("podReplacementPolicy"))
    problems = check_manifests.check(k8s)
    assert len(problems) == 1, problems
    assert "podReplacementPolicy must be Failed" in problems[0]


def test_a_deployment_selector_is_checked_beside_a_service_of_the_same_name(k8s):
    # env-server.yaml holds a Service, a Deployment and a PDB all named env-server.
    edit_doc(k8s, "env-server.yaml", "Deployment",
             lambda d: d["spec"]["selector"]["matchLabels"].update({"app.kubernetes.io/component": "env"}))
    problems = check_manifests.check(k8s)
    assert any("Deployment env-server selector" in p and "does not match pod labels" in p for p in problems), problems
