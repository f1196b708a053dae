"""The ``dogbo sim`` and ``dogbo landscape`` commands, run in-process."""

from __future__ import annotations

import json

from dogbo.cli.main import app
from dogbo.core.db import upgrade
from typer.testing import CliRunner

runner = CliRunner()


def test_sim_prints_a_walking_summary():
    result = runner.invoke(app, ["sim", "--space", "raibert5d", "--profile", "0.5", "--seconds", "3"])
    assert result.exit_code == 0, result.output
    assert "walked (time limit)" in result.output
    assert "phi" in result.output and "cost: hardware" in result.output


def test_sim_json_is_the_full_result():
    result = runner.invoke(app, ["sim", "--profile", "0.5", "--seconds", "2", "--json",
                                 "--variant", '{"torso_mass_scale": 1.15}'])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["spec"]["variant"]["torso_mass_scale"] == 1.15
    assert data["record"]["fell"] is False
    assert data["dog"]["phi"] > 0


def test_sim_bad_inputs_name_the_problem():
    cases = [
        (["--params", "1,2,3"], "takes 5 parameters"),
        (["--params", "0.5,0.3,0,-100,-150"], "'K_pt' = -100.0 is outside its bounds"),
        (["--profile", "0.4x"], "segment 1 '0.4x' is malformed"),
        (["--space", "hopper"], "unknown controller space 'hopper'"),
        (["--variant", '{"torso_mas_scale": 1.1}'], "torso_mas_scale"),
        (["--variant", "{not json"], "neither a JSON object nor a JSON file"),
    ]
    for args, message in cases:
        result = runner.invoke(app, ["sim", *args])
        assert result.exit_code == 2, (args, result.output)
        assert message in result.output, (args, result.output)


