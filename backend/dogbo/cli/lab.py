"""``dogbo study ...`` and ``dogbo trial ...``: the REST API for lab scripts, through ``dogbo.client``.

Every command reaches the server at ``--url`` (or ``DOGBO_URL``; default http://127.0.0.1:8000) with
``--token`` (or ``DOGBO_TOKEN``). A refusal prints the server's own message as ``error: ...`` and exits 2.
The commands that create things (``study create``, ``study propose``) print only the new ids on stdout and
their summary on stderr, so that a script can capture them: ``STUDY=$(dogbo study create spec.json)``.
``--json`` prints the server's records instead of the summaries.

Nothing here loads the optimizer (torch, BoTorch): these commands are what a robot-side script runs. The
client loads when a command runs, so that registering these commands costs the other ones nothing.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from pydantic import BaseModel

    from dogbo.client import DogboClient
    from dogbo.grids.schemas import GridOut
    from dogbo.studies.schemas import StudyOut
from dogbo.statuses import GridStatus, PreviewStatus
from dogbo.trials.phis import phis
from dogbo.trials.schemas import TrialOut

study_app = typer.Typer(help="Create, list, show, propose for and export studies (over the REST API).",
                        no_args_is_help=True)
trial_app = typer.Typer(help="Show, approve, start and score trials (over the REST API).", no_args_is_help=True)

Url = Annotated[str | None, typer.Option("--url", envvar="DOGBO_URL", show_default=False,
                                         help="the server (default http://127.0.0.1:8000)")]
Token = Annotated[str | None, typer.Option("--token", envvar="DOGBO_TOKEN", show_default=False,
                                           help="an API token ('dogbo token --role operator' prints one)")]
AsJson = Annotated[bool, typer.Option("--json", help="print the server's records as JSON")]
ExpectVersion = Annotated[int | None, typer.Option(
    "--expect-version", help="act only if the trial is still at this version (the one you saw; a stale one is "
                             "refused). Default: its current version")]


def _fail(message: str) -> None:
    typer.secho(f"error: {message}", fg=typer.colors.RED, err=True)
    raise typer.Exit(2)


def _note(message: str) -> None:
    typer.echo(message, err=True)


@contextmanager
def _api(url: str | None, token: str | None) -> Iterator[DogboClient]:
    """A client for the command, turning every refusal or unreachable server into ``error: ...``, exit 2."""
    import httpx

    from dogbo.client import DEFAULT_URL, ApiError, DogboClient

    url = url or DEFAULT_URL
    if not token:
        _fail("a token is required: --token or DOGBO_TOKEN (create one with 'dogbo token --role operator')")
    try:
        with DogboClient(url, token) as api:
            yield api
    except ApiError as exc:
        _fail(exc.message)
    except httpx.ConnectError as exc:
        _fail(f"cannot reach the server at {url} ({exc}): is 'dogbo serve' running there? Choose the server with "
              "--url or DOGBO_URL")
    except httpx.TimeoutException:
        _fail(f"the server at {url} did not answer in time")
    except (httpx.InvalidURL, httpx.UnsupportedProtocol) as exc:
        _fail(f"--url {url!r} is not a server address ({exc}); e.g. {DEFAULT_URL}")
    except httpx.HTTPError as exc:
        _fail(f"the exchange with the server at {url} failed: {exc!r}")
    except TimeoutError as exc:
        _fail(str(exc))


def _print_json(records: BaseModel | list[BaseModel] | dict) -> None:
    if isinstance(records, list):
        typer.echo(json.dumps([r.model_dump(mode="json") for r in records], indent=2))
    elif isinstance(records, dict):
        typer.echo(json.dumps(records, indent=2))
    else:
        typer.echo(records.model_dump_json(indent=2))


def _number(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _show(trial: TrialOut, as_json: bool) -> None:
    if as_json:
        _print_json(trial)
    else:
        typer.echo(describe_trial(trial))


def describe_trial(t: TrialOut) -> str:
    """One line a person reads: which trial, its state and what is known of its outcome."""
    status = (f"{t.status} (withdrawn by the server before approval: {t.reason})" if t.withdrawn and t.reason
              else f"{t.status} (withdrawn by the server before approval)" if t.withdrawn else t.status)
    parts = [f"trial {t.id} (#{t.number} of study {t.study_id}, {t.origin}): {status}, version {t.version}"]
    walk = t.proposal.get("walk") if t.proposal else None
    if walk:
        limit = walk.get("limit")
        parts.append(f"P(walk) {100 * walk['probability']:.0f}%"
                     + (f", OVER the study's fall risk (needs {100 * limit:.0f}%)" if walk.get("over_limit") else ""))
    phi = phis(t.proposal, t.preview, t.phi_hw, t.phi_hw_comparable)
    if phi["phi_sim"] is not None:
        parts.append(f"phi_sim {_number(phi['phi_sim'], 2)}")
    if t.preview_status == PreviewStatus.DONE and t.preview:
        walked = "walked" if t.preview.get("walked") else "fell"
        parts.append(f"preview {walked}, preview_phi {_number(phi['preview_phi'], 2)}")
    elif t.preview_status != PreviewStatus.DONE:
        parts.append(f"preview {t.preview_status}")
    if t.cost is not None:
        outcome = f"fell at {_number(t.x_fall, 2)} m" if t.fell else "walked"
        parts.append(f"robot {outcome}, cost {_number(t.cost)}, phi_hw {_number(phi['phi_hw'], 2)}, "
                     f"phi_hw_comparable {_number(phi['phi_hw_comparable'], 2)}")
    return "; ".join(parts)


def _read_spec(path: str) -> dict:
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text()
    except OSError as exc:
        _fail(f"cannot read the study spec {path}: {exc.strerror}")
        raise
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        _fail(f"the study spec {path} is not JSON: {exc}")
        raise
    if not isinstance(spec, dict):
        _fail(f"the study spec {path} must be a JSON object (name, space, grid, ...), got {type(spec).__name__}")
    return spec


def _wait_for_grid(api: DogboClient, grid_id: int) -> GridOut:
    from tqdm import tqdm

    grid = api.grid(grid_id)
    with tqdm(total=grid.size, desc=f"grid {grid_id}", unit="pt", file=sys.stderr) as bar:
        def progress(g: GridOut) -> None:
            bar.update(g.progress.points_done - bar.n)

        grid = api.wait_for_grid(grid_id, timeout=7 * 24 * 3600.0, on_progress=progress)
    if grid.status != GridStatus.COMPLETE:
        why = "; ".join(grid.failures) or "see GET /api/v1/grids/{grid_id}"
        _fail(f"grid {grid_id} is {grid.status}: {why}")
    return grid


@study_app.command("create")
def create(
    spec: Annotated[str, typer.Argument(help="the study as a JSON file (as POST /api/v1/studies takes), or - "
                                             "for stdin")],
    wait: Annotated[bool, typer.Option(help="wait for its grid to be built (a progress bar on stderr)")] = False,
    as_json: AsJson = False, url: Url = None, token: Token = None,
) -> None:
    """Create a study; prints its id (the summary goes to stderr)."""
    body = _read_spec(spec)
    with _api(url, token) as api:
        study = api.create_study(body)
        _note(f"created study {study.id} {study.name!r} ({study.space}, kernel {study.kernel}, grid {study.grid_id})")
        if wait and study.grid_id is not None:
            _wait_for_grid(api, study.grid_id)
            study = api.study(study.id)
    if as_json:
        _print_json(study)
    else:
        typer.echo(study.id)


@study_app.command("list")
def list_studies(as_json: AsJson = False, url: Url = None, token: Token = None) -> None:
    """Every study: id, status, space, kernel, trials by status, best cost, name."""
    with _api(url, token) as api:
        studies = api.studies()
    if as_json:
        _print_json(studies)
        return
    if not studies:
        typer.echo("no studies yet ('dogbo study create spec.json' makes one)")
        return
    typer.echo(f"{'id':>4}  {'status':<8} {'space':<10} {'kernel':<13} {'trials':<28} {'best cost':>9}  name")
    for s in studies:
        counts = ", ".join(f"{n} {status}" for status, n in sorted(s.trial_counts.items()) if n) or "none"
        typer.echo(f"{s.id:>4}  {s.status:<8} {s.space:<10} {s.kernel:<13} {counts:<28} "
                   f"{_number(s.best_cost):>9}  {s.name}")


def _risk(fall_risk: float) -> str:
    if fall_risk >= 1:
        return "no limit"
    return f"at most {100 * fall_risk:g}% (proposals at least {100 * (1 - fall_risk):g}% likely to walk)"


def _describe_study(s: StudyOut) -> list[str]:
    box = ", ".join(f"{n} [{lo:g}, {hi:g}]" for n, lo, hi in zip(s.parameter_names, s.safe_lower, s.safe_upper,
                                                                   strict=True))
    return [f"study {s.id} {s.name!r}: {s.status}, version {s.version}",
            f"  {s.space}, profile {s.profile}, {s.seconds:g} s a trial, cost {s.cost_kind}, kernel {s.kernel}, "
            f"grid {s.grid_id}, robot {s.robot.get('kind')}, budget {s.trial_budget}",
            f"  safe box: {box}",
            f"  fall risk a proposal may carry: {_risk(s.fall_risk)}",
            f"  best cost {_number(s.best_cost)}"]


@study_app.command("show")
def show(study_id: Annotated[int, typer.Argument(help="study id")], as_json: AsJson = False,
         url: Url = None, token: Token = None) -> None:
    """A study and its trials."""
    with _api(url, token) as api:
        study = api.study(study_id)
        trials = []
        while True:
            page = api.trials(study_id, limit=1000, offset=len(trials))
            trials.extend(page.items)
            if not page.items or len(trials) >= page.total:
                break
    if as_json:
        _print_json({"study": study.model_dump(mode="json"), "trials": [t.model_dump(mode="json") for t in trials]})
        return
    typer.echo("\n".join(_describe_study(study)))
    typer.echo(f"{len(trials)} trials" + (":" if trials else ""))
    for t in trials:
        params = ", ".join(f"{v:.4g}" for v in t.params)
        typer.echo(f"  {describe_trial(t)}\n      params [{params}]")


@study_app.command("fall-risk")
def fall_risk(
    study_id: Annotated[int, typer.Argument(help="study id")],
    risk: Annotated[float, typer.Argument(help="the predicted fall probability a proposal may carry, in (0, 1]: "
                                          "0.1 offers controllers at least 90% likely to walk; 1: no limit")],
    as_json: AsJson = False, url: Url = None, token: Token = None,
) -> None:
    """Set how much risk the study's next proposals may carry."""
    with _api(url, token) as api:
        study = api.study(study_id)
        study = api.set_fall_risk(study_id, risk, study.version)
    if as_json:
        _print_json(study)
    else:
        typer.echo(f"study {study.id}: fall risk a proposal may carry: {_risk(study.fall_risk)}")


