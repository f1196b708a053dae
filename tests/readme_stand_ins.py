"""What tests/test_readme.py runs in place of the README commands that cannot run inside a test.

    python tests/readme_stand_ins.py serve ARGS...        dogbo serve ARGS on a free port, until its sign-in link
    python tests/readme_stand_ins.py docker ARGS...       docker compose ARGS, checked against docker-compose.yml
    python tests/readme_stand_ins.py pip install ARGS...  checked against the Dockerfile's RUN lines

The conventions themselves are described in tests/test_readme.py's docstring.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SERVE_TIMEOUT_S = 180.0


def fail(message: str) -> int:
    print(f"readme stand-in: {message}", file=sys.stderr)
    return 1


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(args: list[str]) -> int:
    """``dogbo serve ARGS`` with ``--port`` replaced by a free one (``--lan`` by loopback and a ``--public-url``
    with this machine's LAN address), in the block's folder, on its own data (the
    test server's DOGBO_DATA_DIR is not passed on), one worker, a tiny demo grid; stopped once it printed its
    sign-in link."""
    rest: list[str] = []
    skip = False
    port = free_port()
    for arg in args:
        if skip:
            skip = False
        elif arg == "--port":
            skip = True
        elif arg == "--lan":
            from dogbo.service.addresses import lan_address

            # Servers in tests bind 127.0.0.1 only: the links still carry the LAN address, as --lan prints them.
            scheme = "https" if "--certfile" in args else "http"
            rest += ["--host", "127.0.0.1", "--public-url", f"{scheme}://{lan_address()}:{port}"]
        elif not arg.startswith("--port="):
            rest.append(arg)
    env = {k: v for k, v in os.environ.items() if k != "DOGBO_DATA_DIR"}
    env.update(DOGBO_N_WORKERS="1", DOGBO_DEMO_GRID_SIZE="16", PYTHONUNBUFFERED="1")
    with tempfile.TemporaryFile("w+") as out:
        proc = subprocess.Popen([sys.executable, "-m", "dogbo.cli", "serve", *rest, "--port", str(port)],
                                stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        deadline = time.monotonic() + SERVE_TIMEOUT_S
        try:
            while True:
                out.seek(0)
                text = out.read()
                if "/login?token=" in text:
                    print(text)
                    return 0
                if proc.poll() is not None:
                    print(text)
                    return fail(f"dogbo serve {' '.join(args)} exited ({proc.returncode}) before its sign-in link")
                if time.monotonic() > deadline:
                    print(text)
                    return fail(f"dogbo serve {' '.join(args)} printed no sign-in link in {SERVE_TIMEOUT_S:.0f} s")
                time.sleep(0.3)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(timeout=10)


def docker(args: list[str]) -> int:
    """No engine here: ``docker compose ...`` must name the compose file's services and a known subcommand."""
    if args[:1] != ["compose"]:
        return fail(f"'docker {' '.join(args)}' has no convention in tests/test_readme.py (only docker compose)")
    services = yaml.safe_load((ROOT / "docker-compose.yml").read_text())["services"]
    words = args[1:]
    if not words or words[0] not in ("up", "ps", "exec", "logs", "down", "build"):
        return fail(f"'docker compose {' '.join(words)}': a subcommand this stand-in knows (up, ps, exec, ...)")
    for i, word in enumerate(words):
        if word == "--scale":
            name, _, count = words[i + 1].partition("=")
            if name not in services or not count.isdigit():
                return fail(f"--scale {words[i + 1]}: the compose file's services are {sorted(services)}")
    if words[0] == "exec" and (len(words) < 2 or words[1] not in services):
        return fail(f"docker compose exec: the compose file's services are {sorted(services)}")
    return 0


def pip(args: list[str]) -> int:
    """A ``pip install`` line is what sets up the environment this test runs in: not run again here, it must be
    one of the Dockerfile's RUN lines (the image installs exactly what the README says)."""
    command = " ".join(["pip", *args])
    runs = {line.strip()[len("RUN "):].strip() for line in (ROOT / "Dockerfile").read_text().splitlines()
            if line.strip().startswith("RUN ")}
    if args[:1] != ["install"] or command not in runs:
        return fail(f"'{command}' is not one of the Dockerfile's RUN lines: {sorted(runs)}")
    return 0


def main(argv: list[str]) -> int:
    handlers = {"serve": serve, "docker": docker, "pip": pip}
    if not argv or argv[0] not in handlers:
        return fail(f"usage: readme_stand_ins.py {'|'.join(handlers)} ARGS...")
    return handlers[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
