#!/usr/bin/python3
"""Offline consistency check of deploy/k8s/ (no cluster, no kubectl needed).

kubectl cannot validate without an API server, so this checks what the
manifests promise each other and the image: every file parses; kustomization
lists every manifest; each Deployment's selector matches its pod labels; each
Service selects some pod template and its targetPort names a container port;
gRPC probes point at a container port; claimed PVCs exist; every container
runs a program the image ships (deploy/Dockerfile AEROPILOT_PROGRAMS); the
trainer's dns:/// target names a headless Service on that port, so gRPC sees
every replica; each server's --drain-s plus --shutdown-grace-s fits in the
pod's terminationGracePeriodSeconds (else the kubelet's SIGKILL cuts the
drain short); every container requests CPU and memory and has a memory
limit; each server has gRPC readiness and liveness probes on the port it
listens on; each env server's memory request covers the measured memory per
live episode at its --max-episodes (docs/data/load/load_session.json) and
its limit one --max-message-bytes message on top; a PodDisruptionBudget
that lets one env server go at a time covers every env-server Deployment;
the trainer Job resumes (--resume on a run directory on a writable PVC) and
can replace a failed pod without two of them sharing the directory.
Exit 0 if all hold, 1 with one line per problem otherwise.

The same directory is also decoded strictly into Kubernetes' own types by
deploy/k8s/validate (Go); this script holds the project's own rules.

Usage: /usr/bin/python3 deploy/k8s/check_manifests.py [DIR]
"""
import json
import pathlib
import re
import shlex
import sys

import yaml


def load(directory):
    docs = []
    for path in sorted(directory.glob("*.yaml")):
        for doc in yaml.safe_load_all(path.read_text()):
            if doc:
                docs.append((path.name, doc))
    return docs


def image_programs(dockerfile):
    match = re.search(r'ARG AEROPILOT_PROGRAMS="([^"]+)"', dockerfile.read_text())
    return set(shlex.split(match.group(1))) if match else set()


def pod_specs(docs):
    """(file, owner document, pod template) of every Deployment and Job."""
    for name, doc in docs:
        if doc.get("kind") in ("Deployment", "Job"):
            yield name, doc, doc["spec"]["template"]


# The servers' own defaults (rpc/shutdown_flags.h) and Kubernetes'.
SHUTDOWN_FLAG_DEFAULTS = {"--drain-s": 0.0, "--shutdown-grace-s": 5.0}
KUBERNETES_TERMINATION_GRACE_S = 30


def shutdown_budget_problems(where, argv, pod_spec):
    seconds = dict(SHUTDOWN_FLAG_DEFAULTS)
    for flag in seconds:
        if flag in argv:
            i = argv.index(flag)
            try:
                seconds[flag] = float(argv[i + 1])
            except (IndexError, ValueError):
                return [f"{where}: {flag} needs a number of seconds"]
    needed = sum(seconds.values())
    allowed = pod_spec.get("terminationGracePeriodSeconds", KUBERNETES_TERMINATION_GRACE_S)
    if needed >= allowed:
        return [f"{where}: --drain-s + --shutdown-grace-s = {needed:g} s does not fit in "
                f"terminationGracePeriodSeconds {allowed}"]
    return []


# Where the env server's memory figures come from (docs/hardening.md, "Load").
LOAD_REPORT = pathlib.Path(__file__).resolve().parents[2] / "docs" / "data" / "load" / "load_session.json"
SERVER_PROGRAMS = ("aeropilot-env-server", "aeropilot-eval-server")
QUANTITY_SUFFIXES = {"Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40,
                     "k": 10**3, "M": 10**6, "G": 10**9, "T": 10**12, "": 1}


def quantity_bytes(text):
    """Bytes of a Kubernetes memory quantity (256Mi, 1Gi, 500M, 1048576)."""
    match = re.fullmatch(r"([0-9.]+)([A-Za-z]*)", str(text))
    if not match or match.group(2) not in QUANTITY_SUFFIXES:
        raise ValueError(f"{text} is not a memory quantity")
    return float(match.group(1)) * QUANTITY_SUFFIXES[match.group(2)]


