"""Scale-out set-up: TLS for a scheduler beyond loopback, and the docker-compose file (no Docker engine
here, so it is parsed and checked, not run)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from dogbo.core.tls import check_scheduler_address
from dogbo.testing import free_port, start_server

ROOT = Path(__file__).resolve().parents[2]


def test_plain_tcp_beyond_loopback_is_refused(tmp_path):
    check_scheduler_address("tcp://127.0.0.1:8786", None)
    with pytest.raises(ValueError, match="must use TLS"):
        check_scheduler_address("tcp://10.1.2.3:8786", None)
    with pytest.raises(ValueError, match="give the certificates"):
        check_scheduler_address("tls://10.1.2.3:8786", None)
    check_scheduler_address("tls://10.1.2.3:8786", tmp_path)
    r = subprocess.run([sys.executable, "-m", "dogbo.cli", "worker", "--scheduler", "tcp://192.0.2.1:8786"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "must use TLS" in r.stderr


@pytest.mark.slow
def test_grid_over_a_tls_scheduler(tmp_path):
    certs = tmp_path / "certs"
    r = subprocess.run([sys.executable, "-m", "dogbo.cli", "tls-certs", "--out", str(certs), "--host", "127.0.0.1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    port = free_port()
    address = f"tls://127.0.0.1:{port}"
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
         "--dashboard-address", ":0", "--tls-ca-file", str(certs / "ca.pem"), "--tls-cert", str(certs / "node.pem"),
         "--tls-key", str(certs / "node-key.pem")],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    env = {**os.environ, "DOGBO_TLS_DIR": str(certs)}
    worker = subprocess.Popen([sys.executable, "-m", "dogbo.cli", "worker", "--scheduler", address, "--nworkers", "1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True)
    try:
        srv = start_server(tmp_path / "data", chunk_size=10,
                           extra_env={"DOGBO_SCHEDULER": address, "DOGBO_TLS_DIR": str(certs)})
        try:
            with srv.client() as api:
                grid = api.create_grid({"space": "raibert5d", "size": 20, "seconds": 1.0})
                assert api.wait_for_grid(grid.id, timeout=300).status == "complete"
                assert len(api.jobs()["workers"]) == 1
        finally:
            srv.stop()
    finally:
        for p in (worker, scheduler):
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=20)


def test_compose_has_server_scheduler_and_scalable_workers():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = compose["services"]
    assert set(services) == {"server", "scheduler", "worker"}
    scheduler_cmd = " ".join(services["scheduler"]["command"])
    assert "dask_scheduler" in scheduler_cmd and "--port 8786" in scheduler_cmd
    worker_cmd = services["worker"]["command"]
    assert worker_cmd[:2] == ["dogbo", "worker"] and "tcp://scheduler:8786" in worker_cmd
    assert services["worker"]["deploy"]["replicas"] >= 1
    assert "ports" not in services["worker"] and "ports" not in services["scheduler"]  # never published
    server = services["server"]
    assert server["command"][:2] == ["dogbo", "serve"] and "tcp://scheduler:8786" in server["command"]
    assert all(p.startswith("127.0.0.1:") for p in server["ports"])  # the API only on the host's loopback
    assert any(v.endswith(":/data") for v in server["volumes"])
    # Every command the compose file runs exists in the CLI.
    from dogbo.cli.main import app

    commands = {c.name or c.callback.__name__ for c in app.registered_commands}
    assert {"serve", "worker"} <= commands
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "pip install" in dockerfile and "COPY migrations" in dockerfile