@study_app.command("propose")
def propose(
    study_id: Annotated[int, typer.Argument(help="study id")],
    count: Annotated[int, typer.Option(help="proposals made together, each seeing the others")] = 1,
    wait: Annotated[bool, typer.Option(help="wait for their previews (the simulated runs)")] = False,
    as_json: AsJson = False, url: Url = None, token: Token = None,
) -> None:
    """Ask the optimizer for the next trial(s); prints their ids (summaries go to stderr)."""
    with _api(url, token) as api:
        trials = api.propose(study_id, count=count)
        if wait:
            trials = [api.wait_for_preview(t.id, timeout=3600.0) for t in trials]
    for t in trials:
        _note(describe_trial(t))
    if as_json:
        _print_json(trials)
    else:
        typer.echo("\n".join(str(t.id) for t in trials))


@study_app.command("export")
def export(
    study_id: Annotated[int, typer.Argument(help="study id")],
    format: Annotated[str, typer.Option("--format", help="csv (a column per parameter) or json (full records)")
                      ] = "csv",
    out: Annotated[Path | None, typer.Option(help="write it to this file (default: stdout)")] = None,
    url: Url = None, token: Token = None,
) -> None:
    """Every trial of the study, as the study page's export."""
    if format not in ("csv", "json"):
        _fail(f"--format must be csv or json, got {format!r}")
    with _api(url, token) as api:
        data = api.export(study_id, format)
    if out is None:
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
        return
    try:
        out.write_bytes(data)
    except OSError as exc:
        _fail(f"cannot write {out}: {exc.strerror}")
    _note(f"wrote {out} ({len(data)} bytes)")


