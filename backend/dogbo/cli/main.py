"""The ``dogbo`` command line."""

from __future__ import annotations

import errno
import json
import os
import socket
from typing import Annotated

import numpy as np
import typer
from pydantic import ValidationError
from tqdm import tqdm

from dogbo.cli import logs  # noqa: F401 - registers `study log-mapping` and `trial watch`
from dogbo.cli.lab import study_app, trial_app
from dogbo.core.config import Settings

app = typer.Typer(help="DoG-BO: tune walking controllers with the Determinants-of-Gait kernel.", no_args_is_help=True)
app.add_typer(study_app, name="study")
app.add_typer(trial_app, name="trial")


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"dogbo {version('dogbo')}")
        raise typer.Exit()


@app.callback()
def _main(version: Annotated[bool, typer.Option("--version", callback=_print_version, is_eager=True,
                                                help="print the version and exit")] = False) -> None:
    pass


def _fail(message: str) -> None:
    typer.secho(f"error: {message}", fg=typer.colors.RED, err=True)
    raise typer.Exit(2)


def _describe(exc: Exception) -> str:
    """One line per problem, without pydantic's internals."""
    if isinstance(exc, ValidationError):
        lines = []
        for err in exc.errors():
            where = ".".join(str(p) for p in err["loc"])
            msg = err["msg"].removeprefix("Value error, ")
            lines.append(f"{where}: {msg}" if where else msg)
        return "; ".join(lines)
    return str(exc)


def _parse_params(text: str) -> list[float] | str:
    if text.strip() == "default":
        return "default"
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        _fail(f"--params must be 'default' or comma-separated numbers, got {text!r}")
        raise


def _variant_json(text: str | None) -> dict:
    if not text:
        return {}
    source = text
    if os.path.isfile(text):
        with open(text) as fh:
            source = fh.read()
    try:
        return json.loads(source)
    except json.JSONDecodeError as exc:
        _fail(f"--variant is neither a JSON object nor a JSON file: {exc}")
        raise


# `--format` of `dogbo sim --log` (mat: v5), and the format a suffix implies.
_LOG_FORMATS = {"csv": "csv", "mcap": "mcap", "sqlite3": "sqlite3", "mat": "mat5", "mat5": "mat5", "mat73": "mat73"}
_LOG_SUFFIXES = {".csv": "csv", ".mcap": "mcap", ".db3": "sqlite3", ".mat": "mat5"}


def _log_format(path: str, given: str | None) -> str:
    if given is not None:
        if given not in _LOG_FORMATS:
            _fail(f"--format must be csv, mcap, sqlite3, mat or mat73, got {given!r}")
        return _LOG_FORMATS[given]
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in _LOG_SUFFIXES:
        _fail(f"cannot tell the log format from {path!r}: name it .csv, .mcap, .db3 or .mat, or give --format")
    return _LOG_SUFFIXES[suffix]