def test_landscape_reports_walk_fraction_and_histogram(tmp_path):
    out = tmp_path / "land.npz"
    result = runner.invoke(app, ["landscape", "--n", "8", "--seconds", "1", "--workers", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "/8 walked (" in result.output
    assert result.output.count("phi ") == 12
    assert out.exists()


def test_token_create_list_and_revoke(tmp_path):
    data = str(tmp_path / "data")
    nowhere = runner.invoke(app, ["token", "--list", "--data-dir", data])
    assert nowhere.exit_code == 2 and "there is no data directory" in nowhere.output and "--data-dir" in nowhere.output
    (tmp_path / "data").mkdir()
    empty = runner.invoke(app, ["token", "--role", "runner", "--data-dir", data])
    assert empty.exit_code == 2 and f"there is no DoG-BO database in {tmp_path / 'data'}" in empty.output
    assert not (tmp_path / "data" / "dogbo.sqlite").exists()  # refused, not created
    upgrade(f"sqlite:///{tmp_path / 'data' / 'dogbo.sqlite'}")  # what 'dogbo serve' does on its first start
    created = runner.invoke(app, ["token", "--role", "runner", "--name", "robot-1", "--data-dir", data])
    assert created.exit_code == 0, created.output
    listed = runner.invoke(app, ["token", "--list", "--data-dir", data])
    assert listed.exit_code == 0 and "robot-1" in listed.output and " live " in listed.output, listed.output
    token_id = listed.output.split()[0]
    revoked = runner.invoke(app, ["token", "--revoke", token_id, "--data-dir", data])
    assert revoked.exit_code == 0 and f"revoked token {token_id} (api, runner, robot-1)" in revoked.output
    assert " revoked " in runner.invoke(app, ["token", "--list", "--data-dir", data]).output
    missing = runner.invoke(app, ["token", "--revoke", "999", "--data-dir", data])
    assert missing.exit_code == 2 and "token 999 does not exist" in missing.output
    nothing = runner.invoke(app, ["token", "--data-dir", data])
    assert nothing.exit_code == 2 and "--role ROLE to create a token, --list, or --revoke ID" in nothing.output


def test_serve_on_a_busy_port_exits_before_it_prints_a_token(tmp_path):
    """A second server on a taken port says so and stops: no sign-in link, no token, no new database."""
    import socket
    import subprocess
    import sys

    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    port = busy.getsockname()[1]
    data = tmp_path / "data"
    try:
        out = subprocess.run([sys.executable, "-m", "dogbo.cli", "serve", "--port", str(port), "--data-dir", str(data),
                              "--workers", "1", "--no-demo"], capture_output=True, text=True, timeout=120)
    finally:
        busy.close()
    assert out.returncode == 2
    assert f"127.0.0.1:{port} is already in use" in out.stderr
    assert "token" not in out.stdout and "login?token=" not in out.stdout
    assert not data.exists()


def test_login_url_prints_a_link_that_signs_in_once_and_then_explains_itself(server):
    """``dogbo login-url`` on the server's data directory: the link, to the running server's address, signs a browser
    in; used again, a browser gets a page naming the command (a script still gets the JSON error)."""
    import subprocess
    import sys

    import httpx

    # Without --url: the address the running server printed (its data directory's server.json), its own port.
    out = subprocess.run([sys.executable, "-m", "dogbo.cli", "login-url", "--role", "viewer",
                          "--data-dir", str(server.data_dir)], capture_output=True, text=True, timeout=60, check=True)
    link = out.stdout.strip().splitlines()[-1]
    assert link.startswith(f"{server.url}/login?token=") and server.port != 8000
    with httpx.Client() as browser:
        first = browser.get(link, headers={"Accept": "text/html"})
        assert first.status_code == 303 and first.headers["location"] == "/"
        assert browser.get(f"{server.url}/api/v1/studies").status_code == 200  # signed in by the cookie
        again = browser.get(link, headers={"Accept": "text/html,application/xhtml+xml"})
    assert again.status_code == 401
    assert again.headers["content-type"].startswith("text/html")
    assert "dogbo login-url" in again.text and "<script" not in again.text
    scripted = httpx.get(link)
    assert scripted.status_code == 401 and "dogbo login-url" in scripted.json()["error"]


def test_token_commands_outside_the_repository_say_where_they_looked(tmp_path, server):
    """Run from a folder without ./data: no traceback, the resolved folder named, and how to choose one; with
    DOGBO_DATA_DIR the token is made in the server's database and opens its API."""
    import os
    import subprocess
    import sys

    import httpx

    elsewhere = tmp_path / "lab"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "DOGBO_DATA_DIR"}
    for command in (["token", "--role", "runner"], ["token", "--list"], ["login-url"]):
        out = subprocess.run([sys.executable, "-m", "dogbo.cli", *command], cwd=elsewhere, env=env,
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, (command, out.stderr)
        assert "Traceback" not in out.stderr and out.stdout == ""
        error = out.stderr.strip().splitlines()[-1]
        assert error == (f"error: there is no data directory {elsewhere.resolve() / 'data'} (the database of "
                         "'dogbo serve'); run the command where 'dogbo serve' runs (its ./data), or choose the data "
                         "directory with --data-dir or DOGBO_DATA_DIR"), (command, error)

    made = subprocess.run([sys.executable, "-m", "dogbo.cli", "token", "--role", "viewer", "--name", "elsewhere"],
                          cwd=elsewhere, env={**env, "DOGBO_DATA_DIR": str(server.data_dir)}, capture_output=True,
                          text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    token = made.stdout.strip().splitlines()[-1]
    assert httpx.get(f"{server.url}/api/v1/studies", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    assert not (elsewhere / "data").exists()


def test_token_on_a_file_that_is_not_a_database_says_so(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "dogbo.sqlite").write_text("not a database")
    result = runner.invoke(app, ["token", "--role", "runner", "--data-dir", str(tmp_path / "data")])
    assert result.exit_code == 2
    assert (f"error: cannot use the database {tmp_path / 'data' / 'dogbo.sqlite'} (file is not a database); run the "
            "command where 'dogbo serve' runs") in result.output
