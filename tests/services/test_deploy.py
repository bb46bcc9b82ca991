"""docker-compose.yml, the Dockerfile and the Kubernetes manifests of deploy/ cannot run here (no
Docker engine, no cluster): they parse, and every service, port, environment variable, command and
module they name exists in the code. The object-storage variants (docker-compose.s3.yml, the kustomize
overlay deploy/overlays/object-storage/) mount no shared volume in any cadforge service and set the bucket's
URL and the AWS environment."""

from __future__ import annotations

import copy
import importlib
import re
import shlex
import shutil
import subprocess

import yaml

from .conftest import ROOT

CADFORGE_SERVICES = ("api", "scheduler", "worker", "packager")
SERVICE_NAMES = {"postgres", "redis", "migrations", *CADFORGE_SERVICES}
STORAGE = "/data/releases"


def _compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


BASE = ROOT / "deploy" / "base"
OVERLAY = ROOT / "deploy" / "overlays" / "object-storage"


def _manifests() -> list[dict]:
    kustomization = yaml.safe_load((BASE / "kustomization.yaml").read_text())
    docs = []
    for name in kustomization["resources"]:
        docs += [d for d in yaml.safe_load_all((BASE / name).read_text()) if d]
    return docs


def _typer_commands():
    """The commands of the one ``cadforge`` app, the service commands included (through the entry point)."""
    import typer

    from cadforge.cli import app

    return typer.main.get_command(app).commands


def _check_command(argv: list[str], where: str) -> None:
    """A command line of a container: cadforge/celery/alembic/python -m, with options the code has."""
    head, *rest = argv
    if head in ("sh", "bash") and rest[:1] == ["-c"]:
        return _check_command(shlex.split(rest[1]), where)
    if head == "cadforge":
        from services.cli import COMMANDS

        sub, *opts = rest
        assert sub in COMMANDS and sub in _typer_commands(), f"{where}: cadforge {sub} is not a service command"
        known = {o for p in _typer_commands()[sub].params for o in p.opts}
        for opt in opts:
            if opt.startswith("--"):
                assert opt in known, f"{where}: cadforge {sub} has no option {opt}"
    elif head == "celery":
        assert rest[:2] == ["-A", "services.worker.app"], where
        assert hasattr(importlib.import_module("services.worker.app"), "app")
    elif head == "alembic":
        assert rest == ["upgrade", "head"] and (ROOT / "alembic.ini").is_file() and (ROOT / "migrations" / "env.py").is_file()
    elif head == "python" and rest[0] == "-c":
        compile(rest[1], where, "exec")  # stdlib-only inline check
    elif head == "python":
        assert rest[0] == "-m", where
        if rest[1] == "services.health":
            from services.health import SERVICES

            assert rest[2] in SERVICES, where
        else:
            importlib.import_module(rest[1])
    elif head in ("redis-server", "redis-cli", "pg_isready"):
        pass  # the official images' tools
    else:
        raise AssertionError(f"{where}: unknown command {argv}")


def _command_port(argv: list[str]) -> int | None:
    return int(argv[argv.index("--port") + 1]) if "--port" in argv else None


def _env_names(text: str) -> set[str]:
    return set(re.findall(r"\bCADFORGE_[A-Z0-9_]+", text))


