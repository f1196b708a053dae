"""The container recipe, tested as far as a machine without a Docker engine can.

- docker-compose.yml parses; the server and the workers wait for the scheduler's health check
  (``depends_on: condition: service_healthy``); only the API port is published; each health check is run
  here against the real thing it checks (the server's ``/api/v1/health``, a Dask scheduler started with the
  compose file's own command) and fails against a port where nothing listens.
- The Dockerfile's UI stage runs here: its WORKDIR, COPY and RUN lines replayed in a temporary folder (the
  same ``npm ci`` and ``npm run build``), and the runtime stage's ``COPY --from=ui`` finds the build there.
- The runtime stage is python:3.11-slim with gcc, installs CPU torch 2.13.0 from the PyTorch CPU index before
  the project, and its install commands are the README's (tests/test_readme.py runs the README's blocks).
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml
from dogbo.testing import RunningServer, free_port, start_server

ROOT = Path(__file__).resolve().parents[1]
TORCH_CPU = "pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu"


@dataclass
class Stage:
    base: str
    name: str | None
    steps: list[tuple[str, str]] = field(default_factory=list)  # (instruction, arguments)

    def runs(self) -> list[str]:
        return [args for op, args in self.steps if op == "RUN"]


def dockerfile_stages(path: Path = ROOT / "Dockerfile") -> list[Stage]:
    """The Dockerfile's stages: continuation lines joined, comments dropped."""
    stages: list[Stage] = []
    logical = ""
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not logical and (not line or line.startswith("#")):
            continue
        if line.endswith("\\"):
            logical += line[:-1] + " "
            continue
        logical += line
        op, _, args = logical.partition(" ")
        logical = ""
        op = op.upper()
        if op == "FROM":
            words = args.split()
            stages.append(Stage(base=words[0], name=words[2] if len(words) == 3 and words[1].upper() == "AS" else None))
        else:
            assert stages, f"{op} before FROM in the Dockerfile"
            stages[-1].steps.append((op, args.strip()))
    return stages


def test_the_ui_stage_builds_the_ui_here(tmp_path: Path):
    """Replay the UI stage (WORKDIR, COPY from the repository, RUN) under a temporary root."""
    if shutil.which("npm") is None:
        pytest.fail("npm (Node 20) is needed to build the UI, as 'make test' does")
    ui, runtime = dockerfile_stages()
    assert ui.base.startswith("node:20") and ui.name == "ui"
    image = tmp_path / "image"
    workdir = image
    for op, args in ui.steps:
        if op == "WORKDIR":
            workdir = image / args.lstrip("/")
            workdir.mkdir(parents=True, exist_ok=True)
        elif op == "COPY":
            *sources, dest = shlex.split(args)
            target = workdir / dest
            for source in sources:
                src = ROOT / source
                assert src.exists(), f"COPY {source}: not in the repository"
                if src.is_dir():
                    shutil.copytree(src, target, dirs_exist_ok=True)
                else:
                    if dest.endswith("/"):
                        target.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(src, target / src.name if target.is_dir() else target)
        elif op == "RUN":
            out = subprocess.run(["sh", "-c", args], cwd=workdir, capture_output=True, text=True, timeout=600)
            assert out.returncode == 0, f"RUN {args}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
        else:
            raise AssertionError(f"the UI stage's {op} is not replayed here: extend this test")
    (source, dest), = [shlex.split(a)[1:] for op, a in runtime.steps if op == "COPY" and a.startswith("--from=ui")]
    built = image / source.lstrip("/")
    assert (built / "index.html").is_file() and any((built / "assets").glob("*.js"))
    assert (built / "api-docs" / "swagger-ui-bundle.js").is_file()  # /docs without internet
    assert dest == "frontend/dist"  # where dogbo.service.web_ui serves it from, beside the editable install


