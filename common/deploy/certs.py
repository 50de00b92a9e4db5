"""Certificates for a multi-host run: one certificate authority, and a key and certificate for every role
of every host, signed by it (the `cryptography` package makes them; zenoh's TLS links check them).

The certificate's common name is the identity the router's access control sees (`learner`,
`collector@worker-1`, `monitor`; see zenzero.deploy.identities and zenzero.deploy.security). The router's
certificate also names the head's address, which the services check when they connect. Keys are ECDSA
P-256, written 0600.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from zenzero.deploy.identities import (
    CA_CERT,
    HEAD_SERVICES,
    ROUTER,
    Credentials,
    collector_identity,
    monitor_identity,
)

CA_KEY = "ca.key"
VALID_DAYS = 825


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, "zenzero")])


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _load_or_make_ca(directory: Path) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    """Returns the CA in `directory`, made first if it has none (so that new hosts join an existing CA)."""
    cert_path, key_path = directory / CA_CERT, directory / CA_KEY
    if cert_path.is_file() and key_path.is_file():
        cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
        key = serialization.load_pem_private_key(key_path.read_bytes(), password=None)
        return cert, key
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.timezone.utc)
    cert = (x509.CertificateBuilder().subject_name(_name("zenzero CA")).issuer_name(_name("zenzero CA"))
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(now + datetime.timedelta(days=3650))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                         content_commitment=False, key_encipherment=False, data_encipherment=False,
                                         key_agreement=False, encipher_only=False, decipher_only=False),
                           critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .sign(key, hashes.SHA256()))
    directory.mkdir(parents=True, exist_ok=True)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    _write_key(key_path, key)
    return cert, key


def _subject_alt_names(names: list[str]) -> x509.SubjectAlternativeName:
    out: list[x509.GeneralName] = []
    for name in names:
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(name)))
        except ValueError:
            out.append(x509.DNSName(name))
    return x509.SubjectAlternativeName(out)


def issue(ca: tuple[x509.Certificate, ec.EllipticCurvePrivateKey], directory: Path, role: str, common_name: str,
          addresses: list[str] = ()) -> Credentials:
    """Writes `<role>.pem` and `<role>.key` in `directory`, and the CA's certificate beside them: a certificate
    for `common_name` (client and server use), naming `addresses` (the router's: the names hosts connect to)."""
    ca_cert, ca_key = ca
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.timezone.utc)
    # a name in the SAN is required by TLS clients; a role that is never a server gets its common name there
    builder = (x509.CertificateBuilder().subject_name(_name(common_name)).issuer_name(ca_cert.subject)
               .public_key(key.public_key()).serial_number(x509.random_serial_number())
               .not_valid_before(now - datetime.timedelta(minutes=5))
               .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
               .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
               .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                     ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
               .add_extension(_subject_alt_names(list(addresses) or [common_name.replace("@", ".")]),
                              critical=False)
               .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()),
                              critical=False))
    cert = builder.sign(ca_key, hashes.SHA256())
    directory.mkdir(parents=True, exist_ok=True)
    (directory / CA_CERT).write_bytes(ca_cert.public_bytes(serialization.Encoding.PEM))
    (directory / f"{role}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    _write_key(directory / f"{role}.key", key)
    return Credentials.of(directory, role)


def common_name(path: str | Path) -> str:
    """Returns the common name of the certificate in a PEM file."""
    cert = x509.load_pem_x509_certificate(Path(path).read_bytes())
    return cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value


def make_for_hosts(hosts) -> list[Path]:
    """Makes (or reuses) the CA in `<certs>/ca/` and writes every host's credentials in `<certs>/<host>/`: on
    the head the router's (naming the head's address) and each head service's; on each worker its collectors';
    one directory per monitor. Returns the directories to copy, one per host (never `ca/`: its key signs)."""
    ca = _load_or_make_ca(hosts.certs / "ca")
    head = hosts.certs_of(hosts.head)
    issue(ca, head, ROUTER, ROUTER, [hosts.address])
    for service in HEAD_SERVICES:
        issue(ca, head, service, service)
    if hosts.head_collectors:
        issue(ca, head, "collector", collector_identity(hosts.head))
    out = [head]
    for worker in hosts.workers:
        out.append(issue(ca, hosts.certs_of(worker.name), "collector", collector_identity(worker.name)).ca.parent)
    for name in hosts.monitors:
        out.append(issue(ca, hosts.certs_of(name), "monitor", monitor_identity(name)).ca.parent)
    return out
