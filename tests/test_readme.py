"""Every fenced code block of README.md runs as written, against a real server.

The conventions (a new block must fit one, or add its own here):

- Each block's info string says what it is: ``bash`` (or ``sh``) and ``python`` blocks are run; ``text``
  blocks (diagrams, sample output) are not. A block with no info string or another one fails
  ``test_every_block_says_what_it_is``.
- Each block runs on its own, in a fresh empty folder (not the repository), as a reader's terminal after
  ``make serve`` would: the environment has ``DOGBO_URL`` (a real ``dogbo serve`` started for this module on a
  free port, standing for http://127.0.0.1:8000), ``DOGBO_DATA_DIR`` (its data directory, standing for the
  ``./data`` of ``make serve``) and ``DOGBO_TOKEN`` (the operator token it printed). So a block names neither
  the URL nor the token literally; it may export its own (``export DOGBO_TOKEN=$(dogbo token ...)``). Shell
  variables and files do not carry from one block to the next.
- ``bash`` blocks run with ``set -eo pipefail``: every command must succeed. These commands cannot run inside
  a test and are replaced by shell functions (tests/readme_stand_ins.py) that check them instead:
  - ``make TARGET``: ``make --dry-run -C <repository> TARGET`` (the target exists and its recipe parses; the
    real ``make test`` is this suite, ``make serve`` a server that never exits);
  - ``dogbo serve ARGS``: run with ``--port`` replaced by a free port (``--lan`` by ``--host 127.0.0.1`` and a
    ``--public-url`` with this machine's LAN address: tests bind loopback only, the links are as ``--lan``'s),
    on the block's own ``./data`` unless ARGS say ``--data-dir``, with one worker and a 16-point demo grid,
    until it prints its one-time sign-in link (``/login?token=``); then stopped, and the block goes on;
  - ``docker compose ...`` (no Docker engine here): the subcommand is known and every service it names
    (``--scale NAME=N``, ``exec NAME``) is in docker-compose.yml; tests/test_containers.py tests the compose
    file and the Dockerfile themselves;
  - ``pip install ...``: not run (it would reinstall the environment this test runs in); the command must be
    one of the Dockerfile's ``RUN`` lines word for word, so the image installs what the README says.
  Any other command runs for real, ``dogbo`` from this test's Python environment.
- ``python`` blocks run as a script with this test's interpreter and the same environment.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from dogbo.testing import RunningServer, start_server

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RUN_KINDS = {"bash": "bash", "sh": "bash", "python": "python"}
SKIP_KINDS = {"text"}
BLOCK_TIMEOUT_S = 900

STAND_INS = f"""
set -eo pipefail
make() {{ command make --dry-run --no-print-directory -C "{ROOT}" "$@"; }}
docker() {{ "{sys.executable}" "{ROOT / 'tests' / 'readme_stand_ins.py'}" docker "$@"; }}
pip() {{ "{sys.executable}" "{ROOT / 'tests' / 'readme_stand_ins.py'}" pip "$@"; }}
dogbo() {{
  if [ "${{1:-}}" = serve ]; then shift; "{sys.executable}" "{ROOT / 'tests' / 'readme_stand_ins.py'}" serve "$@"
  else command dogbo "$@"; fi
}}
"""


@dataclass(frozen=True)
class Block:
    line: int  # of the opening fence, 1-based
    kind: str
    code: str

    @property
    def name(self) -> str:
        return f"README.md:{self.line}-{self.kind or 'untagged'}"


def readme_blocks(text: str | None = None) -> list[Block]:
    blocks: list[Block] = []
    lines = (README.read_text() if text is None else text).splitlines()
    i = 0
    while i < len(lines):
        opening = re.match(r"^(`{3,})(.*)$", lines[i])
        if opening:
            fence, kind, start = opening.group(1), opening.group(2).strip(), i
            i += 1
            body = []
            while i < len(lines) and lines[i].strip() != fence:
                body.append(lines[i])
                i += 1
            if i == len(lines):
                raise AssertionError(f"README.md:{start + 1}: the fenced block is never closed")
            blocks.append(Block(start + 1, kind, "\n".join(body) + "\n"))
        i += 1
    return blocks


def test_the_block_reader_finds_kinds_and_bodies():
    text = "intro\n```bash\necho hi\n```\n\n```\nart\n```\n````python\nx = '```'\n````\n"
    assert readme_blocks(text) == [Block(2, "bash", "echo hi\n"), Block(6, "", "art\n"),
                                   Block(9, "python", "x = '```'\n")]


def test_every_block_says_what_it_is():
    unknown = [b.name for b in readme_blocks() if b.kind not in RUN_KINDS and b.kind not in SKIP_KINDS]
    assert not unknown, f"blocks without a known info string ({sorted(RUN_KINDS)} run, {sorted(SKIP_KINDS)} not)"


RUNNABLE = [b for b in readme_blocks() if b.kind in RUN_KINDS]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> RunningServer:
    srv = start_server(tmp_path_factory.mktemp("readme") / "data", workers=2, chunk_size=25)
    yield srv
    srv.stop()


def _environment(server: RunningServer) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("DOGBO_")}
    env.update(DOGBO_URL=server.url, DOGBO_TOKEN=server.token, DOGBO_DATA_DIR=str(server.data_dir),
               PATH=f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}", PYTHONUNBUFFERED="1")
    return env


@pytest.mark.slow
@pytest.mark.parametrize("block", RUNNABLE, ids=[b.name for b in RUNNABLE])
def test_the_block_runs_as_written(block: Block, server: RunningServer, tmp_path: Path):
    if RUN_KINDS[block.kind] == "python":
        script = tmp_path / "block.py"
        script.write_text(block.code)
        command = [sys.executable, str(script)]
    else:
        script = tmp_path / "block.sh"
        script.write_text(STAND_INS + block.code)
        command = ["bash", str(script)]
    work = tmp_path / "work"
    work.mkdir()
    out = subprocess.run(command, cwd=work, env=_environment(server), capture_output=True, text=True,
                         timeout=BLOCK_TIMEOUT_S)
    assert out.returncode == 0, (f"{block.name} failed ({out.returncode}):\n{block.code}\n--- stdout\n"
                                 f"{out.stdout[-4000:]}\n--- stderr\n{out.stderr[-4000:]}")


@pytest.mark.slow
def test_a_serve_line_runs_until_its_sign_in_link_then_the_block_goes_on(server: RunningServer, tmp_path: Path):
    """The ``dogbo serve`` convention, for blocks that show serving: a free port, the block's own ./data."""
    script = tmp_path / "serve.sh"
    script.write_text(STAND_INS + "dogbo serve --port 8000 --no-demo\necho served\n")
    out = subprocess.run(["bash", str(script)], cwd=tmp_path, env=_environment(server), capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "/login?token=" in out.stdout and out.stdout.rstrip().endswith("served")
    assert "127.0.0.1:8000/" not in out.stdout  # on a free port, not the one written
    assert (tmp_path / "data" / "dogbo.sqlite").is_file()  # its own data, not the test server's
    early = tmp_path / "early.sh"
    early.write_text(STAND_INS + "dogbo serve --no-such-option\n")
    out = subprocess.run(["bash", str(early)], cwd=tmp_path, env=_environment(server), capture_output=True,
                         text=True, timeout=300)
    assert out.returncode != 0 and "before its sign-in link" in out.stderr


def test_a_failing_command_fails_its_block(server: RunningServer, tmp_path: Path):
    """The runner is not blind: a failing line, a stand-in that finds nothing to check, a bad make target."""
    for code in ("dogbo study show 999999\necho unreachable\n", "docker compose up --scale nosuch=2\n",
                 "pip install torch\n", "make no-such-target\n"):
        script = tmp_path / "bad.sh"
        script.write_text(STAND_INS + code)
        out = subprocess.run(["bash", str(script)], cwd=tmp_path, env=_environment(server), capture_output=True,
                             text=True, timeout=120)
        assert out.returncode != 0 and "unreachable" not in out.stdout, (code, out.stdout, out.stderr)
