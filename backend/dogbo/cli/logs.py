"""``dogbo study log-mapping`` and ``dogbo trial watch``: the robot's own logs, from the shell.

Registered on the ``study`` and ``trial`` commands of ``dogbo.cli.lab`` (same ``--url``/``--token``, same
``error: ...`` and exit 2 on a refusal).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dogbo.cli.lab import AsJson, Token, Url, _api, _fail, _print_json, study_app, trial_app

if TYPE_CHECKING:
    from dogbo.trials.log_formats.check import LogCheck
    from dogbo.trials.schemas import TrialOut


def _read(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        _fail(f"cannot read {what} {path}: {exc.strerror}")
        raise


@study_app.command("log-mapping")
def log_mapping(
    study_id: Annotated[int, typer.Argument(help="study id")],
    set_file: Annotated[Path | None, typer.Option("--set", help="save this mapping (a JSON file: GET's `mapping`)")
                        ] = None,
    default: Annotated[bool, typer.Option("--default", help="go back to the default mapping")] = False,
    sample: Annotated[Path | None, typer.Option(help="a log of the robot: with --set/--default it must read before "
                                                     "the mapping is saved; alone, report what the mapping finds")
                      ] = None,
    as_json: AsJson = False, url: Url = None, token: Token = None,
) -> None:
    """Show, check or set where each scored column is in the robot's bags and .mat files."""
    if set_file is not None and default:
        _fail("give --set FILE or --default, not both")
    mapping = None
    if set_file is not None:
        try:
            mapping = json.loads(_read(set_file, "the mapping"))
        except json.JSONDecodeError as exc:
            _fail(f"the mapping {set_file} is not JSON: {exc}")
    data = _read(sample, "the sample log") if sample is not None else None
    with _api(url, token) as api:
        if set_file is None and not default:
            if data is None:
                out = api.log_mapping(study_id)
                _print_json(out) if as_json else typer.echo(
                    ("default mapping" if out.default else "the study's mapping") + " (version "
                    f"{out.version}):\n" + json.dumps(out.mapping.model_dump(mode="json", exclude_none=True), indent=2))
                return
            report = api.check_log_mapping(study_id, data, sample_name=sample.name if sample else "sample")
            _print_json(report) if as_json else typer.echo(_describe_check(report))
            if not report.ok:
                raise typer.Exit(1)
            return
        version = api.study(study_id).version
        out = api.set_log_mapping(study_id, mapping, version, sample=data,
                                  sample_name=sample.name if sample else "sample")
    if as_json:
        _print_json(out)
        return
    typer.echo(f"study {study_id}: saved the {'default' if out.default else 'new'} log mapping (version {out.version})")
    if out.check is not None:
        typer.echo(_describe_check(out.check))


def _describe_check(report: LogCheck) -> str:
    lines = [f"format {report.format}: " + ("the scorer takes it" if report.ok else f"refused: {report.error}")]
    for f in report.found:
        lines.append(f"  found   {f.column:<14} {f.source} ({f.samples} samples, {f.min:.4g} to {f.max:.4g})")
    for m in report.missing:
        lines.append(f"  missing {m.column:<14} {m.problem}")
    if report.ok:
        lines.append(f"  {report.samples} samples, {report.seconds:.2f} s")
    return "\n".join(lines)


@trial_app.command("watch")
def watch(
    folder: Annotated[Path, typer.Argument(help="the folder the robot writes its logs to")],
    study: Annotated[int, typer.Option("--study", help="the study whose running trial gets the logs")],
    confirm: Annotated[bool, typer.Option(help="ask before each upload (no: the file is never offered again)")
                       ] = False,
    settle: Annotated[float, typer.Option(help="seconds a file must stay unchanged to count as closed")] = 2.0,
    poll: Annotated[float, typer.Option(help="seconds between looks at the server and the folder")] = 1.0,
    max_uploads: Annotated[int | None, typer.Option(help="stop after this many uploads (default: run until "
                                                         "Ctrl-C)")] = None,
    url: Url = None, token: Token = None,
) -> None:
    """Follow the study's running trial and upload the newest log that appears in FOLDER once it is closed;
    prints the trial it goes to and its score. Never the same file twice (their hashes are kept in FOLDER's
    .dogbo-watch.json), never a file that appeared while no trial ran; retries while the server is away."""
    if not folder.is_dir():
        _fail(f"{folder} is not a folder")

    def ask(trial: TrialOut, path: Path) -> bool:
        return typer.confirm(f"upload {path.name} to trial {trial.id} (#{trial.number} of study {study})?",
                             default=False)

    with _api(url, token) as api:
        try:
            api.watch_logs(study, folder, max_uploads=max_uploads, confirm=ask if confirm else None,
                           say=lambda line: typer.echo(line), poll=poll, settle=settle)
        except KeyboardInterrupt:
            typer.echo("stopped")