def flag_value(argv, flag):
    if flag in argv and argv.index(flag) + 1 < len(argv):
        return argv[argv.index(flag) + 1]
    return None


def measured_env_memory(report_path):
    """(idle KiB, KiB per live episode) of the env server's load test."""
    report = json.loads(report_path.read_text())
    return report["rss_kib_idle"], report["rounds"][0]["rss_kib_per_live_episode"]


def resource_problems(where, container):
    resources = container.get("resources", {})
    problems = []
    for section, name in (("requests", "cpu"), ("requests", "memory"), ("limits", "memory")):
        if name not in resources.get(section, {}):
            problems.append(f"{where}: no resources.{section}.{name} (the scheduler and the OOM killer need it)")
    return problems


def probe_problems(where, container, argv):
    """A server needs gRPC readiness and liveness probes on its --address port."""
    address = flag_value(argv, "--address") or ""
    port = int(address.rsplit(":", 1)[1]) if re.fullmatch(r".*:\d+", address) else None
    problems = []
    for kind in ("readinessProbe", "livenessProbe"):
        probe = container.get(kind)
        if not probe or "grpc" not in probe:
            problems.append(f"{where}: no {kind} through grpc.health.v1 (grpc: {{port: ...}})")
        elif port is not None and probe["grpc"].get("port") != port:
            problems.append(f"{where}: {kind} on port {probe['grpc'].get('port')}, but the server listens on {port}")
    return problems


def env_memory_problems(where, container, argv, report_path):
    """Memory request >= idle + max episodes x per episode; limit adds one
    largest message received and parsed (2 x --max-message-bytes)."""
    problems = []
    episodes, message_bytes = flag_value(argv, "--max-episodes"), flag_value(argv, "--max-message-bytes")
    if episodes is None or message_bytes is None:
        return [f"{where}: state --max-episodes and --max-message-bytes: the memory is sized from them"]
    resources = container.get("resources", {})
    request, limit = resources.get("requests", {}).get("memory"), resources.get("limits", {}).get("memory")
    if request is None or limit is None:
        return []  # resource_problems names what is missing
    try:
        idle_kib, per_episode_kib = measured_env_memory(report_path)
        needed = (idle_kib + int(episodes) * per_episode_kib) * 1024
        if quantity_bytes(request) < needed:
            problems.append(f"{where}: memory request {request} is below the measured {needed / 2**20:.1f} MiB "
                            f"({idle_kib} KiB idle + {episodes} episodes x {per_episode_kib} KiB, {report_path.name})")
        if quantity_bytes(limit) < needed + 2 * int(message_bytes):
            problems.append(f"{where}: memory limit {limit} is below {(needed + 2 * int(message_bytes)) / 2**20:.1f} MiB "
                            f"(the request's bound plus 2 x --max-message-bytes {message_bytes})")
    except (OSError, KeyError, ValueError) as e:
        problems.append(f"{where}: cannot size the memory: {e}")
    return problems


def allows_one_disruption(pdb, replicas):
    spec = pdb["spec"]
    if "maxUnavailable" in spec:
        value = spec["maxUnavailable"]
        return int(str(value).rstrip("%")) > 0
    if "minAvailable" in spec:
        value = spec["minAvailable"]
        if str(value).endswith("%"):
            return int(value.rstrip("%")) < 100
        return int(value) < replicas
    return False


def disruption_budget_problems(name, owner_doc, labels, pdbs):
    replicas = owner_doc["spec"].get("replicas", 1)
    covering = [p for p in pdbs
                if all(labels.get(k) == v for k, v in p["spec"].get("selector", {}).get("matchLabels", {}).items())]
    if not covering:
        return [f"{name}: no PodDisruptionBudget selects the env-server pods (a node drain may take them all at once)"]
    return [f"{name}: PodDisruptionBudget {p['metadata']['name']} allows no disruption at {replicas} replicas "
            "(node drains would block)" for p in covering if not allows_one_disruption(p, replicas)]


