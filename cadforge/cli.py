"""The ``cadforge`` command line."""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn, Optional

import typer

from cadforge.errors import CadforgeError, ReleaseError
from cadforge.fsio import fsync_path, write_text

if TYPE_CHECKING:
    from cadforge.cad.part import Part

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="cadforge: generate, convert and check code-native CAD datasets.")

USAGE_ERROR = 2


def fail(message: str, code: int = USAGE_ERROR) -> NoReturn:
    """Print an error to stderr and exit (2: bad input)."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        fail(f"{path}: no such file")
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        fail(f"{path}: cannot read ({exc})")


def _sandboxed_program_part(path: Path, text: str) -> Part:
    """A Part from the feature tree the program makes in the evaluation sandbox (exit 2 when it cannot run there)."""
    from cadforge.cad.feature_tree import tree_to_part
    from cadforge.evaluation.sandbox_os import SandboxUnavailable
    from cadforge.evaluation.untrusted_program import tree_of_untrusted_program

    try:
        tree = tree_of_untrusted_program(text)
    except SandboxUnavailable as exc:
        fail(f"{path} is a Python program, not trusted (no --trust), and the sandbox that would run it is "
             f"unavailable ({exc}); pass --trust if you wrote it or trust its author, or score untrusted programs "
             f"with `cadforge evaluate`")
    except CadforgeError as exc:
        fail(f"{path}: {exc} (run in the sandbox; pass --trust to run it on this machine)")
    try:
        return tree_to_part(tree)
    except CadforgeError as exc:
        fail(f"{path}: the tree the program made in the sandbox does not check: {exc}")


def load_part_file(path: Path, *, trust: bool = False) -> Part:
    """Load a feature tree (.json), training IR (.txt/.ir) or program (.py) into a Part.

    A program is code: without ``trust`` it runs in the evaluation sandbox, which answers only its
    feature tree (exit 2 when the sandbox is unavailable); with ``trust`` it runs here. Trees and IR
    are data and always load. Exits with code 2 and a message naming the line or field on bad input.
    """
    from cadforge.cad.feature_tree import loads_tree, tree_to_part
    from cadforge.cad.program import load_program
    from cadforge.cad.training_ir import ir_to_tree

    text = _read(path)
    if path.suffix == ".py" and not trust:
        return _sandboxed_program_part(path, text)
    try:
        if path.suffix == ".py":
            return load_program(text, filename=str(path))
        if path.suffix in (".txt", ".ir"):
            return tree_to_part(ir_to_tree(text))
        return tree_to_part(loads_tree(text))
    except CadforgeError as exc:
        fail(f"{path}: {exc}")
    except Exception as exc:  # a program that raises something of its own
        fail(f"{path}: {type(exc).__name__}: {exc}")


TreeArg = Annotated[Path, typer.Argument(help="feature tree JSON (also accepts an IR .txt, or a program .py with --trust)")]
TrustOpt = Annotated[bool, typer.Option("--trust", help="allow a .py input: it is executed on this machine, unsandboxed")]


@app.command("to-program")
def to_program(tree: TreeArg, trust: TrustOpt = False) -> None:
    """Print the canonical program of a feature tree."""
    sys.stdout.write(load_part_file(tree, trust=trust).to_program())


@app.command("ir")
def ir(tree: TreeArg, trust: TrustOpt = False) -> None:
    """Print the training IR of a feature tree."""
    sys.stdout.write(load_part_file(tree, trust=trust).to_ir())


@app.command("tree")
def tree_cmd(source: Annotated[Path, typer.Argument(help="a program .py (with --trust), an IR .txt or a tree .json")],
             trust: TrustOpt = False) -> None:
    """Print the feature tree (JSON) of a program, training IR or tree."""
    from cadforge.cad.feature_tree import dumps_tree

    sys.stdout.write(dumps_tree(load_part_file(source, trust=trust).to_tree()))


def _sample_replay_inputs(folder: Path) -> tuple[Path, str, int, int | None]:
    """A release sample folder's feature tree, STEP product name, seed and point count (None: not recorded)."""
    meta_path = folder / "metadata.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        product, seed = str(meta["template"]), int(meta["seed"])
    except FileNotFoundError:
        fail(f"{folder} is a folder but not a release sample (no metadata.json)")
    except (ValueError, KeyError, TypeError) as exc:
        fail(f"{meta_path}: no template and seed to replay ({type(exc).__name__}: {exc})")
    count = meta.get("point_count")
    for release in (folder.parent.parent, folder.parent):  # <release>/shard_NNNN/<sample>
        manifest = release / "dataset_manifest.json"
        if count is None and manifest.is_file():
            count = json.loads(manifest.read_text(encoding="utf-8")).get("spec", {}).get("point_count")
    return folder / "feature_tree.json", product, seed, None if count is None else int(count)


