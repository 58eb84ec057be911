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
drain short). Exit 0 if all hold, 1 with one line per problem otherwise.

Usage: /usr/bin/python3 deploy/k8s/check_manifests.py [DIR]
"""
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
    """(file, owner name, pod template) of every Deployment and Job."""
    for name, doc in docs:
        if doc.get("kind") in ("Deployment", "Job"):
            yield name, doc["metadata"]["name"], doc["spec"]["template"]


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


def check(directory):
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
    templates = list(pod_specs(docs))
    services = {doc["metadata"]["name"]: doc for _, doc in docs if doc.get("kind") == "Service"}

    for name, owner, template in templates:
        labels = template.get("metadata", {}).get("labels", {})
        spec = template["spec"]
        owner_doc = next(d for n, d in docs if n == name and d["metadata"]["name"] == owner)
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
            if argv and argv[0] in ("aeropilot-env-server", "aeropilot-eval-server"):
                if "--address" not in argv or not argv[argv.index("--address") + 1].startswith("0.0.0.0:"):
                    problems.append(f"{name}: {cname} must bind 0.0.0.0 explicitly (--address 0.0.0.0:PORT)")
                problems += shutdown_budget_problems(f"{name}: {cname}", argv, spec)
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
