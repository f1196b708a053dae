"""TLS for the Dask scheduler: a Dask scheduler runs whatever its clients send, so once it listens
beyond 127.0.0.1 every connection must be mutually authenticated. ``make_certificates`` writes a private
CA and one node certificate (server, workers and scheduler share it), valid for the given host names."""

from __future__ import annotations

import datetime as dt
import ipaddress
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

CA_FILE, CERT_FILE, KEY_FILE = "ca.pem", "node.pem", "node-key.pem"
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def _name(common: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common)])


def make_certificates(out: Path, hosts: list[str], days: int = 825) -> None:
    out.mkdir(parents=True, exist_ok=True)
    now = dt.datetime.now(dt.UTC)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder().subject_name(_name("dogbo CA")).issuer_name(_name("dogbo CA"))
          .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
          .not_valid_before(now).not_valid_after(now + dt.timedelta(days=days))
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .sign(ca_key, hashes.SHA256()))
    key = ec.generate_private_key(ec.SECP256R1())
    names: list[x509.GeneralName] = []
    for h in dict.fromkeys([*hosts, *LOOPBACK]):
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            names.append(x509.DNSName(h))
    cert = (x509.CertificateBuilder().subject_name(_name("dogbo node")).issuer_name(ca.subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now).not_valid_after(now + dt.timedelta(days=days))
            .add_extension(x509.SubjectAlternativeName(names), critical=False)
            .sign(ca_key, hashes.SHA256()))
    (out / CA_FILE).write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    (out / CERT_FILE).write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    key_path = out / KEY_FILE
    key_path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                           serialization.NoEncryption()))
    key_path.chmod(0o600)


def security(tls_dir: Path):  # type: ignore[no-untyped-def]
    """distributed's Security for a node holding the certificates in ``tls_dir``."""
    from distributed.security import Security

    files = [tls_dir / f for f in (CA_FILE, CERT_FILE, KEY_FILE)]
    missing = [str(f) for f in files if not f.exists()]
    if missing:
        raise FileNotFoundError(f"TLS files missing: {', '.join(missing)} (create them with 'dogbo tls-certs')")
    ca, cert, key = map(str, files)
    return Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, tls_scheduler_cert=cert,
                    tls_scheduler_key=key, tls_worker_cert=cert, tls_worker_key=key, require_encryption=True)


def check_scheduler_address(address: str, tls_dir: Path | None) -> None:
    """Refuse a plain-TCP scheduler beyond loopback: it would run code for anyone who can reach it."""
    from urllib.parse import urlparse

    parsed = urlparse(address)
    if parsed.scheme == "tls":
        if tls_dir is None:
            raise ValueError(f"{address} is a TLS scheduler: give the certificates (--tls-dir or DOGBO_TLS_DIR)")
        return
    if parsed.scheme != "tcp":
        raise ValueError(f"scheduler address must be tcp://host:port or tls://host:port, got {address!r}")
    if parsed.hostname not in LOOPBACK and tls_dir is None:
        raise ValueError(f"refusing plain TCP to {address}: a scheduler beyond 127.0.0.1 must use TLS "
                         "(tls://..., certificates from 'dogbo tls-certs'); inside a private network such as "
                         "docker compose's, set DOGBO_ALLOW_PLAIN_SCHEDULER=1")
