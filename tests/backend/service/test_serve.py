"""Serving the lab network: where `dogbo serve` listens, the links it prints, its warnings, and https."""

from __future__ import annotations

import asyncio
import json
import re
import ssl
import subprocess
import sys

import httpx
import pytest
import viser
from dogbo.core.tls import make_certificates
from dogbo.service.addresses import lan_address, serve_plan
from dogbo.testing import free_port, in_thread, start_server
from websockets.asyncio.client import connect


def test_by_default_only_this_machine_is_served():
    plan = serve_plan(None, 8000, lan=False, public_url=None, certfile=None, keyfile=None)
    assert (plan.host, plan.base_url, plan.local_url, plan.warnings) == (
        "127.0.0.1", "http://127.0.0.1:8000", "http://127.0.0.1:8000", [])


def test_lan_listens_everywhere_links_with_the_lan_address_and_warns(tmp_path):
    plan = serve_plan(None, 8123, lan=True, public_url=None, certfile=None, keyfile=None)
    assert plan.host == "0.0.0.0"
    assert plan.base_url == f"http://{lan_address()}:8123" and plan.local_url == "http://127.0.0.1:8123"
    assert len(plan.warnings) == 2
    assert "every machine that reaches it reaches the API" in plan.warnings[0]
    assert "unencrypted" in plan.warnings[1]
    cert, key = tmp_path / "c.pem", tmp_path / "k.pem"
    cert.write_text("x")
    key.write_text("x")
    tls = serve_plan(None, 8123, lan=True, public_url="https://atrias-lab.local:8123/", certfile=str(cert),
                     keyfile=str(key))
    assert tls.base_url == "https://atrias-lab.local:8123" and tls.local_url == "https://127.0.0.1:8123"
    assert len(tls.warnings) == 1 and "unencrypted" not in tls.warnings[0]


def test_lan_address_is_an_address_of_this_machine():
    address = lan_address()
    assert address and " " not in address and address != "0.0.0.0"


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"host": "127.0.0.1", "lan": True}, "leave out --host 127.0.0.1"),
    ({"certfile": "cert.pem"}, "both --certfile and --keyfile"),
    ({"certfile": "/nonexistent/c.pem", "keyfile": "/nonexistent/k.pem"}, "/nonexistent/c.pem is not a file"),
    ({"public_url": "atrias-lab:8000"}, "--public-url must look like https://host:port"),
])
def test_bad_serving_options_say_what_to_fix(kwargs, message):
    options = {"host": None, "port": 8000, "lan": False, "public_url": None, "certfile": None, "keyfile": None,
               **kwargs}
    with pytest.raises(ValueError, match=re.escape(message)):
        serve_plan(**options)