@study_app.command("report")
def report(
    study_id: Annotated[int, typer.Argument(help="study id")],
    out: Annotated[Path | None, typer.Option(help="the file: .html, or .pdf (printed by a local Chromium); default "
                                                  "study_ID_NAME_report.html here")] = None,
    url: Url = None, token: Token = None,
) -> None:
    """The study summed up on one printable page, as the study page's Report shows it: settings, the best
    controller with its parameters and units, the cost history, the model's check, every trial."""
    if out is not None and out.suffix.lower() not in (".html", ".htm", ".pdf"):
        _fail(f"--out must end in .html or .pdf, got {out.name!r}")
    with _api(url, token) as api:
        page = api.report(study_id)
        name = api.study(study_id).name
    if out is None:
        from dogbo.studies.report import file_name_for

        out = Path(file_name_for(study_id, name))
    try:
        if out.suffix.lower() == ".pdf":
            from dogbo.printing import NoBrowserError, html_to_pdf

            try:
                html_to_pdf(page, out)
            except (NoBrowserError, RuntimeError, OSError) as exc:
                _fail(str(exc))
        else:
            out.write_text(page, encoding="utf-8")
    except OSError as exc:
        _fail(f"cannot write {out}: {exc.strerror}")
    _note(f"wrote {out} ({out.stat().st_size} bytes)")


