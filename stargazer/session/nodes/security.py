"""Who may talk to whom: the nodes' certificates, Zenoh TLS with mutual authentication, access rules.

``stargazer security init DIR`` makes a small certificate authority and one certificate per node
role; ``stargazer node ROLE --secure DIR`` then runs that node over Zenoh TLS (``tls/`` endpoints),
where both ends of every link show a certificate of that CA, and Zenoh's own access control lets
each identity (the certificate's common name = the role) put and subscribe only to its own topics
(:data:`FLOWS`, from ``NODES.md``)::

    from stargazer.session.nodes import security
    security.init("certs")                        # certs/ca.pem, certs/ca.key, certs/robot.pem, certs/robot.key, ...
    cred = security.load("certs", "robot")        # checks the files: the role's CN, signed by certs/ca.pem
    settings = security.zenoh_settings(cred, prefix="stargazer/lab1")   # {config path: JSON value}
    security.check_endpoints(["tcp/0.0.0.0:7447"], secure=False, insecure=False)  # raises UserError

``acl(prefix)`` is the access-control section every secured node loads: the default is *deny*;
``plan`` may be put only by ``director``, ``control`` only by ``monitor``, ``instructor`` and
``clock`` only by ``sensors``, and a message is delivered (egress) only to the roles that consume it.
Keep ``ca.key`` off the nodes' machines: whoever holds it can make any identity.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

from ...errors import UserError

ROLES = ("sensors", "director", "robot", "monitor")

#: topic -> (roles that put it, roles that subscribe to it); the access rules follow this table
FLOWS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "instructor": (("sensors",), ("director", "monitor")),
    "clock": (("sensors",), ("director",)),
    "cues": (("director",), ("monitor", "robot")),
    "tick": (("director",), ("monitor",)),
    "shot": (("director",), ("monitor",)),
    "tree": (("director",), ("monitor",)),
    "event": (("director",), ("monitor",)),
    "plan": (("director",), ("robot", "monitor")),
    "robot/state": (("robot",), ("director", "monitor")),
    "control": (("monitor",), ("director",)),
    "sensing": (("sensors",), ("monitor",)),
    "heartbeat": (ROLES, ROLES),
}


# ---------------------------------------------------------------------------------------- certificates
def _name(cn: str):
    from cryptography.x509.oid import NameOID
    from cryptography import x509

    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "Stargazer"),
                      x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _write_key(path: Path, key) -> None:
    from cryptography.hazmat.primitives import serialization

    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _san(hosts) -> list:
    from cryptography import x509

    out = []
    for h in hosts:
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            out.append(x509.DNSName(h))
    return out


def _certificate(cn: str, key, issuer: tuple | None, *, days: int, ca: bool = False, hosts: tuple[str, ...] = ()):
    """An X.509 certificate for ``key`` named ``cn``, signed by ``issuer`` = (name, key) or self-signed."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.x509.oid import ExtendedKeyUsageOID

    now = datetime.datetime.now(datetime.timezone.utc) - datetime.timedelta(minutes=5)
    name = _name(cn)
    issuer_name, issuer_key = issuer or (name, key)
    b = (x509.CertificateBuilder().subject_name(name).issuer_name(issuer_name).public_key(key.public_key())
         .serial_number(x509.random_serial_number()).not_valid_before(now)
         .not_valid_after(now + datetime.timedelta(days=days))
         .add_extension(x509.BasicConstraints(ca=ca, path_length=0 if ca else None), critical=True))
    if ca:
        b = (b.add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False, key_encipherment=False,
                                           data_encipherment=False, key_agreement=False, key_cert_sign=True,
                                           crl_sign=True, encipher_only=False, decipher_only=False), critical=True)
             .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False))
    else:
        b = (b.add_extension(x509.SubjectAlternativeName(_san((cn, "localhost", "127.0.0.1", "::1", *hosts))),
                             critical=False)
             .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                            critical=False))
        if issuer is not None:
            b = b.add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(issuer_key.public_key()),
                                critical=False)
    return b.sign(issuer_key, hashes.SHA256())