@app.command("replay")
def replay(tree: Annotated[Path, typer.Argument(help="a release sample folder, a feature tree JSON, an IR .txt, "
                                                "or a program .py with --trust")],
           out: Annotated[Path, typer.Option("--out", help="folder for model.step and point_cloud.npz")],
           points: Annotated[Optional[int], typer.Option(help="point count [default: the sample's, else 2048]",
                                                         min=1)] = None,
           seed: Annotated[Optional[int], typer.Option(help="point sampling seed [default: the sample's, else 0]")]
           = None,
           trust: TrustOpt = False) -> None:
    """Rebuild a feature tree with the kernel; write model.step and point_cloud.npz as the release pipeline does.

    The cloud is sampled on the solid read back from the written STEP file. Given a sample folder (or its
    tree with the sample's --seed and --points), point_cloud.npz is byte-identical to the release's, and a
    sample folder's model.step too (its product name is the sample's template).
    """
    from cadforge.geometry.step_cloud import CloudInputs, write_step_and_cloud

    product: str | None = None
    if tree.is_dir():
        tree, product, sample_seed, sample_points = _sample_replay_inputs(tree)
        seed = sample_seed if seed is None else seed
        points = sample_points if points is None else points
        if points is None:
            fail(f"{tree.parent}: no point count recorded (no point_count in metadata.json, no dataset_manifest.json "
                 f"two folders up); pass --points")
    part = load_part_file(tree, trust=trust)
    if out.exists() and not out.is_dir():
        fail(f"--out {out} exists and is not a folder")
    inputs = CloudInputs(product=product or part.name, point_count=2048 if points is None else points,
                         seed=0 if seed is None else seed)
    try:
        if not part.validate():
            fail(f"{tree}: the part does not build a valid solid: {part.last_validation.get('message')}")
        out.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".replay-", dir=out))
        try:
            write_step_and_cloud(part.build(), staging, inputs)  # each file fsynced by its writer
            for name in ("model.step", "point_cloud.npz"):
                os.replace(staging / name, out / name)
            fsync_path(out)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    except CadforgeError as exc:
        fail(f"{tree}: {exc}", code=1)
    report = part.last_validation
    typer.echo(json.dumps({"out": str(out), "volume": report["volume"], "area": report["area"],
                           "faces": len(part.build().Faces()), "signature": part.signature(),
                           "seed": inputs.seed, "points": inputs.point_count, "product": inputs.product}))


