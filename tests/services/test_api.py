"""The REST API against the real PostgreSQL: spec validation (422 naming the field), API keys
(401), no path traversal (404), health and metrics, and schemathesis over the OpenAPI spec."""

from __future__ import annotations

import os

import pytest
from sqlalchemy import text

from .conftest import API_KEY

schemathesis = pytest.importorskip("schemathesis")
from fastapi.testclient import TestClient  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

CAP = 5000
KEY = {"X-API-Key": API_KEY}


@pytest.fixture(scope="module")
def storage(tmp_path_factory):
    return tmp_path_factory.mktemp("storage")


@pytest.fixture(scope="module")
def app(database, redis_url, storage):
    from services.api.app import create_app
    from services.common.settings import ApiSettings

    return create_app(ApiSettings(database_url=database, broker_url=redis_url, storage=storage,
                                  api_keys=f"other-key, {API_KEY}", max_samples=CAP, queue="cadforge-api-test",
                                  api_rate_per_s=1000, api_rate_burst=10_000))  # limited, never reached here


@pytest.fixture(scope="module")
def client(app):
    with TestClient(app) as c:
        yield c


def _message(response) -> str:
    body = response.json()
    return body["message"] + " " + " ".join(".".join(map(str, e["loc"])) for e in body["detail"])


@pytest.mark.parametrize("body, field", [
    ({"samples": 0}, "samples"),
    ({"samples": -1}, "samples"),
    ({"samples": CAP + 1}, "samples"),
    ({"samples": 10, "quotas": [10, 20, 30, 30]}, "quotas"),
    ({"samples": 10, "quotas": [10, 20, 30]}, "quotas"),
    ({"samples": 10, "splits": [50, 10, 10]}, "splits"),
    ({"samples": 5}, "test split"),  # 10% of 5 samples rounds to none
    ({"samples": 10, "colour": "red"}, "colour"),
    ({"samples": 10, "templates": ["no_such_family"]}, "templates"),
    ({"samples": 10, "name": "../etc"}, "name"),
    ({"samples": "many"}, "samples"),
    ({}, "samples"),
    ({"samples": 10, "memory_mb": 65536}, "memory_mb"),  # the per-candidate bounds (issue 11)
    ({"samples": 10, "memory_mb": 100}, "memory_mb"),
    ({"samples": 10, "point_count": 1_000_000}, "point_count"),
    ({"samples": 10, "point_count": 8}, "point_count"),
    ({"samples": 10, "image_size": 4096}, "image_size"),
    ({"samples": 10, "timeout_s": 3600}, "timeout_s"),
    ({"samples": 10, "timeout_s": 0}, "timeout_s"),
    ({"samples": 10, "max_attempts": 101}, "max_attempts"),
    ({"samples": 10, "templates": ["drilled_plate"] * 1001}, "templates"),
    ({"samples": 10, "templates": ["x" * 65]}, "templates"),
])
def test_bad_specs_get_422_naming_the_field(client, body, field):
    response = client.post("/releases", json=body, headers=KEY)
    assert response.status_code == 422, response.text
    assert field in _message(response), response.text


def test_spec_bounds_are_in_the_openapi_schema(client):
    """Every per-candidate resource field has both bounds in the published schema, at what a worker can honour."""
    from cadforge.release import spec

    schema = client.get("/openapi.json").json()["components"]["schemas"]["ReleaseRequest"]["properties"]
    expected = {"point_count": (spec.MIN_POINTS, spec.MAX_POINTS), "image_size": (spec.MIN_IMAGE, spec.MAX_IMAGE),
                "timeout_s": (spec.MIN_TIMEOUT_S, spec.MAX_TIMEOUT_S),
                "memory_mb": (spec.MIN_MEMORY_MB, spec.MAX_MEMORY_MB), "max_attempts": (1, spec.MAX_ATTEMPTS),
                "samples": (1, spec.MAX_SAMPLES), "seed": (0, 2**31 - 1)}
    for field, (low, high) in expected.items():
        assert (schema[field]["minimum"], schema[field]["maximum"]) == (low, high), field
    assert spec.MAX_MEMORY_MB <= 8192 and spec.MAX_POINTS <= 65_536 and spec.MAX_TIMEOUT_S < 600
    array = next(s for s in schema["templates"]["anyOf"] if s.get("type") == "array")
    assert array["maxItems"] == spec.MAX_TEMPLATES and array["items"]["maxLength"] == 64
    at_bounds = {"samples": 1, "splits": [100, 0, 0], "point_count": spec.MAX_POINTS, "image_size": spec.MAX_IMAGE,
                 "timeout_s": spec.MAX_TIMEOUT_S, "memory_mb": spec.MAX_MEMORY_MB}
    assert client.post("/releases", json=at_bounds, headers=KEY).status_code == 201