def init(directory: str | Path, *, hosts: tuple[str, ...] = (), days: int = 3650, force: bool = False,
         roles: tuple[str, ...] = ROLES) -> list[Path]:
    """Write a CA (``ca.pem``, ``ca.key``) and ``ROLE.pem`` / ``ROLE.key`` per role; the paths written.

    Keys are ECDSA P-256, private keys mode 0600.  ``hosts`` (names or IP addresses of the
    machines) go into every node certificate's subjectAltName beside ``localhost``/``127.0.0.1``.
    An existing ``ca.pem`` is an error unless ``force`` (new certificates invalidate the old).
    """
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.hazmat.primitives.serialization import Encoding

    d = Path(directory)
    if (d / "ca.pem").exists() and not force:
        raise UserError(f"{d / 'ca.pem'}: a CA is already there (use --force to replace it and every certificate)")
    d.mkdir(parents=True, exist_ok=True)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = _certificate("Stargazer CA", ca_key, None, days=days, ca=True)
    (d / "ca.pem").write_bytes(ca.public_bytes(Encoding.PEM))
    _write_key(d / "ca.key", ca_key)
    written = [d / "ca.pem", d / "ca.key"]
    for role in roles:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = _certificate(role, key, (ca.subject, ca_key), days=days, hosts=hosts)
        (d / f"{role}.pem").write_bytes(cert.public_bytes(Encoding.PEM))
        _write_key(d / f"{role}.key", key)
        written += [d / f"{role}.pem", d / f"{role}.key"]
    return written


def self_signed(directory: str | Path, name: str = "stargazer-monitor", hosts: tuple[str, ...] = (),
                days: int = 30) -> tuple[Path, Path]:
    """A self-signed certificate and key (``name.pem``, ``name.key`` in ``directory``), e.g. for the web monitor."""
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.hazmat.primitives.serialization import Encoding

    d = Path(directory)
    key = ec.generate_private_key(ec.SECP256R1())
    cert = _certificate(name, key, None, days=days, hosts=hosts)
    (d / f"{name}.pem").write_bytes(cert.public_bytes(Encoding.PEM))
    _write_key(d / f"{name}.key", key)
    return d / f"{name}.pem", d / f"{name}.key"


@dataclass(frozen=True)
class Credentials:
    """One node's identity: its role, certificate and key, and the CA that signed every node's."""

    role: str
    ca: Path
    cert: Path
    key: Path


def load(directory: str | Path, role: str) -> Credentials:
    """The checked credentials of ``role`` in ``directory`` (from ``init``); a ``UserError`` says what is wrong."""
    from cryptography import x509
    from cryptography.hazmat.primitives.serialization import load_pem_private_key
    from cryptography.x509.oid import NameOID

    d = Path(directory)
    if role not in ROLES:
        raise UserError(f"unknown node role {role!r}; one of {', '.join(ROLES)}")
    cred = Credentials(role, d / "ca.pem", d / f"{role}.pem", d / f"{role}.key")
    for p in (cred.ca, cred.cert, cred.key):
        if not p.is_file():
            raise UserError(f"{p}: missing (make the certificates with: stargazer security init {d})")
    try:
        ca = x509.load_pem_x509_certificate(cred.ca.read_bytes())
        cert = x509.load_pem_x509_certificate(cred.cert.read_bytes())
        key = load_pem_private_key(cred.key.read_bytes(), password=None)
    except ValueError as err:
        raise UserError(f"{d}: not a PEM certificate / key: {err}") from None
    cns = [a.value for a in cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)]
    if cns != [role]:
        raise UserError(f"{cred.cert}: its common name is {cns}, not the role '{role}'")
    try:
        cert.verify_directly_issued_by(ca)
    except Exception:
        raise UserError(f"{cred.cert}: not signed by {cred.ca}") from None
    if key.public_key().public_numbers() != cert.public_key().public_numbers():
        raise UserError(f"{cred.key}: not the key of {cred.cert}")
    now = datetime.datetime.now(datetime.timezone.utc)
    if not cert.not_valid_before_utc <= now <= cert.not_valid_after_utc:
        raise UserError(f"{cred.cert}: valid only {cert.not_valid_before_utc:%Y-%m-%d} .. {cert.not_valid_after_utc:%Y-%m-%d}")
    return cred