def trainer_resume_problems(where, owner_doc, spec, container, argv):
    """The trainer restarts into its run directory: --resume on a writable PVC,
    and a Job that replaces a failed pod only once it is gone."""
    run_dir = flag_value(argv, "--resume")
    if run_dir is None:
        return [f"{where}: no --resume: a restarted pod would refuse (or overwrite) its run directory"]
    problems = []
    out_dir = flag_value(argv, "--out")
    if out_dir is not None and out_dir != run_dir:
        problems.append(f"{where}: --out {out_dir} is not the --resume directory {run_dir}")
    claims = {v["name"] for v in spec.get("volumes", []) if "persistentVolumeClaim" in v}
    mounts = [m for m in container.get("volumeMounts", [])
              if m["name"] in claims and (run_dir + "/").startswith(m["mountPath"].rstrip("/") + "/")]
    if not mounts:
        problems.append(f"{where}: run directory {run_dir} is not on a PersistentVolumeClaim mount (a new pod would start over)")
    elif any(m.get("readOnly") for m in mounts):
        problems.append(f"{where}: run directory {run_dir} is on a read-only mount")
    if owner_doc["kind"] == "Job":
        job = owner_doc["spec"]
        if job.get("backoffLimit", 6) < 1:
            problems.append(f"{where}: backoffLimit {job.get('backoffLimit')}: a failed pod is never replaced, so nothing resumes")
        elif spec.get("restartPolicy") == "Never" and job.get("podReplacementPolicy") != "Failed":
            problems.append(f"{where}: podReplacementPolicy must be Failed: a replacement must not start "
                            "while the old pod still writes the run directory")
    return problems