def test_non_finite_quotas_are_refused(client):
    response = client.post("/releases", content=b'{"samples": 10, "quotas": [NaN, 0, 0, 100]}',
                           headers={**KEY, "content-type": "application/json"})
    assert response.status_code == 422 and "quotas" in _message(response)


def test_keys_required_on_mutating_routes(client):
    spec = {"samples": 5, "splits": [80, 20, 0]}
    assert client.post("/releases", json=spec).status_code == 401
    assert client.post("/releases", json=spec, headers={"X-API-Key": "wrong"}).status_code == 401
    assert client.post("/releases", json=spec, headers={"X-API-Key": API_KEY[:-1]}).status_code == 401
    assert client.post("/releases", json=spec, headers={"Authorization": "Bearer nope"}).status_code == 401
    created = client.post("/releases", json=spec, headers={"Authorization": f"Bearer {API_KEY}"})
    assert created.status_code == 201
    rid = created.json()["id"]
    assert client.post(f"/releases/{rid}/cancel").status_code == 401
    assert client.post(f"/releases/{rid}/cancel", headers={"X-API-Key": "other"}).status_code == 401
    assert client.post(f"/releases/{rid}/cancel", headers={"X-API-Key": "other-key"}).json()["status"] == "cancelled"
    assert client.post(f"/releases/{rid}/cancel", headers=KEY).status_code == 409
    assert client.post("/releases/999999999/cancel", headers=KEY).status_code == 404


def test_create_list_and_detail(client, engine):
    spec = {"name": "api-demo", "samples": 40, "seed": 3, "quotas": [0, 50, 50, 0], "splits": [70, 20, 10],
            "templates": ["drilled_plate", "spacer_bushing", "l_bracket", "circular_flange"]}
    response = client.post("/releases", json=spec, headers=KEY)
    assert response.status_code == 201, response.text
    rid = response.json()["id"]
    detail = client.get(f"/releases/{rid}").json()
    assert detail["status"] == "pending" and detail["samples"] == 40 and detail["accepted"] == 0
    assert [(lvl["level"], lvl["target"]) for lvl in detail["levels"]] == [(1, 0), (2, 20), (3, 20), (4, 0)]
    assert detail["spec"]["templates"] == spec["templates"] and detail["eta_s"] is None
    assert any(r["id"] == rid for r in client.get("/releases").json()["releases"])
    with engine.connect() as conn:
        stored = conn.execute(text("SELECT spec_json FROM releases WHERE id = :r"), {"r": rid}).scalar_one()
    from cadforge.release.spec import ReleaseSpec

    assert ReleaseSpec.model_validate_json(stored) == ReleaseSpec(**spec)
    assert client.get("/releases/987654321").status_code == 404
    assert client.get("/releases/0").status_code == 422


