"""docker-compose.yml, the Dockerfile and the Kubernetes manifests of deploy/ cannot run here (no
Docker engine, no cluster): they parse, and every service, port, environment variable, command and
module they name exists in the code."""

from __future__ import annotations

import importlib
import re
import shlex

import yaml

from .conftest import ROOT

CADFORGE_SERVICES = ("api", "scheduler", "worker", "packager")
SERVICE_NAMES = {"postgres", "redis", "migrations", *CADFORGE_SERVICES}
STORAGE = "/data/releases"


def _compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def _manifests() -> list[dict]:
    kustomization = yaml.safe_load((ROOT / "deploy" / "kustomization.yaml").read_text())
    docs = []
    for name in kustomization["resources"]:
        docs += [d for d in yaml.safe_load_all((ROOT / "deploy" / name).read_text()) if d]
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
    for path in [ROOT / "docker-compose.yml", ROOT / "Dockerfile", *sorted((ROOT / "deploy").glob("*.yaml"))]:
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
    listed = set(yaml.safe_load((ROOT / "deploy" / "kustomization.yaml").read_text())["resources"])
    assert listed == {p.name for p in (ROOT / "deploy").glob("*.yaml")} - {"kustomization.yaml"}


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