def check(directory, load_report=LOAD_REPORT):
    problems = []
    docs = load(directory)
    programs = image_programs(directory.parent / "Dockerfile")
    if not programs:
        problems.append("Dockerfile: no AEROPILOT_PROGRAMS list found")

    for name, doc in docs:
        for key in ("apiVersion", "kind"):
            if key not in doc:
                problems.append(f"{name}: document without {key}")
        if doc.get("kind") != "Kustomization" and not doc.get("metadata", {}).get("name"):
            problems.append(f"{name}: {doc.get('kind')} without metadata.name")

    kustomizations = [doc for _, doc in docs if doc.get("kind") == "Kustomization"]
    manifest_files = {name for name, doc in docs if doc.get("kind") != "Kustomization"}
    for k in kustomizations:
        listed = set(k.get("resources", []))
        for missing in sorted(manifest_files - listed):
            problems.append(f"kustomization.yaml: does not list {missing}")
        for extra in sorted(listed - manifest_files):
            problems.append(f"kustomization.yaml: lists {extra}, which is not here")

    pvcs = {doc["metadata"]["name"] for _, doc in docs if doc.get("kind") == "PersistentVolumeClaim"}
    pdbs = [doc for _, doc in docs if doc.get("kind") == "PodDisruptionBudget"]
    templates = list(pod_specs(docs))
    services = {doc["metadata"]["name"]: doc for _, doc in docs if doc.get("kind") == "Service"}

    for name, owner_doc, template in templates:
        owner = owner_doc["metadata"]["name"]
        labels = template.get("metadata", {}).get("labels", {})
        spec = template["spec"]
        if owner_doc["kind"] == "Deployment":
            selector = owner_doc["spec"].get("selector", {}).get("matchLabels", {})
            if not selector or any(labels.get(k) != v for k, v in selector.items()):
                problems.append(f"{name}: Deployment {owner} selector {selector} does not match pod labels {labels}")
        for volume in spec.get("volumes", []):
            claim = volume.get("persistentVolumeClaim", {}).get("claimName")
            if claim and claim not in pvcs:
                problems.append(f"{name}: {owner} claims PVC {claim}, which no manifest defines")
        for container in spec.get("containers", []):
            cname = f"{owner}/{container['name']}"
            ports = {p["containerPort"] for p in container.get("ports", [])}
            port_names = {p.get("name"): p["containerPort"] for p in container.get("ports", [])}
            argv = container.get("command", []) + container.get("args", [])
            if not argv:
                problems.append(f"{name}: {cname} relies on the image's default command; name the program")
            elif argv[0] not in programs:
                problems.append(f"{name}: {cname} runs {argv[0]}, which the image does not ship ({sorted(programs)})")
            for probe_kind in ("readinessProbe", "livenessProbe", "startupProbe"):
                probe = container.get(probe_kind)
                if probe and "grpc" in probe:
                    port = probe["grpc"]["port"]
                    if port not in ports and port not in port_names:
                        problems.append(f"{name}: {cname} {probe_kind} on port {port}, not a container port")
            problems += resource_problems(f"{name}: {cname}", container)
            if argv and argv[0] in SERVER_PROGRAMS:
                if "--address" not in argv or not argv[argv.index("--address") + 1].startswith("0.0.0.0:"):
                    problems.append(f"{name}: {cname} must bind 0.0.0.0 explicitly (--address 0.0.0.0:PORT)")
                if ("--tls-cert" not in argv and "--auth-token-file" not in argv
                        and "--insecure-public" not in argv):
                    problems.append(f"{name}: {cname} serves plaintext without a token beyond loopback: "
                                    "it refuses to start without --insecure-public (or give it TLS and a token)")
                problems += shutdown_budget_problems(f"{name}: {cname}", argv, spec)
                problems += probe_problems(f"{name}: {cname}", container, argv)
            if argv and argv[0] == "aeropilot-env-server":
                problems += env_memory_problems(f"{name}: {cname}", container, argv, load_report)
                if owner_doc["kind"] == "Deployment":
                    problems += disruption_budget_problems(name, owner_doc, labels, pdbs)
            if argv and argv[0] == "aeropilot-train":
                problems += trainer_resume_problems(f"{name}: {cname}", owner_doc, spec, container, argv)
            for i, arg in enumerate(argv):
                if arg == "--target" and i + 1 < len(argv):
                    target = argv[i + 1]
                    match = re.fullmatch(r"dns:///([a-z0-9-]+):(\d+)", target)
                    if not match:
                        problems.append(f"{name}: {cname} --target {target} is not dns:///SERVICE:PORT")
                        continue
                    service = services.get(match.group(1))
                    if service is None:
                        problems.append(f"{name}: {cname} targets Service {match.group(1)}, which no manifest defines")
                    elif service["spec"].get("clusterIP") != "None":
                        problems.append(f"{name}: Service {match.group(1)} must be headless (clusterIP: None) "
                                        "for round_robin to see every replica")
                    elif int(match.group(2)) not in {p["port"] for p in service["spec"]["ports"]}:
                        problems.append(f"{name}: Service {match.group(1)} has no port {match.group(2)}")

    for sname, service in services.items():
        selector = service["spec"].get("selector", {})
        selected = [t for _, _, t in templates
                    if all(t.get("metadata", {}).get("labels", {}).get(k) == v for k, v in selector.items())]
        if not selected:
            problems.append(f"Service {sname}: selector {selector} matches no pod template")
            continue
        for port in service["spec"].get("ports", []):
            target = port.get("targetPort", port["port"])
            for template in selected:
                container_ports = {}
                for c in template["spec"]["containers"]:
                    for p in c.get("ports", []):
                        container_ports[p.get("name")] = p["containerPort"]
                        container_ports[p["containerPort"]] = p["containerPort"]
                if target not in container_ports:
                    problems.append(f"Service {sname}: targetPort {target} is not a port of the selected pods")
    for pdb in pdbs:
        selector = pdb["spec"].get("selector", {}).get("matchLabels", {})
        if not any(all(t.get("metadata", {}).get("labels", {}).get(k) == v for k, v in selector.items())
                   for _, _, t in templates):
            problems.append(f"PodDisruptionBudget {pdb['metadata']['name']}: selector {selector} matches no pod template")
    return problems


def main():
    directory = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parent)
    problems = check(directory.resolve())
    for p in problems:
        print(f"check_manifests: {p}")
    if not problems:
        print(f"check_manifests: {directory}: consistent")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