@trial_app.command("show")
def show_trial(trial_id: Annotated[int, typer.Argument(help="trial id")], as_json: AsJson = False,
               url: Url = None, token: Token = None) -> None:
    """One trial: its state, preview and result."""
    with _api(url, token) as api:
        trial = api.trial(trial_id)
    _show(trial, as_json)


def _version(api: DogboClient, trial_id: int, expected: int | None) -> int:
    return expected if expected is not None else api.trial(trial_id).version


@trial_app.command("approve")
def approve(trial_id: Annotated[int, typer.Argument(help="trial id")], expect_version: ExpectVersion = None,
            as_json: AsJson = False, url: Url = None, token: Token = None) -> None:
    """Approve a proposed trial for the robot (an operator's token)."""
    with _api(url, token) as api:
        trial = api.approve(trial_id, _version(api, trial_id, expect_version))
    _show(trial, as_json)


@trial_app.command("start")
def start(trial_id: Annotated[int, typer.Argument(help="trial id")], expect_version: ExpectVersion = None,
          as_json: AsJson = False, url: Url = None, token: Token = None) -> None:
    """Claim an approved trial for the robot: it becomes running."""
    with _api(url, token) as api:
        trial = api.start(trial_id, _version(api, trial_id, expect_version))
    _show(trial, as_json)


def _speeds(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        _fail(f"--step-speeds must be comma-separated numbers (m/s, one per step), got {text!r}")
        raise


@trial_app.command("result")
def result(
    trial_id: Annotated[int, typer.Argument(help="trial id")],
    log: Annotated[Path | None, typer.Option(help="the robot's log: the CSV (t, com_x, com_z, pitch, foot_z_left, "
                                                  "foot_z_right[, contact_left, contact_right]), a ROS 2 bag "
                                                  "(.mcap, .db3) or a .mat file read through the study's log "
                                                  "mapping: the server scores it")] = None,
    replay: Annotated[Path | None, typer.Option(help="with --log: replay frames (JSON) for the 3-D view")] = None,
    fell: Annotated[bool | None, typer.Option("--fell/--walked", show_default=False, help=(
        "how the run ended; with --log it overrides the fall detection"))] = None,
    x_fall: Annotated[float | None, typer.Option(help="a fall: the distance walked before it, m")] = None,
    step_speeds: Annotated[str | None, typer.Option(help="a walk: the mean forward speed of each step, m/s, "
                                                         "comma-separated")] = None,
    notes: Annotated[str | None, typer.Option(help="notes kept with the result")] = None,
    expect_version: ExpectVersion = None, as_json: AsJson = False, url: Url = None, token: Token = None,
) -> None:
    """Score a running trial: its robot log (--log FILE), or a summary (--fell --x-fall M, or --walked
    --step-speeds v1,v2,...). The server computes the cost; scoring a completed trial again corrects it."""
    speeds = _speeds(step_speeds)
    if log is not None and (x_fall is not None or speeds is not None or notes is not None):
        _fail("give either --log FILE or a summary (--fell --x-fall M, or --walked --step-speeds ...), not both")
    if log is None and replay is not None:
        _fail("--replay goes with --log (the frames of the logged run)")
    if log is None and fell is None:
        _fail("say how the trial went: --log FILE, --fell --x-fall M, or --walked --step-speeds v1,v2,...")
    files: dict[str, bytes] = {}
    for name, path in (("log", log), ("replay", replay)):
        if path is not None:
            try:
                files[name] = path.read_bytes()
            except OSError as exc:
                _fail(f"cannot read --{name} {path}: {exc.strerror}")
    with _api(url, token) as api:
        version = _version(api, trial_id, expect_version)
        if log is not None:
            trial = api.post_log(trial_id, version, files["log"], fell=fell, filename=log.name,
                                 replay_json=files["replay"].decode(errors="replace") if "replay" in files else None)
        else:
            trial = api.post_result(trial_id, version, fell=bool(fell), x_fall=x_fall, step_speeds=speeds,
                                    notes=notes)
    _show(trial, as_json)