# ---------------------------------------------------------------------------------------- Zenoh config
def acl(prefix: str) -> dict:
    """Zenoh's ``access_control`` section for the take under ``prefix`` (default deny; :data:`FLOWS`)."""
    prefix = prefix.rstrip("/")
    rules, policies = [], []
    for topic, (producers, consumers) in FLOWS.items():
        rid = topic.replace("/", "_")
        key = [f"{prefix}/{topic}"]
        # put: accepted from its producers (ingress), delivered to its consumers (egress);
        # subscriptions: accepted from its consumers, forwarded toward its producers
        for name, msgs, flow, subjects in ((f"put_{rid}_in", ["put"], "ingress", producers),
                                           (f"put_{rid}_out", ["put"], "egress", consumers),
                                           (f"sub_{rid}_in", ["declare_subscriber"], "ingress", consumers),
                                           (f"sub_{rid}_out", ["declare_subscriber"], "egress", producers)):
            rules.append({"id": name, "messages": msgs, "flows": [flow], "permission": "allow", "key_exprs": key})
            policies.append({"rules": [name], "subjects": list(subjects)})
    subjects = [{"id": r, "cert_common_names": [r]} for r in ROLES]
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def zenoh_settings(cred: Credentials | None, prefix: str) -> dict[str, object]:
    """``{config path: value}`` to insert (as JSON) into a ``zenoh.Config``: TLS with mTLS and the ACL.

    ``cred=None`` gives no settings (a plain session).  The peer's name is not checked against its
    address (``verify_name_on_connect`` false): every node shows a certificate of the take's own
    CA, and what an identity may do is decided by its common name in :func:`acl`.
    """
    if cred is None:
        return {}
    tls = {"root_ca_certificate": str(cred.ca), "listen_private_key": str(cred.key),
           "listen_certificate": str(cred.cert), "connect_private_key": str(cred.key),
           "connect_certificate": str(cred.cert), "enable_mtls": True, "verify_name_on_connect": False}
    return {"transport/link/tls": tls, "access_control": acl(prefix)}


# ---------------------------------------------------------------------------------------- endpoints
SECURE_PROTOCOLS = ("tls", "quic")


def is_loopback(endpoint: str) -> bool:
    """True when a Zenoh endpoint (``tcp/127.0.0.1:7447``, ``tls/localhost:7447``) stays on this machine."""
    from ..monitor.server import is_loopback_host

    proto, _, rest = endpoint.partition("/")
    if proto.startswith("unixsock"):
        return True
    return is_loopback_host(rest.split("#", 1)[0].rsplit(":", 1)[0])


def default_listen(connect: list[str], secure: bool) -> list[str]:
    """Where a node that was given only ``connect`` endpoints listens for its other peers.

    Zenoh peers learn each other's locators from the peer they connect to and then connect
    directly: a random port on loopback when every ``connect`` is on loopback, else on every
    interface; ``tls/`` when secured.
    """
    proto = "tls" if secure else "tcp"
    host = "127.0.0.1" if all(is_loopback(e) for e in connect) else "[::]"
    return [f"{proto}/{host}:0"]


def check_endpoints(endpoints: list[str], *, secure: bool, insecure: bool, scouting: bool = False) -> list[str]:
    """Refuse what would expose a node; the warnings to print when ``insecure`` lets it through.

    Secured: every endpoint must be ``tls/`` (or ``quic/``), and multicast scouting is refused.
    Plain: loopback only, unless ``insecure``.
    """
    if secure:
        plain = [e for e in endpoints if e.partition("/")[0] not in SECURE_PROTOCOLS]
        if plain:
            raise UserError(f"--secure: {', '.join(plain)} is not encrypted; use tls/HOST:PORT")
        if scouting:
            raise UserError("--secure: multicast scouting is not authenticated; give --connect / --listen endpoints")
        return []
    exposed = [e for e in endpoints if not is_loopback(e)] + (["multicast scouting"] if scouting else [])
    if not exposed:
        return []
    if not insecure:
        raise UserError(f"{', '.join(exposed)} leaves this machine without authentication or encryption: anyone on "
                        f"the network could move the robot. Use --secure DIR (stargazer security init DIR), "
                        f"or --insecure on a network you trust")
    return [f"WARNING: --insecure: {', '.join(exposed)} is plain Zenoh: any machine that reaches it can publish "
            f"plans and controls and read the take"]
