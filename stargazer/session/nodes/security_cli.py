"""``stargazer security init DIR``: a small CA and one certificate per node role, for ``stargazer node --secure DIR``.

::

    stargazer security init certs --host 192.168.1.20 --host workstation.local
    # copy certs/ca.pem + certs/ROLE.pem + certs/ROLE.key to the machine that runs ROLE; keep certs/ca.key offline
    stargazer node robot --secure certs --listen tls/0.0.0.0:7447
    stargazer security show certs      # who is who, valid until when
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    i = sub.add_parser("init", help="create DIR/ca.pem, ca.key and ROLE.pem / ROLE.key for sensors, director, robot, monitor")
    i.add_argument("dir", metavar="DIR")
    i.add_argument("--host", action="append", default=[], metavar="NAME",
                   help="a machine's name or IP address to put in the certificates (repeatable; localhost always)")
    i.add_argument("--days", type=int, default=3650, help="validity in days (default 3650)")
    i.add_argument("--force", action="store_true", help="replace an existing CA and every certificate in DIR")
    s = sub.add_parser("show", help="check DIR's certificates and print each role's identity and validity")
    s.add_argument("dir", metavar="DIR")


def run(args) -> int:
    from cryptography import x509

    from . import security

    if args.action == "init":
        if args.days < 1:
            print("stargazer security: --days must be at least 1", file=sys.stderr)
            return 2
        written = security.init(args.dir, hosts=tuple(args.host), days=args.days, force=args.force)
        print(f"security: wrote {len(written)} files to {args.dir} (a CA and {len(security.ROLES)} node certificates)")
        print("  every node machine needs ca.pem and its own ROLE.pem + ROLE.key; keep ca.key off the node machines")
        print(f"  then: stargazer node ROLE --secure {args.dir} --listen/--connect tls/HOST:PORT")
        return 0
    for role in security.ROLES:
        cred = security.load(args.dir, role)
        cert = x509.load_pem_x509_certificate(cred.cert.read_bytes())
        print(f"{role:9s} {cred.cert}  valid until {cert.not_valid_after_utc:%Y-%m-%d}")
    return 0