@app.command()
def sim(
    space: Annotated[str, typer.Option(help="controller space: raibert5d, raibert9d or vnmc50")] = "raibert5d",
    params: Annotated[str, typer.Option(help="'default' or comma-separated values in the space's order")] = "default",
    profile: Annotated[str, typer.Option(help="speed profile, e.g. paper5d, speed-up-down, 0.4x30 or 0.5")] = "paper5d",
    seconds: Annotated[float, typer.Option(help="time limit of the run (vnmc50: after its start-up's switch)")] = 30.0,
    variant: Annotated[str | None, typer.Option(help="model variant as JSON text or a JSON file")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the full result as JSON")] = False,
    log: Annotated[str | None, typer.Option(help="also write the run as a robot log to this file (a sample log "
                                                 "to upload; the default log mapping)")] = None,
    log_format: Annotated[str | None, typer.Option("--format", help="the log's format: csv, mcap, sqlite3, mat "
                                                   "(v5) or mat73 (HDF5); default: from the file's suffix")] = None,
) -> None:
    """Simulate one controller and print its gait summary."""
    from dogbo_sim.contract import JobSpec, evaluate
    from dogbo_sim.spaces import ParameterError

    fmt = _log_format(log, log_format) if log is not None else None
    try:
        spec = JobSpec(space=space, params=_parse_params(params), profile=profile, seconds=seconds,
                       variant=_variant_json(variant), keep_log=log is not None)
    except (ValidationError, ParameterError, ValueError) as exc:
        _fail(_describe(exc))
        return
    result = evaluate(spec)
    if log is not None and fmt is not None and result.log is not None:
        from dogbo.trials.log_formats import write_log

        try:
            with open(log, "wb") as out:
                out.write(write_log(result.log, fmt))
        except OSError as exc:
            _fail(f"cannot write --log {log}: {exc.strerror}")
        typer.echo(f"wrote {log} ({fmt}, {len(result.log.t)} samples)", err=True)
    if as_json:
        typer.echo(result.model_dump_json(indent=2))
        return
    rec = result.record
    outcome = f"FELL at {rec.fall_time:.2f} s after {rec.x_fall:.2f} m ({rec.end_reason})" if rec.fell else (
        f"walked ({rec.end_reason})")
    typer.echo(f"{space} {profile} {seconds:g}s: {outcome}")
    if spec.vnmc_gains() is not None:
        typer.echo("  (scored after the start-up's ten reactive steps, from the switch to the VNMC on)")
    typer.echo(f"  steps {len(rec.steps)}, distance {rec.distance:.2f} m, duration {rec.duration:.2f} s")
    d = result.dog
    typer.echo(f"  phi {d.phi:.2f}  (M1 {d.m1:g}, M2 {d.m2:g}, M3 {d.m3:g}, M4 {d.m4:.2f}; "
               f"time fraction {d.time_fraction:.2f})")
    c = result.costs
    typer.echo(f"  cost: hardware {c.hardware:.3f}, simulation {c.simulation:.3f} (speed error {c.speed_error:.3f}, "
               f"transport {c.transport:.3f})")


@app.command()
def landscape(
    space: Annotated[str, typer.Option(help="controller space")] = "raibert5d",
    n: Annotated[int, typer.Option(help="number of Sobol points", min=1)] = 1000,
    profile: Annotated[str, typer.Option(help="speed profile")] = "0.5",
    seconds: Annotated[float, typer.Option(help="simulated seconds per point")] = 5.0,
    seed: Annotated[int, typer.Option(help="Sobol scrambling seed")] = 0,
    workers: Annotated[int, typer.Option(help="worker processes")] = os.cpu_count() or 1,
    out: Annotated[str | None, typer.Option(help="write points, phi and costs to this .npz")] = None,
) -> None:
    """Sample N Sobol points of a space: the fraction that walks and the phi histogram."""
    from dogbo_sim.landscape import evaluate_parallel, sobol_points, specs_for, summarize
    from dogbo_sim.profiles import ProfileError, SpeedProfile
    from dogbo_sim.spaces import ParameterError, get_space

    try:
        get_space(space)
        SpeedProfile.parse(profile)
    except (ParameterError, ProfileError) as exc:
        _fail(str(exc))
    points = sobol_points(space, n, seed)
    specs = specs_for(points, space, profile, seconds)
    with tqdm(total=n, desc=f"{space} landscape", unit="pt") as bar:
        results = evaluate_parallel(specs, workers, chunk=max(1, min(25, n // (4 * max(workers, 1)) or 1)),
                                    on_result=bar.update)
    summary = summarize(results)
    typer.echo(f"{summary.walked}/{summary.n} walked ({100 * summary.walk_fraction:.1f}%) "
               f"for {seconds:g} s on profile {profile}")
    counts, edges = summary.histogram()
    width = max(counts.max(), 1)
    for count, lo, hi in zip(counts, edges[:-1], edges[1:], strict=True):
        typer.echo(f"  phi {lo:7.1f} .. {hi:7.1f} | {'#' * int(40 * count / width):<40} {count}")
    if out:
        np.savez(out, points=points, phi=summary.phi, cost=summary.cost, fell=summary.fell)
        typer.echo(f"wrote {out}")


def _settings(data_dir: str | None, **overrides: object) -> Settings:
    """The service's settings: these options where given, else the environment's DOGBO_*, else the defaults."""
    values = {k: v for k, v in overrides.items() if v is not None}
    if data_dir:
        values["data_dir"] = data_dir
    return Settings(**values)


def _default(setting: str) -> object:
    """A setting's default, for the help texts."""
    return Settings.model_fields[setting].default


@app.command()
def serve(
    host: Annotated[str | None, typer.Option(help=f"bind address (default: DOGBO_HOST, else {_default('host')}, "
                                                  "this machine only)", show_default=False)] = None,
    port: Annotated[int | None, typer.Option(help=f"port to listen on (default: DOGBO_PORT, else {_default('port')})",
                                             show_default=False)] = None,
    lan: Annotated[bool, typer.Option(help="serve the lab network: listen on every interface and print links "
                                           "with this machine's LAN address")] = False,
    public_url: Annotated[str | None, typer.Option(help="the address browsers use, for the links printed "
                                                        "(e.g. https://atrias-lab.local:8000)")] = None,
    certfile: Annotated[str | None, typer.Option(help="TLS: serve https with this certificate (PEM)")] = None,
    keyfile: Annotated[str | None, typer.Option(help="TLS: the certificate's private key (PEM)")] = None,
    data_dir: Annotated[str | None, typer.Option(help="SQLite file, grids, previews, logs")] = None,
    scheduler: Annotated[str | None, typer.Option(help="tcp://host:port of a Dask scheduler; default: local")] = None,
    workers: Annotated[int | None, typer.Option(help="local worker processes (default: one per core)")] = None,
    demo: Annotated[bool, typer.Option(help="create the demo study and run its stand-in robot")] = True,
) -> None:
    """Run migrations, start the simulation workers, and serve the API, the UI and the 3-D view (one port)."""
    import uvicorn

    from dogbo.service.addresses import serve_plan
    from dogbo.service.app import create_app
    from dogbo.service.demo import start_demo

    settings = _settings(data_dir, host=host, port=port, scheduler=scheduler, n_workers=workers)
    port = settings.port
    try:
        # --lan picks the interfaces itself; an explicit --host with it is refused.
        plan = serve_plan(host if host is not None or lan else settings.host, port, lan, public_url, certfile,
                          keyfile)
    except ValueError as exc:
        _fail(str(exc))
        return
    settings = settings.model_copy(update={"host": plan.host})
    # The port first: a second server on a busy port must stop before it migrates, starts workers or
    # prints a sign-in link and a token for a database nobody can reach. Uvicorn serves this very socket.
    listener = _listen(plan.host, port)
    base_url = plan.base_url

    def ready(application) -> None:  # type: ignore[no-untyped-def]
        from dogbo.auth.security import LOGIN_TTL, issue_token, replace_startup_token

        with application.state.db.session() as s:
            link = issue_token(s, "operator (browser)", "operator", kind="login")
            api_token = replace_startup_token(s)
        _write_address(settings, base_url)
        typer.echo(f"DoG-BO is serving at {base_url}  (data: {settings.data_dir.resolve()})")
        for warning in plan.warnings:
            typer.secho(f"  warning: {warning}", fg=typer.colors.YELLOW, err=True)
        typer.echo(f"  open in a browser (one-time sign-in link, valid {int(LOGIN_TTL.total_seconds() // 60)} min): "
                   f"{base_url}/login?token={link}")
        typer.echo(f"  operator API token for scripts: {api_token}  (it replaces the one the last start printed)")
        typer.echo(f"  resumed {application.state.resumed} unfinished simulation jobs")
        if demo:
            start_demo(application, settings, plan.local_url, verify=certfile is None)

    # SIGTERM: requests still open after 8 s are cut, so the server stops within 10 s.
    # asyncio's own loop, not uvloop: under a burst of 1,000 new connections uvloop answered a /health on a fresh
    # connection after up to 2.4 s (accepted behind the burst) where asyncio's answered within 0.4 s, at 15% fewer
    # notes edits a second at 32 clients (benchmarks/write_path.py).
    config = uvicorn.Config(create_app(settings, on_ready=ready), host=plan.host, port=port, log_level="warning",
                            ssl_certfile=certfile, ssl_keyfile=keyfile, timeout_graceful_shutdown=8, loop="asyncio")
    try:
        uvicorn.Server(config).run(sockets=[listener])
    finally:
        (settings.data_dir / ADDRESS_FILE).unlink(missing_ok=True)


# Where a running 'dogbo serve' says it can be reached, in its data directory (read by 'dogbo login-url').
ADDRESS_FILE = "server.json"


def _write_address(settings: Settings, base_url: str) -> None:
    from dogbo.core import files

    try:
        with files.written_whole(settings.data_dir / ADDRESS_FILE) as tmp:
            tmp.write_text(json.dumps({"url": base_url, "pid": os.getpid()}))
    except OSError as exc:  # e.g. a full disk: 'dogbo login-url' then needs --url
        typer.echo(f"  warning: could not record the address for 'dogbo login-url' ({exc.strerror})", err=True)


def _running_address(settings: Settings) -> str | None:
    """The address the server of this data directory printed, if that server still runs."""
    try:
        found = json.loads((settings.data_dir / ADDRESS_FILE).read_text())
        os.kill(int(found["pid"]), 0)
        return str(found["url"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _listen(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port``, or a clear error (exit 2) when it is taken or not this machine's."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # IPPROTO_TCP named, not 0: asyncio turns Nagle's algorithm off only on sockets that say they are TCP, and
    # the accepted ones inherit this; without it each small answer waited ~40 ms for the client's delayed ACK.
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        taken = exc.errno == errno.EADDRINUSE
        _fail(f"{host}:{port} is already in use (another 'dogbo serve'?): stop it or choose --port" if taken
              else f"cannot listen on {host}:{port}: {exc.strerror}")
    sock.listen(2048)
    sock.set_inheritable(True)
    return sock


@app.command()
def worker(
    scheduler: Annotated[str, typer.Option(help="tcp:// (loopback) or tls://host:port of the Dask scheduler")],
    nworkers: Annotated[int | None, typer.Option(help="worker processes on this machine (default: DOGBO_N_WORKERS, "
                                                      "else one per core)", show_default=False)] = None,
    tls_dir: Annotated[str | None, typer.Option(help="certificates for tls:// (default: DOGBO_TLS_DIR)")] = None,
    allow_plain: Annotated[bool, typer.Option(help="allow tcp:// beyond loopback (private networks only; "
                                                   "or DOGBO_ALLOW_PLAIN_SCHEDULER=1)")] = False,
) -> None:
    """Join a simulation worker pool: one single-threaded process per core."""
    import asyncio

    from distributed import Nanny

    from dogbo.core.tls import check_scheduler_address, security

    settings = _settings(None, n_workers=nworkers, tls_dir=tls_dir, allow_plain_scheduler=allow_plain or None)
    nworkers = settings.n_workers
    try:
        if not settings.allow_plain_scheduler:
            check_scheduler_address(scheduler, settings.tls_dir)
        sec = security(settings.tls_dir) if settings.tls_dir else None
    except (ValueError, FileNotFoundError) as exc:
        _fail(str(exc))
        return

    async def run() -> None:
        nannies = [Nanny(scheduler, nthreads=1, security=sec) for _ in range(nworkers)]
        await asyncio.gather(*nannies)
        typer.echo(f"{nworkers} simulation workers joined {scheduler}")
        await asyncio.gather(*(n.finished() for n in nannies))

    asyncio.run(run())


@app.command("robot-sim")
def robot_sim(
    study: Annotated[int, typer.Option(help="study id")],
    url: Annotated[str, typer.Option(envvar="DOGBO_URL", help="the server")] = "http://127.0.0.1:8000",
    token: Annotated[str | None, typer.Option(envvar="DOGBO_TOKEN", help="a runner or operator token")] = None,
    max_trials: Annotated[int | None, typer.Option(help="stop after this many trials")] = None,
) -> None:
    """Play the robot with the study's simulator variant: claim approved trials, run them, post logs."""
    from dogbo.client import DogboClient
    from dogbo.robot.stand_in import serve_forever

    if not token:
        _fail("a token is required: --token or DOGBO_TOKEN (create one with 'dogbo token --role runner')")
    with DogboClient(url, token) as api:
        n = serve_forever(api, study, max_trials=max_trials)
    typer.echo(f"ran {n} trials")


@app.command("tls-certs")
def tls_certs(
    out: Annotated[str, typer.Option(help="folder for ca.pem, node.pem, node-key.pem")],
    host: Annotated[list[str] | None, typer.Option(help="a host name or IP this machine is reached at (repeat; "
                                                        "default: its LAN address and host name)")] = None,
) -> None:
    """Create a lab CA and this machine's certificate: https for 'dogbo serve --lan', and mutual TLS for a Dask
    scheduler listening beyond 127.0.0.1."""
    import socket
    from pathlib import Path

    from dogbo.core.tls import make_certificates
    from dogbo.service.addresses import lan_address

    names = host or list(dict.fromkeys([lan_address(), socket.gethostname()]))
    make_certificates(Path(out), names)
    typer.echo(f"wrote {out}/ca.pem, node.pem, node-key.pem for {', '.join(names)} (and loopback)")
    typer.echo(f"  https: dogbo serve --lan --certfile {out}/node.pem --keyfile {out}/node-key.pem, and install "
               f"{out}/ca.pem as a trusted CA on each tablet (scripts: SSL_CERT_FILE={out}/ca.pem)")
    typer.echo(f"  Dask: dask scheduler --tls-ca-file {out}/ca.pem --tls-cert {out}/node.pem --tls-key "
               f"{out}/node-key.pem; the server and workers with DOGBO_TLS_DIR={out} and a tls:// address")


@app.command()
def token(
    role: Annotated[str | None, typer.Option(help="operator, runner or viewer (to create one)")] = None,
    name: Annotated[str, typer.Option(help="who holds it")] = "script",
    data_dir: Annotated[str | None, typer.Option(
        help="the service's data directory (default: ./data, or DOGBO_DATA_DIR)", show_default=False)] = None,
    login: Annotated[bool, typer.Option(help="a one-time browser sign-in link token instead")] = False,
    list_: Annotated[bool, typer.Option("--list", help="list every token and session (never their secrets)")] = False,
    revoke: Annotated[int | None, typer.Option(help="revoke the token or session with this id")] = None,
) -> None:
    """Create an API token (printed once; only its hash is stored), or list and revoke them."""
    from dogbo.auth.offline import issue, revoke_token, token_table
    from dogbo.core.errors import ServiceError

    settings = _settings(data_dir)
    try:
        if list_:
            typer.echo("\n".join(token_table(settings)) or "no tokens yet")
        elif revoke is not None:
            typer.echo(revoke_token(settings, revoke))
        elif role is None:
            _fail("say what to do: --role ROLE to create a token, --list, or --revoke ID")
        else:
            typer.echo(issue(settings, name, role, kind="login" if login else "api"))
    except ServiceError as exc:
        _fail(exc.message)


@app.command()
def backup(
    archive: Annotated[str, typer.Argument(help="the archive to write (.tar, or .tar.gz to compress it)")],
    data_dir: Annotated[str | None, typer.Option(
        help="the service's data directory (default: ./data, or DOGBO_DATA_DIR)", show_default=False)] = None,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
) -> None:
    """Copy the data directory (the database, through SQLite's online backup, and its files) into one archive;
    safe while the server runs."""
    from pathlib import Path

    from dogbo.backup import BackupError
    from dogbo.backup import backup as make_backup

    settings = _settings(data_dir)
    try:
        done = make_backup(settings.data_dir, Path(archive), progress=not quiet)
    except (BackupError, OSError) as exc:
        _fail(str(exc))
        return
    typer.echo(f"wrote {archive}: the database and {done.files} files, {done.bytes / 1e6:.1f} MB "
               f"({done.archive_bytes / 1e6:.1f} MB archived) in {done.seconds:.1f} s")


@app.command()
def restore(
    archive: Annotated[str, typer.Argument(help="an archive of 'dogbo backup'")],
    data_dir: Annotated[str, typer.Option(help="the data directory to restore into (new or empty)")],
    force: Annotated[bool, typer.Option(help="replace the contents of a non-empty data directory (stop its "
                                             "server first)")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
) -> None:
    """Unpack a backup into a data directory; 'dogbo serve --data-dir DIR' serves it, from any folder."""
    from pathlib import Path

    from dogbo.backup import BackupError
    from dogbo.backup import restore as unpack

    try:
        done = unpack(Path(archive), Path(data_dir), force=force, progress=not quiet)
    except (BackupError, OSError) as exc:
        _fail(str(exc))
        return
    typer.echo(f"restored {archive} into {data_dir}: the database and {done.files} files, "
               f"{done.bytes / 1e6:.1f} MB in {done.seconds:.1f} s")


@app.command("login-url")
def login_url(
    role: Annotated[str, typer.Option(help="operator, runner or viewer")] = "operator",
    url: Annotated[str | None, typer.Option(help="the server's address as the browser will reach it (default: the "
                                            "address the running server printed)", show_default=False)] = None,
    name: Annotated[str, typer.Option(help="who signs in with it")] = "browser",
    data_dir: Annotated[str | None, typer.Option(
        help="the service's data directory (default: ./data, or DOGBO_DATA_DIR)", show_default=False)] = None,
) -> None:
    """Print a one-time browser sign-in link (run it where the server's data directory is)."""
    from dogbo.auth.offline import issue
    from dogbo.auth.security import LOGIN_TTL
    from dogbo.core.errors import ServiceError

    settings = _settings(data_dir)
    try:
        token = issue(settings, f"{name} ({role})", role, kind="login")
    except ServiceError as exc:
        _fail(exc.message)
        return
    if url is None:
        url = _running_address(settings)
        if url is None:
            url = f"http://127.0.0.1:{settings.port}"
            typer.echo(f"  no running server of {settings.data_dir.resolve()} found: assuming {url} (--url to say)",
                       err=True)
    typer.echo(f"{url.rstrip('/')}/login?token={token}")
    typer.echo(f"  one sign-in, within {int(LOGIN_TTL.total_seconds() // 60)} min", err=True)