@app.command("ops")
def ops(as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False) -> None:
    """List the operation vocabulary with arguments and defaults."""
    from cadforge.cad.vocabulary import BY_METHOD

    specs = [spec.describe() for spec in BY_METHOD.values()]
    if as_json:
        typer.echo(json.dumps(specs, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{len(specs)} operations")
    for col in ("method", "token", "id base", "role", "arguments (default)"):
        table.add_column(col)
    for s in specs:
        args = ", ".join(["name"] + [a["name"] + ("" if a["required"] else f"={a['default']!r}") for a in s["args"]] + ["semantic_type"])
        role = s["role"] + (" (first solid rule)" if s["first_solid_rule"] else "")
        table.add_row(s["method"], " / ".join(s["tokens"]), s["id_base"], role, args)
    Console(width=200).print(table)


@app.command("templates")
def templates(as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False) -> None:
    """List the template families (name, level, category, operations used)."""
    from cadforge.templates import all_templates, template_operations

    rows: list[dict[str, Any]] = [{"name": t.name, "level": t.level, "category": t.category, "description": t.description,
             "operations": template_operations(t)} for t in all_templates()]
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{len(rows)} template families")
    for col in ("name", "level", "category", "operations"):
        table.add_column(col)
    for r in rows:
        table.add_row(r["name"], f"L{r['level']}", r["category"], " ".join(r["operations"]))
    Console(width=200).print(table)


@app.command("sample")
def sample(name: Annotated[str, typer.Argument(help="template family")],
           seed: Annotated[int, typer.Option(help="sample seed")] = 0,
           out: Annotated[Optional[Path], typer.Option("--out", help="write program.py, feature_tree.json, "
                                                       "training_ir.txt here (else print the program)")] = None) -> None:
    """Instantiate a template family for a seed."""
    from cadforge.cad.feature_tree import dumps_tree
    from cadforge.templates import get_template

    try:
        part = get_template(name).generate(seed)
    except CadforgeError as exc:
        fail(str(exc))
    if out is None:
        sys.stdout.write(part.to_program())
        return
    out.mkdir(parents=True, exist_ok=True)
    files = {"program.py": part.to_program(), "feature_tree.json": dumps_tree(part.to_tree()),
             "training_ir.txt": part.to_ir()}
    for fname, text in files.items():
        write_text(out / fname, text)
    typer.echo(json.dumps({"out": str(out), "files": sorted(files), "signature": part.signature()}))


def _parse_percentages(text: str, count: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        fail(f"{what} must be {count} comma-separated numbers, got {text!r}")
    if len(values) != count:
        fail(f"{what} must be {count} comma-separated numbers, got {len(values)}")
    return values


def _publication_date(work: Path) -> str | None:
    """A resumed release's stored date (None if its spec has none: it keeps its identity), else the date of
    ``SOURCE_DATE_EPOCH`` (the reproducible-builds convention: two runs on different days then package
    identical files), else today's UTC date (recorded in the spec, so the release keeps it)."""
    import datetime
    import os

    from cadforge.release.layout import STATE_FILE
    from cadforge.release.sqlite_store import SqliteReleaseStore

    if (work / STATE_FILE).is_file():
        store = SqliteReleaseStore(work / STATE_FILE)
        try:
            stored = store.stored_spec()
        finally:
            store.close()
        if stored:
            try:
                found = json.loads(stored).get("date_published")
            except ValueError:
                found = None
            return found if isinstance(found, str) else None
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if epoch:
        try:
            moment = datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc)
        except (ValueError, OverflowError, OSError):
            fail(f"SOURCE_DATE_EPOCH={epoch!r} is not a Unix time in seconds")
        return moment.date().isoformat()
    return datetime.datetime.now(datetime.timezone.utc).date().isoformat()


@app.command("generate")
def generate(out: Annotated[str, typer.Option("--out", help="release folder, or an fsspec URL such as s3://bucket/prefix "
                                               "(created; resumed if it holds this release)")],
             samples: Annotated[int, typer.Option("--samples", help="number of accepted samples")],
             seed: Annotated[int, typer.Option(help="release seed")] = 0,
             workers: Annotated[int, typer.Option(help="worker processes")] = max(1, (os.cpu_count() or 1)),
             quotas: Annotated[str, typer.Option(help="L1,L2,L3,L4 percentages (sum 100)")] = "3,17,55,25",
             splits: Annotated[str, typer.Option(help="train,validation,test percentages (sum 100)")] = "80,10,10",
             template: Annotated[Optional[list[str]], typer.Option("--template", help="only these families (repeat)")] = None,
             template_disjoint: Annotated[bool, typer.Option(help="keep each family in one split")] = False,
             name: Annotated[str, typer.Option(help="release name")] = "cadforge-release",
             point_count: Annotated[int, typer.Option("--points", help="points per sample's cloud")] = 2048,
             image_size: Annotated[int, typer.Option("--image-size", help="pixels per side of each view")] = 512,
             url: Annotated[Optional[str], typer.Option(help="the dataset's landing page (Croissant url)")] = None,
             date: Annotated[Optional[str], typer.Option(help="publication date YYYY-MM-DD (Croissant datePublished) "
                                                         "[default: a resumed release's, else today (UTC)]")] = None,
             release_version: Annotated[Optional[str], typer.Option("--release-version",
                                                                    help="MAJOR.MINOR.PATCH [default: 1.0.0]")] = None,
             progress: Annotated[bool, typer.Option(help="show a live progress bar")] = True,
             state: Annotated[Optional[Path], typer.Option(
                 "--state", help="local folder of the SQLite state and staging of a release on a URL "
                                 "[default: ~/.cache/cadforge/<sha256 of the URL>]")] = None) -> None:
    """Generate a complete, verified release on this machine (resumable: re-run the same command)."""
    from pydantic import ValidationError

    from cadforge.release.embedded import generate_release, work_folder
    from cadforge.release.spec import ReleaseSpec
    from cadforge.release.splits import EmptySplitError, check_split_sizes

    if samples < 1:
        fail(f"--samples must be at least 1, got {samples}")
    if workers < 1:
        fail(f"--workers must be at least 1, got {workers}")
    try:
        spec = ReleaseSpec.model_validate({
            "name": name, "samples": samples, "seed": seed, "quotas": _parse_percentages(quotas, 4, "--quotas"),
            "splits": _parse_percentages(splits, 3, "--splits"), "templates": template or None,
            "template_disjoint_splits": template_disjoint, "point_count": point_count, "image_size": image_size,
            "url": url, "date_published": date or _publication_date(work_folder(out, state)), "version": release_version})
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(p) for p in first["loc"]) or "spec"
        fail(f"invalid release spec: {field}: {first['msg']}")
    try:
        check_split_sizes(spec)
    except EmptySplitError as exc:
        fail(f"invalid release spec: {exc}")
    try:
        summary = generate_release(out, spec, workers=workers, progress=progress, state=state)
    except ReleaseError as exc:  # the folder or its state holds another release
        fail(str(exc))
    from dataclasses import asdict

    typer.echo(json.dumps(asdict(summary), indent=2))
    if not summary.complete:
        typer.echo(f"error: release incomplete: {len(summary.exhausted)} slot(s) exhausted their attempts", err=True)
        raise typer.Exit(1)


@app.command("verify")
def verify(release: Annotated[str, typer.Argument(help="release folder or URL (s3://bucket/prefix)")]) -> None:
    """Re-read a release and check hashes, completeness, schemas, splits and duplicates (exit 0 if clean)."""
    from cadforge.release.storage import release_path
    from cadforge.release.verify import verify_release

    root = release_path(release)
    if not (root / "dataset_manifest.json").is_file():
        fail(f"{release}: no dataset_manifest.json (not a packaged release)")
    report = verify_release(root)
    typer.echo(json.dumps(report, indent=2))
    if not report["ok"]:
        raise typer.Exit(1)


@app.command("export")
def export_cmd(release: Annotated[str, typer.Argument(help="packaged release folder or URL (s3://bucket/prefix)")],
               out: Annotated[Path, typer.Argument(help="new output folder (refused if it exists and is not empty)")],
               to: Annotated[str, typer.Option("--to", help="hf (Hub-ready Parquet shards) or webdataset (tar shards)")],
               max_shard_size: Annotated[str, typer.Option("--max-shard-size",
                                                           help="shard bound: 500MB, 64MiB or bytes")] = "500MB",
               workers: Annotated[int, typer.Option(help="threads reading sample folders")] = 2) -> None:
    """Export a release for ML use: typed Parquet shards with a card for the Hub, or WebDataset tars."""
    from cadforge.release.export import export_release, parse_size

    try:
        result = export_release(release, to, out, parse_size(max_shard_size), workers=max(1, workers))
    except (CadforgeError, ValueError, FileNotFoundError) as exc:
        fail(str(exc))
    typer.echo(json.dumps({"to": result.to, "out": str(result.out), "rows": result.rows, "shards": len(result.shards),
                           "files": result.files, "bytes": result.total_bytes, "seconds": result.seconds}, indent=2))


@app.command("stats")
def stats(release: Annotated[str, typer.Argument(help="release folder or URL (s3://bucket/prefix)")],
          plot: Annotated[Optional[Path], typer.Option("--plot", help="write the four distribution figures here")] = None,
          as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False) -> None:
    """Print the release's statistic tables beside the real dataset's; store them in quality_report.json."""
    from cadforge.release.stats import stats_command

    raise typer.Exit(stats_command(release, plot, as_json))


@app.command("enrich")
def enrich(release: Annotated[Path, typer.Argument(help="packaged release folder (enriched in place)")],
           llm_url: Annotated[Optional[str], typer.Option("--llm-url",
                                                          help="OpenAI-compatible server base URL (env CADFORGE_LLM_URL)")] = None,
           model: Annotated[Optional[str], typer.Option("--model", help="model name (env CADFORGE_LLM_MODEL)")] = None,
           concurrency: Annotated[Optional[int], typer.Option(help="requests in flight (default 4)", min=1)] = None,
           timeout: Annotated[Optional[float], typer.Option(help="seconds per request (default 120)")] = None,
           max_retries: Annotated[Optional[int], typer.Option(help="transport retries per request (default 4)", min=0)] = None,
           max_attempts: Annotated[Optional[int], typer.Option(
               help="answers per sample before the template fallback (default 3)", min=1)] = None,
           force: Annotated[bool, typer.Option(help="redo samples already enriched by this model")] = False,
           limit: Annotated[Optional[int], typer.Option(help="only the first N samples", min=0)] = None,
           progress: Annotated[bool, typer.Option(help="print progress to stderr")] = True) -> None:
    """Enrich a release's text with a local LLM, checking every answer against the record (resumable)."""
    from cadforge.release.enrichment import enrich_command

    code = enrich_command(release, llm_url, model, concurrency, timeout=timeout, max_retries=max_retries,
                          max_attempts=max_attempts, force=force, limit=limit, progress=progress)
    if code:
        raise typer.Exit(code)


@app.command("evaluate")
def evaluate_cmd(release: Annotated[Path, typer.Option("--release", help="reference release folder")],
                 predictions: Annotated[Path, typer.Option("--predictions", help="JSONL rows {sample_id, prediction}")],
                 out: Annotated[Path, typer.Option("--out", help="report JSON (rows are appended beside it)")],
                 split: Annotated[str, typer.Option(help="train, val, test or all")] = "test",
                 workers: Annotated[int, typer.Option(min=1, help="sandboxed evaluator processes")] = 1,
                 fmt: Annotated[str, typer.Option("--format", help="program, tree or ir")] = "program",
                 unsafe_no_sandbox: Annotated[bool, typer.Option("--unsafe-no-sandbox", help="run without bubblewrap")] = False,
                 timeout: Annotated[float, typer.Option("--timeout", help="seconds per prediction")] = 60.0,
                 memory_mb: Annotated[int, typer.Option("--memory-mb", help="memory per prediction")] = 4096,
                 progress: Annotated[bool, typer.Option(help="show progress")] = True) -> None:
    """Score predictions (untrusted model output) against a release, inside the OS sandbox."""
    from cadforge.evaluation import evaluate_command

    raise typer.Exit(evaluate_command(release, predictions, split, out, workers, fmt, unsafe_no_sandbox,
                                      timeout_s=timeout, memory_mb=memory_mb, progress=progress, echo=typer.echo))


@app.command("evaluate-edits")
def evaluate_edits_cmd(release: Annotated[Path, typer.Option("--release", help="reference release folder")],
                       out: Annotated[Path, typer.Option("--out", help="report JSON")],
                       split: Annotated[str, typer.Option(help="train, val, test or all")] = "test",
                       workers: Annotated[int, typer.Option(min=1)] = 1,
                       predictions: Annotated[Optional[Path], typer.Option(
                           "--predictions", help="probe these programs instead of the references")] = None,
                       fmt: Annotated[str, typer.Option("--format", help="program, tree or ir")] = "program",
                       unsafe_no_sandbox: Annotated[bool, typer.Option("--unsafe-no-sandbox")] = False,
                       timeout: Annotated[float, typer.Option("--timeout")] = 600.0,
                       limit: Annotated[Optional[int], typer.Option(help="only the first N samples")] = None,
                       progress: Annotated[bool, typer.Option(help="show progress")] = True) -> None:
    """Move each declared parameter -25/-10/+10/+25% and classify the rebuilds."""
    from cadforge.evaluation import evaluate_edits_command

    raise typer.Exit(evaluate_edits_command(release, split, out, workers, unsafe_no_sandbox, predictions, fmt,
                                            timeout_s=timeout, limit=limit, progress=progress, echo=typer.echo))


COMMANDS_GROUP = "cadforge.commands"


def register_plugin_commands(target: typer.Typer) -> None:
    """Add the commands of installed packages (the ``cadforge.commands`` entry points, e.g. the services').

    Each entry point names a ``register(app)`` function; the library itself imports none of them by name.
    """
    from importlib.metadata import entry_points

    for point in sorted(entry_points(group=COMMANDS_GROUP), key=lambda p: p.name):
        point.load()(target)


register_plugin_commands(app)


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