def test_compose_services_commands_ports_and_volumes():
    compose = _compose()
    services = compose["services"]
    assert set(services) == SERVICE_NAMES
    for name in ("postgres", "redis", *CADFORGE_SERVICES):
        assert "healthcheck" in services[name], name
    assert services["migrations"]["command"] == ["alembic", "upgrade", "head"]
    assert services["migrations"]["restart"] == "no"
    for name in CADFORGE_SERVICES:
        svc = services[name]
        _check_command(svc["command"], f"compose {name}")
        _check_command(svc["healthcheck"]["test"][1:] if svc["healthcheck"]["test"][0] == "CMD"
                       else ["sh", "-c", svc["healthcheck"]["test"][1]], f"compose {name} healthcheck")
        assert f"releases:{STORAGE}" in svc["volumes"], name
        env = svc["environment"]
        assert env["CADFORGE_STORAGE"] == STORAGE and env["CADFORGE_DATABASE_URL"].startswith("postgresql+psycopg://")
        assert "@postgres:5432/" in env["CADFORGE_DATABASE_URL"] and env["CADFORGE_BROKER_URL"] == "redis://redis:6379/0"
        deps = svc["depends_on"]
        assert deps["migrations"]["condition"] == "service_completed_successfully"
        assert deps["postgres"]["condition"] == deps["redis"]["condition"] == "service_healthy"
    api = services["api"]
    port = _command_port(api["command"])
    assert api["ports"] == [f"{port}:{port}"] and f"127.0.0.1:{port}/healthz" in api["healthcheck"]["test"][-1]
    worker = services["worker"]
    assert "container_name" not in worker and "ports" not in worker  # docker compose up --scale worker=8
    assert worker["command"][worker["command"].index("--hostname") + 1].startswith("worker@")
    assert "worker@$$HOSTNAME" in worker["healthcheck"]["test"][1]
    assert {"limits", "reservations"} <= set(worker["deploy"]["resources"])
    assert set(compose["volumes"]) == {"pgdata", "releases"}


def test_every_environment_variable_exists_in_the_settings():
    from services.common.settings import environment_variables

    known = environment_variables()
    for path in [ROOT / "docker-compose.yml", ROOT / "docker-compose.s3.yml", ROOT / "Dockerfile",
                 *sorted((ROOT / "deploy").rglob("*.yaml"))]:
        unknown = _env_names(path.read_text()) - known
        assert not unknown, f"{path.name} names variables no service reads: {sorted(unknown)}"
    for required in ("CADFORGE_DATABASE_URL", "CADFORGE_BROKER_URL", "CADFORGE_QUEUE", "CADFORGE_STORAGE",
                     "CADFORGE_API_KEYS", "CADFORGE_QUEUE_DEPTH", "CADFORGE_TIME_LIMIT_S", "CADFORGE_VISIBILITY_TIMEOUT_S"):
        assert required in known


def test_dockerfile_copies_what_exists():
    text = (ROOT / "Dockerfile").read_text()
    for src in re.findall(r"^COPY (.+) \S+$", text, re.M):
        for part in src.split():
            assert (ROOT / part).exists(), part
    cmd = yaml.safe_load(re.search(r"^CMD (.+)$", text, re.M).group(1))
    _check_command(cmd, "Dockerfile CMD")
    assert f"CADFORGE_STORAGE={STORAGE}" in text