def test_serve_refuses_half_a_tls_setup_before_listening(tmp_path):
    port = free_port()
    out = subprocess.run([sys.executable, "-m", "dogbo.cli", "serve", "--port", str(port), "--data-dir",
                          str(tmp_path / "data"), "--certfile", str(tmp_path / "missing.pem")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "both --certfile and --keyfile" in out.stderr and "token" not in out.stdout
    assert not (tmp_path / "data").exists()


@pytest.fixture(scope="module")
def tls_server(tmp_path_factory):
    certs = tmp_path_factory.mktemp("certs")
    make_certificates(certs, ["atrias-lab.local"])  # its names include loopback, where the test reaches it
    srv = start_server(tmp_path_factory.mktemp("tls") / "data", workers=1, chunk_size=16,
                       tls=(certs / "node.pem", certs / "node-key.pem", certs / "ca.pem"))
    yield srv
    srv.stop()


def test_https_serves_the_api_the_sign_in_and_the_3d_view(tls_server):
    ca = ssl.create_default_context(cafile=str(tls_server.ca))
    log = (tls_server.data_dir.parent / f"server-{tls_server.port}.log").read_text()
    assert f"DoG-BO is serving at https://127.0.0.1:{tls_server.port}" in log
    assert f"https://127.0.0.1:{tls_server.port}/login?token=" in log
    assert httpx.get(f"{tls_server.url}/api/v1/health", verify=ca).status_code == 200
    with pytest.raises(httpx.HTTPError):  # plain http on the https port gets no answer
        httpx.get(f"http://127.0.0.1:{tls_server.port}/api/v1/health", timeout=5)
    # The sign-in cookie is https-only.
    r = httpx.get(f"{tls_server.url}/login", params={"token": tls_server.login_token}, verify=ca)
    set_cookie = r.history[0].headers["set-cookie"] if r.history else r.headers["set-cookie"]
    assert "dogbo_session=" in set_cookie and "Secure" in set_cookie
    with tls_server.client() as api:  # the client, trusting the lab's CA
        study = api.create_study({"name": "tls", "space": "raibert5d", "seconds": 2.0,
                                  "grid": {"space": "raibert5d", "size": 16, "seconds": 1.0}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        (trial,) = api.propose(study.id)
        api.wait_for_preview(trial.id)
    # The 3-D view's websocket over wss, on the same port.
    async def first_message() -> bytes:
        async with connect(f"wss://127.0.0.1:{tls_server.port}/viewer/trials/{trial.id}/preview", ssl=ca,
                           subprotocols=[f"viser-v{viser.__version__}"],
                           additional_headers={"Authorization": f"Bearer {tls_server.token}"}, open_timeout=30) as ws:
            return await asyncio.wait_for(ws.recv(), timeout=30)

    assert len(in_thread(first_message())) > 0


def test_a_cookie_write_to_https_from_an_http_page_is_refused(tls_server):
    """The Origin check compares scheme, host and port: a page served over plain http on the same host and
    port (another program's, or a downgraded one) may not write with the https server's sign-in cookie."""
    ca = ssl.create_default_context(cafile=str(tls_server.ca))
    link = httpx.post(f"{tls_server.url}/api/v1/login-links", json={"name": "scheme probe", "role": "operator"},
                      headers={"Authorization": f"Bearer {tls_server.token}"}, verify=ca)
    assert link.status_code == 201
    with httpx.Client(base_url=tls_server.url, verify=ca) as browser:
        signed_in = browser.get(link.json()["path"], follow_redirects=False)
        assert signed_in.status_code == 303 and "dogbo_session" in browser.cookies
        host = f"127.0.0.1:{tls_server.port}"
        for page in (f"http://{host}", f"http://{host}/#/studies/1", f"https://{host}.evil.example"):
            r = browser.post("/api/v1/logout", headers={"Origin": page})
            assert r.status_code == 403, page
            assert f"Origin {page!r} is not 'https://{host}'" in r.json()["error"]
        assert browser.get("/api/v1/me").status_code == 200  # still signed in: nothing was written
        assert browser.post("/api/v1/logout", headers={"Referer": f"http://{host}/"}).status_code == 403
        assert browser.post("/api/v1/logout", headers={"Origin": f"https://{host}"}).status_code == 204


def test_the_served_connections_send_small_answers_at_once():
    """``dogbo serve``'s listening socket says it is TCP, so asyncio turns Nagle's algorithm off on every
    connection it accepts (on a socket of protocol 0 it did not, and each small answer waited ~40 ms for the
    client's delayed ACK: one client made 20 notes edits a second instead of 300)."""
    import socket

    from dogbo.cli.main import _listen

    listener = _listen("127.0.0.1", free_port())
    nodelay: list[int] = []

    async def main() -> None:
        def accepted(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            nodelay.append(writer.get_extra_info("socket").getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY))
            writer.close()

        server = await asyncio.start_server(accepted, sock=listener)
        _, writer = await asyncio.open_connection(*listener.getsockname())
        for _ in range(100):
            if nodelay:
                break
            await asyncio.sleep(0.01)
        writer.close()
        server.close()
        await server.wait_closed()

    asyncio.run(main())
    assert nodelay and nodelay[0] != 0


def test_serve_says_what_the_demo_does_and_stops_on_ctrl_c_without_a_traceback(tmp_path):
    """The terminal of ``dogbo serve``: one line for the demo study, its grid's progress and its first proposal;
    a 3-D view opened and closed and Ctrl-C (SIGINT to the whole process group, workers included, as a terminal
    sends it) print no traceback."""
    import os
    import signal
    import time

    srv = start_server(tmp_path / "data", workers=1, demo=True, extra_env={"DOGBO_DEMO_GRID_SIZE": "32"},
                       timeout=180)
    log = tmp_path / f"server-{srv.port}.log"
    try:
        deadline = time.monotonic() + 300
        while "first proposal ready" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.5)
        text = log.read_text()
        assert re.search(r"demo study \d+ created .*building its 32-point grid", text), text
        assert re.search(r"grid \d+ complete", text) and "first proposal ready: trial 1 of study" in text, text
        headers = {"Authorization": f"Bearer {srv.token}"}
        study = httpx.get(f"{srv.url}/api/v1/studies", headers=headers, timeout=10).json()[0]
        trial = httpx.get(f"{srv.url}/api/v1/studies/{study['id']}/trials", headers=headers,
                          timeout=10).json()["items"][0]
        for _ in range(240):  # its preview, to open in the view
            if trial["preview_status"] == "done":
                break
            time.sleep(0.5)
            trial = httpx.get(f"{srv.url}/api/v1/trials/{trial['id']}", headers=headers, timeout=10).json()

        async def open_and_close_the_view() -> None:
            async with connect(f"ws://127.0.0.1:{srv.port}/viewer/trials/{trial['id']}/preview",
                               subprotocols=[f"viser-v{viser.__version__}"], additional_headers=headers,
                               open_timeout=30) as ws:
                await asyncio.wait_for(ws.recv(), timeout=30)

        asyncio.run(open_and_close_the_view())
        # Where 'dogbo login-url' finds the running server's address: kept while it runs, removed when it stops.
        address = tmp_path / "data" / "server.json"
        assert json.loads(address.read_text())["url"] == srv.url
        time.sleep(1.0)
        os.killpg(srv.proc.pid, signal.SIGINT)
        srv.proc.wait(30)
    finally:
        srv.stop()
    text = log.read_text()
    assert "DoG-BO stopped" in text and not address.exists()
    assert "Traceback" not in text, text
    assert "viser" not in text.lower(), text  # its banner with a loopback address nobody should open
    # A restart leaves one live stand-in robot token, and the demo's setup token is revoked once the study exists.
    again = start_server(tmp_path / "data", workers=1, demo=True, extra_env={"DOGBO_DEMO_GRID_SIZE": "32"},
                         timeout=180)
    again.stop()
    import sqlite3

    with sqlite3.connect(tmp_path / "data" / "dogbo.sqlite") as con:
        rows = con.execute("SELECT name, revoked FROM api_tokens WHERE name IN ('stand-in robot', 'demo setup') "
                           "ORDER BY id").fetchall()
    assert rows == [("stand-in robot", 1), ("demo setup", 1), ("stand-in robot", 0)], rows
