"""Where ``dogbo serve`` listens and the addresses it prints: this machine only by default; the lab network
(``--lan``: every interface, links with this machine's LAN address, so a tablet at the robot can open them);
https when a certificate is given."""

from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

EVERY_INTERFACE = ("0.0.0.0", "::")


@dataclass(frozen=True)
class ServePlan:
    host: str  # the bind address
    base_url: str  # what browsers open: the links printed start with it
    local_url: str  # this machine's own way in (the demo's stand-in robot)
    warnings: list[str] = field(default_factory=list)


def lan_address() -> str:
    """This machine's address on the network its default route leaves by (no packet is sent: a UDP socket
    only picks its source address when it connects); the host name when it has no route."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: never answered, only routed
            return s.getsockname()[0]
        except OSError:
            return socket.gethostname()


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def serve_plan(host: str | None, port: int, lan: bool, public_url: str | None, certfile: str | None,
               keyfile: str | None) -> ServePlan:
    """The plan for these options, or a ValueError that says which to fix."""
    if lan and host is not None and host not in EVERY_INTERFACE:
        raise ValueError(f"--lan listens on every interface; leave out --host {host} (or drop --lan to bind it)")
    if (certfile is None) != (keyfile is None):
        raise ValueError("TLS needs both --certfile and --keyfile (e.g. node.pem and node-key.pem of "
                         "'dogbo tls-certs --host <this machine's LAN address>')")
    for path in (certfile, keyfile):
        if path is not None and not Path(path).is_file():
            raise ValueError(f"{path} is not a file")
    if public_url is not None:
        parts = urlsplit(public_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"--public-url must look like https://host:port, got {public_url!r}")
    bind = "0.0.0.0" if lan else (host or "127.0.0.1")
    scheme = "https" if certfile else "http"
    shown = lan_address() if bind in EVERY_INTERFACE else bind
    base_url = (public_url or f"{scheme}://{_url_host(shown)}:{port}").rstrip("/")
    local_host = "127.0.0.1" if bind in EVERY_INTERFACE or _is_loopback(bind) else bind
    warnings = []
    if not _is_loopback(bind):
        warnings.append(f"listening on {bind}:{port}: every machine that reaches it reaches the API (each request "
                        "still needs a token or a browser sign-in)")
        if not certfile:
            warnings.append("without --certfile/--keyfile, tokens and sign-in cookies cross the network "
                            "unencrypted; on a shared network give a certificate ('dogbo tls-certs')")
    return ServePlan(host=bind, base_url=base_url, local_url=f"{scheme}://{_url_host(local_host)}:{port}",
                     warnings=warnings)