def test_the_runtime_stage_installs_cpu_torch_then_the_project_as_the_readme_says():
    _, runtime = dockerfile_stages()
    assert runtime.base == "python:3.11-slim" and runtime.name is None
    runs = runtime.runs()
    assert any("apt-get install" in r and "gcc" in r for r in runs)  # the Cython build
    installs = [r for r in runs if r.startswith("pip install")]
    assert installs[0] == TORCH_CPU, installs
    assert installs.index(TORCH_CPU) < installs.index("pip install -e .")
    readme = (ROOT / "README.md").read_text()
    for command in installs:
        assert f"\n{command}\n" in readme, f"the README does not show the image's install command {command!r}"
    copies = [shlex.split(a) for op, a in runtime.steps if op == "COPY" and not a.startswith("--from")]
    for *sources, _ in copies:
        for source in sources:
            assert (ROOT / source).exists(), f"COPY {source}: not in the repository"
    ignored = (ROOT / ".dockerignore").read_text().split()
    assert {"frontend/node_modules", "frontend/dist", "data", ".git"} <= set(ignored)


def compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def test_compose_waits_for_healthy_services_and_publishes_only_the_api():
    services = compose()["services"]
    assert set(services) == {"scheduler", "worker", "server"}
    for name in ("worker", "server"):
        assert services[name]["depends_on"]["scheduler"]["condition"] == "service_healthy", name
    for name in ("scheduler", "server"):
        check = services[name]["healthcheck"]
        assert check["test"][:4] == ["CMD", "python", "-m", "dogbo.healthcheck"], name
    assert services["server"]["healthcheck"]["test"][4].endswith(":8000/api/v1/health")
    assert services["server"]["ports"] == ["127.0.0.1:8000:8000"]
    assert not any("ports" in services[name] for name in ("scheduler", "worker"))
    assert "--no-demo" in services["server"]["command"]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> RunningServer:
    srv = start_server(tmp_path_factory.mktemp("containers") / "data", workers=1)
    yield srv
    srv.stop()


def test_the_compose_commands_options_are_the_cli_s():
    """Every option the compose file passes to ``dogbo serve`` and ``dogbo worker`` exists (a renamed or removed
    option would stop the container at start)."""
    import typer
    from dogbo.cli.main import app

    group = typer.main.get_command(app)
    for name, service in compose()["services"].items():
        command = service["command"]
        if command[0] != "dogbo":
            continue
        sub = group.commands[command[1]]  # type: ignore[attr-defined]
        known = {opt for param in sub.params for opt in (*param.opts, *param.secondary_opts)}
        given = {word for word in command[2:] if word.startswith("--")}
        assert given <= known, f"{name}: dogbo {command[1]} has no {sorted(given - known)}"


def _run_check(test: list[str], url: str) -> subprocess.CompletedProcess:
    command = [sys.executable if word == "python" else word for word in test[1:-1]] + [url]
    return subprocess.run(command, capture_output=True, text=True, timeout=60)


def test_the_server_health_check_passes_on_a_live_server_and_fails_on_a_dead_port(server: RunningServer):
    test = compose()["services"]["server"]["healthcheck"]["test"]
    path = test[-1].split(":8000", 1)[1]
    ok = _run_check(test, f"{server.url}{path}")
    assert ok.returncode == 0, ok.stderr
    dead = _run_check(test, f"http://127.0.0.1:{free_port()}{path}")
    assert dead.returncode == 1 and "is unreachable" in dead.stderr
    wrong = _run_check(test, f"{server.url}/api/v1/no-such-thing")
    assert wrong.returncode == 1 and "answered 404" in wrong.stderr


@pytest.mark.slow
def test_the_scheduler_health_check_passes_on_the_compose_files_scheduler(tmp_path: Path):
    """The scheduler started with the compose file's own command (loopback and free ports instead of 0.0.0.0,
    8786 and 8787), checked with the compose file's own health check."""
    service = compose()["services"]["scheduler"]
    port, dashboard = free_port(), free_port()
    swap = {"0.0.0.0": "127.0.0.1", "8786": str(port), ":8787": f"127.0.0.1:{dashboard}"}
    command = [sys.executable if w == "python" else swap.get(w, w) for w in service["command"]]
    test = service["healthcheck"]["test"]
    url = test[-1].replace(":8787", f":{dashboard}")
    assert _run_check(test, url).returncode == 1  # nothing there yet
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=(tmp_path / "scheduler.log").open("w"))
    try:
        deadline = time.monotonic() + 60
        while (result := _run_check(test, url)).returncode != 0:
            assert proc.poll() is None, (tmp_path / "scheduler.log").read_text()
            assert time.monotonic() < deadline, result.stderr
            time.sleep(0.5)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