def test_kubernetes_manifests():
    docs = _manifests()
    kinds = {(d["kind"], d["metadata"]["name"]) for d in docs}
    for name in CADFORGE_SERVICES:
        assert ("Deployment", f"cadforge-{name}") in kinds, name
    assert {("StatefulSet", "cadforge-postgres"), ("Deployment", "cadforge-redis"), ("Job", "cadforge-migrations"),
            ("Service", "cadforge-api"), ("Service", "cadforge-redis"), ("Service", "cadforge-postgres"),
            ("ScaledObject", "cadforge-worker"), ("PersistentVolumeClaim", "cadforge-releases"),
            ("ConfigMap", "cadforge-config"), ("Secret", "cadforge-secrets"), ("Namespace", "cadforge")} <= kinds
    by = {(d["kind"], d["metadata"]["name"]): d for d in docs}
    config = by[("ConfigMap", "cadforge-config")]["data"]
    secret = by[("Secret", "cadforge-secrets")]["stringData"]
    assert config["CADFORGE_STORAGE"] == STORAGE and "CADFORGE_DATABASE_URL" in secret and "CADFORGE_API_KEYS" in secret
    assert by[("PersistentVolumeClaim", "cadforge-releases")]["spec"]["accessModes"] == ["ReadWriteMany"]
    services = {d["metadata"]["name"]: d for d in docs if d["kind"] == "Service"}
    for doc in docs:
        if doc["kind"] not in ("Deployment", "StatefulSet", "Job"):
            continue
        name = doc["metadata"]["name"]
        pod = doc["spec"]["template"]["spec"]
        if doc["kind"] != "Job":
            assert doc["spec"]["selector"]["matchLabels"].items() <= doc["spec"]["template"]["metadata"]["labels"].items()
        for c in pod["containers"]:
            assert {"requests", "limits"} <= set(c["resources"]), name
            argv = c.get("command")
            if c["image"] == "cadforge":
                _check_command(argv, name)
                refs = {r[k]["name"] for r in c.get("envFrom", []) for k in r}
                assert refs == {"cadforge-config", "cadforge-secrets"}, name
                for var in re.findall(r"\$\((\w+)\)", " ".join(argv)):
                    assert var in {e["name"] for e in c.get("env", [])}, (name, var)
                for probe in ("livenessProbe", "readinessProbe"):
                    if "exec" in c.get(probe, {}):
                        _check_command(c[probe]["exec"]["command"], f"{name} {probe}")
                if name != "cadforge-migrations":
                    mounts = {m["mountPath"]: m["name"] for m in c["volumeMounts"]}
                    assert mounts.get(STORAGE) == "releases", name
                    claims = {v["name"]: v["persistentVolumeClaim"]["claimName"] for v in pod["volumes"]}
                    assert claims["releases"] == "cadforge-releases", name
            port = _command_port(argv or [])
            declared = {p["containerPort"] for p in c.get("ports", [])}
            if port is not None:
                assert declared == {port}, name
                for probe in ("livenessProbe", "readinessProbe"):
                    if "httpGet" in c.get(probe, {}):
                        assert c[probe]["httpGet"]["port"] == port and c[probe]["httpGet"]["path"] == "/healthz"
            svc = services.get(name)
            if svc is not None:
                assert svc["spec"]["selector"].items() <= doc["spec"]["template"]["metadata"]["labels"].items()
                assert {p["targetPort"] for p in svc["spec"]["ports"]} <= declared, name
    worker = by[("Deployment", "cadforge-worker")]["spec"]["template"]["spec"]
    assert worker["terminationGracePeriodSeconds"] > int(config["CADFORGE_TIME_LIMIT_S"])
    scaled = by[("ScaledObject", "cadforge-worker")]["spec"]
    assert scaled["scaleTargetRef"]["name"] == "cadforge-worker"
    (trigger,) = scaled["triggers"]
    assert trigger["type"] == "redis" and trigger["metadata"]["listName"] == config["CADFORGE_QUEUE"]
    host, port = trigger["metadata"]["address"].split(":")
    assert host.split(".")[0] == "cadforge-redis" and int(port) == services["cadforge-redis"]["spec"]["ports"][0]["port"]
    assert config["CADFORGE_BROKER_URL"] == f"redis://cadforge-redis:{port}/{trigger['metadata']['databaseIndex']}"
    assert int(config["CADFORGE_QUEUE_DEPTH"]) >= int(trigger["metadata"]["listLength"]) * scaled["maxReplicaCount"]
    from services.common.settings import WorkerSettings

    WorkerSettings(soft_time_limit_s=config["CADFORGE_SOFT_TIME_LIMIT_S"], time_limit_s=config["CADFORGE_TIME_LIMIT_S"],
                   visibility_timeout_s=config["CADFORGE_VISIBILITY_TIMEOUT_S"])  # the limits are ordered
    listed = set(yaml.safe_load((BASE / "kustomization.yaml").read_text())["resources"])
    assert listed == {p.name for p in BASE.glob("*.yaml")} - {"kustomization.yaml"}
    assert yaml.safe_load((ROOT / "deploy" / "kustomization.yaml").read_text())["resources"] == ["base"]