def test_files_only_inside_the_release(client, storage):
    rid = client.post("/releases", json={"samples": 3, "splits": [100, 0, 0]}, headers=KEY).json()["id"]
    root = storage / f"release-{rid:06d}"
    (root / "shard_0000" / "cf_0000001").mkdir(parents=True)
    (root / "shard_0000" / "cf_0000001" / "program.py").write_text("print('ok')\n")
    (root / "dataset_manifest.json").write_text("{}\n")
    (root / ".staging" / "cf_0000002.a0").mkdir(parents=True)
    (root / ".staging" / "cf_0000002.a0" / "program.py").write_text("partial\n")
    (storage / "secret.txt").write_text("secret\n")
    os.symlink(storage / "secret.txt", root / "link.txt")
    os.symlink("/etc", root / "etc")
    assert client.get(f"/releases/{rid}/files/dataset_manifest.json").text == "{}\n"
    assert client.get(f"/releases/{rid}/files/shard_0000/cf_0000001/program.py").text == "print('ok')\n"
    for path in ("../secret.txt", "..%2Fsecret.txt", "%2e%2e/secret.txt", "%2e%2e%2fsecret.txt",
                 "shard_0000/../../secret.txt", "shard_0000/..%2F..%2Fsecret.txt", "%2Fetc%2Fpasswd", "/etc/passwd",
                 "link.txt", "etc/passwd", ".staging/cf_0000002.a0/program.py", "shard_0000", "", "nope.json",
                 "..", "...", "shard_0000/cf_0000001/program.py%00.png", "..%5Csecret.txt",
                 f"../release-{rid:06d}/dataset_manifest.json"):
        response = client.get(f"/releases/{rid}/files/{path}", follow_redirects=False)
        if not response.request.url.path.startswith(f"/releases/{rid}/files/"):
            assert response.status_code != 200 or "secret" not in response.text  # the client removed the dot segment
            continue
        assert response.status_code == 404, (path, response.status_code)
        assert "secret" not in response.text
    from services.api.routes.files import safe_release_path

    for raw in ("..", "../secret.txt", "shard_0000/../../secret.txt", "/etc/passwd", "link.txt", "etc/passwd",
                ".staging/cf_0000002.a0/program.py", "a\x00b", "shard_0000/./cf_0000001/program.py",
                "shard_0000//cf_0000001/program.py", "..\\secret.txt"):
        assert safe_release_path(root, raw) is None, raw
    assert safe_release_path(root, "shard_0000/cf_0000001/program.py") is not None
    assert client.get(f"/releases/{rid + 1000}/files/dataset_manifest.json").status_code == 404


def test_health_and_metrics(client):
    health = client.get("/healthz")
    assert health.status_code == 200 and health.json() == {"status": "ok", "database": True, "broker": True}
    metrics = client.get("/metrics")
    assert metrics.status_code == 200
    for name in ("cadforge_releases{", "cadforge_queue_depth", "cadforge_broker_queue_length",
                 "cadforge_http_requests_total{"):
        assert name in metrics.text, name
    page = client.get("/")
    assert page.status_code == 200 and "dashboard.js" in page.text
    assert client.get("/static/dashboard.js").status_code == 200


@pytest.mark.parametrize("mode", ["positive", "negative"])
def test_schemathesis_finds_no_server_error(app, mode):
    """Every operation of the OpenAPI spec, with generated valid (positive) and invalid (negative)
    input, with the API key: no response is a 5xx."""
    from hypothesis import given
    from hypothesis.errors import Unsatisfiable
    from schemathesis import GenerationMode
    from schemathesis.checks import not_a_server_error

    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    operations = [result.ok() for result in schema.get_all_operations()]
    assert {f"{op.method.upper()} {op.path}" for op in operations} >= {
        "POST /releases", "GET /releases", "GET /releases/{release_id}", "POST /releases/{release_id}/cancel",
        "GET /releases/{release_id}/files/{path}", "GET /healthz", "GET /metrics"}
    generation = GenerationMode.POSITIVE if mode == "positive" else GenerationMode.NEGATIVE
    exercised = []
    for operation in operations:
        @given(case=operation.as_strategy(generation_mode=generation))
        @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
                  database=None)
        def run(case):
            case.call_and_validate(headers=KEY, checks=[not_a_server_error])

        try:
            run()
        except Unsatisfiable:  # negative mode: an operation without inputs has nothing to break
            assert mode == "negative", operation.path
            continue
        exercised.append(operation.path)
    assert len(exercised) >= 4, exercised