def test_the_one_cli_registers_the_service_commands_through_the_entry_point():
    """``cadforge`` and ``python -m services.cli`` are one app; the library names no ``services`` module."""
    import subprocess
    import sys
    from importlib.metadata import entry_points

    from cadforge.cli import COMMANDS_GROUP
    from services.cli import COMMANDS, register

    (point,) = [p for p in entry_points(group=COMMANDS_GROUP) if p.name == "services"]
    assert point.load() is register  # pip install -e . registered it
    from cadforge.cli import app

    registered = {info.name: info.callback for info in app.registered_commands}
    assert {name: registered.get(name) for name in COMMANDS} == COMMANDS  # once each, from services.cli
    assert len(app.registered_commands) == len(registered)
    commands = _typer_commands()
    assert {"generate", "verify", *CADFORGE_SERVICES, "migrate"} <= set(commands)
    for path in sorted((ROOT / "cadforge").rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"^\s*(from|import)\s+services\b", text, re.M), f"{path} imports services"
    for argv in (["-m", "cadforge.cli", "scheduler", "--help"], ["-m", "services.cli", "scheduler", "--help"]):
        done = subprocess.run([sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0 and "--once" in done.stdout, (argv, done.stderr)
    used = set()
    for path in sorted((ROOT / "bench").glob("*.py")):  # the benchmarks start services with python -m services.cli
        used |= set(re.findall(r'"-m", "services\.cli", "(\w+)"', path.read_text(encoding="utf-8")))
    assert used and used <= set(COMMANDS), used


# the object-storage variants -------------------------------------------------------------------------
class _Reset(list):
    """Compose's ``!reset`` value: the override replaces the base's value instead of merging with it."""


def _compose_loader() -> type[yaml.SafeLoader]:
    class Loader(yaml.SafeLoader):
        pass

    Loader.add_constructor("!reset", lambda loader, node: _Reset(loader.construct_sequence(node))
                           if isinstance(node, yaml.SequenceNode) else _Reset())
    return Loader


def _merge_compose(base: dict, override: dict) -> dict:
    """``docker compose -f base -f override`` for what these files use: mappings merge, ``!reset`` replaces,
    other values replace (volumes and ports of a service would merge by target; the override only resets them)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, _Reset):
            out[key] = list(value)
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge_compose(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def test_compose_object_storage_override_mounts_no_shared_volume():
    override = yaml.load((ROOT / "docker-compose.s3.yml").read_text(), Loader=_compose_loader())
    compose = _merge_compose(_compose(), override)
    services = compose["services"]
    assert {"seaweedfs", "bucket"} <= set(services) and "s3data" in compose["volumes"]
    bucket = services["bucket"]
    _check_command(bucket["command"], "compose s3 bucket")
    assert bucket["restart"] == "no" and "mkdir('cadforge')" in bucket["command"][-1]
    endpoint = bucket["environment"]["AWS_ENDPOINT_URL"]
    host, port = endpoint.removeprefix("http://").split(":")
    assert host == "seaweedfs" and f"-s3.port={port}" in services["seaweedfs"]["command"]
    for name in CADFORGE_SERVICES:
        svc = services[name]
        assert svc["volumes"] == [], name  # the shared releases volume is gone
        env = svc["environment"]
        assert env["CADFORGE_STORAGE"].startswith("s3://cadforge/"), name
        assert env["AWS_ENDPOINT_URL"] == endpoint and env["AWS_REGION"], name
        assert env["AWS_ACCESS_KEY_ID"] and env["AWS_SECRET_ACCESS_KEY"], name
        assert env["CADFORGE_DATABASE_URL"].startswith("postgresql+psycopg://"), name  # the base's, merged
        assert svc["depends_on"]["bucket"]["condition"] == "service_completed_successfully", name
        assert svc["depends_on"]["migrations"]["condition"] == "service_completed_successfully", name
    from services.common.settings import WorkerSettings

    assert WorkerSettings(storage=services["worker"]["environment"]["CADFORGE_STORAGE"]).storage.startswith("s3://")


def _json_patch(doc: dict, ops: list[dict]) -> None:
    """The RFC 6902 operations the overlay uses (replace, remove, add) on ``doc``, in place."""
    for op in ops:
        *parents, last = [int(p) if p.isdigit() else p for p in op["path"].lstrip("/").split("/")]
        node = doc
        for part in parents:
            node = node[part]
        if op["op"] == "remove":
            del node[last]
        elif op["op"] in ("replace", "add"):
            assert op["op"] == "add" or last in node or isinstance(node, list), op["path"]
            node[last] = copy.deepcopy(op["value"])
        else:
            raise AssertionError(f"unsupported op {op}")


def _overlay_manifests() -> list[dict]:
    """``kubectl kustomize deploy/overlays/object-storage`` for what the overlay uses: strategic-merge patches of a
    ConfigMap/Secret (data merged) or a ``$patch: delete``, and JSON 6902 patches on a target name pattern."""
    kustomization = yaml.safe_load((OVERLAY / "kustomization.yaml").read_text())
    assert kustomization["resources"] == ["../../base"]
    docs = _manifests()
    for patch in kustomization["patches"]:
        body = yaml.safe_load((OVERLAY / patch["path"]).read_text())
        if "target" in patch:
            target = patch["target"]
            matched = [d for d in docs if d["kind"] == target["kind"]
                       and re.fullmatch(target["name"], d["metadata"]["name"])]
            assert matched, patch
            for doc in matched:
                _json_patch(doc, body)
            continue
        key = (body["kind"], body["metadata"]["name"])
        (doc,) = [d for d in docs if (d["kind"], d["metadata"]["name"]) == key]
        if body.get("$patch") == "delete":
            docs.remove(doc)
        else:
            for field in ("data", "stringData"):
                if field in body:
                    doc.setdefault(field, {}).update(body[field])
    return docs


def _pod_volumes(doc: dict) -> tuple[list[dict], list[dict]]:
    pod = doc["spec"]["template"]["spec"]
    return pod.get("volumes", []), [m for c in pod["containers"] for m in c.get("volumeMounts", [])]


def test_kustomize_object_storage_overlay_removes_the_shared_volume():
    docs = _overlay_manifests()
    by = {(d["kind"], d["metadata"]["name"]): d for d in docs}
    assert not [d for d in docs if d["kind"] == "PersistentVolumeClaim" and d["metadata"]["name"] == "cadforge-releases"]
    config = by[("ConfigMap", "cadforge-config")]["data"]
    secret = by[("Secret", "cadforge-secrets")]["stringData"]
    assert config["CADFORGE_STORAGE"].startswith("s3://") and config["AWS_ENDPOINT_URL"].startswith("http")
    assert config["AWS_REGION"] and secret["AWS_ACCESS_KEY_ID"] and secret["AWS_SECRET_ACCESS_KEY"]
    assert "CADFORGE_DATABASE_URL" in secret and config["CADFORGE_QUEUE"] == "cadforge"  # the base's, merged
    for name in CADFORGE_SERVICES:
        volumes, mounts = _pod_volumes(by[("Deployment", f"cadforge-{name}")])
        assert not any("persistentVolumeClaim" in v for v in volumes), name
        assert all(m["mountPath"] != STORAGE for m in mounts), name
        container = by[("Deployment", f"cadforge-{name}")]["spec"]["template"]["spec"]["containers"][0]
        assert {r[k]["name"] for r in container["envFrom"] for k in r} == {"cadforge-config", "cadforge-secrets"}
    volumes, mounts = _pod_volumes(by[("Deployment", "cadforge-worker")])
    assert volumes == [{"name": "work", "emptyDir": {"sizeLimit": "20Gi"}}]
    assert mounts == [{"name": "work", "mountPath": config["CADFORGE_WORK_DIR"]}]  # staging on the pod's own disk
    kubectl = shutil.which("kubectl")
    if kubectl is None:
        return  # the rendering above is the check; where kubectl is installed it must agree
    done = subprocess.run([kubectl, "kustomize", str(OVERLAY)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rendered = {(d["kind"], d["metadata"]["name"]): d for d in yaml.safe_load_all(done.stdout) if d}
    assert set(rendered) == set(by)
    for key, doc in by.items():
        if key[0] in ("Deployment", "StatefulSet", "Job"):
            assert _pod_volumes(rendered[key]) == _pod_volumes(doc), key
        elif key[0] in ("ConfigMap", "Secret"):
            field = "data" if key[0] == "ConfigMap" else "stringData"
            assert rendered[key][field] == doc[field], key
