"""``--backend`` and ``--address``: where ``evaluate`` and ``generate_data`` run their episodes."""

from __future__ import annotations

import argparse
from urllib.parse import urlsplit

from hri_demo.cli.errors import fail
from hri_demo.harness.batch import MapJobs, process_map
from hri_demo.harness.ray_backend import RAY_EXTRA, RayMissingError, RayStartError, ray_map
from hri_demo.tasks.loader import quote

BACKENDS = ("process", "ray")


def add_backend_flags(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "--backend",
        choices=BACKENDS,
        default="process",
        help="process (default): --workers worker processes on this machine; ray: Ray tasks of"
        " one CPU each, on a local Ray of --workers CPUs or on the cluster at --address"
        f" ({RAY_EXTRA})",
    )
    ap.add_argument(
        "--address",
        metavar="ADDR",
        help="with --backend ray: an existing Ray cluster (auto, HOST:PORT or ray://HOST:10001)"
        " instead of a local Ray started for the command",
    )


def map_jobs_or_fail(args: argparse.Namespace, threads: int) -> MapJobs:
    """The :data:`MapJobs` of ``--backend``/``--address``/``--workers``, or a one-line error."""
    if args.address is not None and args.backend != "ray":
        fail("--address: only with --backend ray")
    if args.backend == "process":
        return process_map(args.workers, threads)
    if args.address is not None:
        check_address(args.address)
    try:  # before any folder, file or progress bar: ray_map probes a cluster's address
        return ray_map(args.address, args.workers, threads)
    except (RayMissingError, RayStartError) as err:
        fail(str(err))


def check_address(text: str) -> None:
    """A one-line error unless ``text`` is a Ray address: auto, local, HOST:PORT or
    ray://HOST:PORT, an IPv6 host in brackets (read by :func:`urllib.parse.urlsplit`; whether
    anything answers there is probed next, by :func:`hri_demo.harness.ray_backend.ray_map`)."""
    if text in ("auto", "local"):
        return
    try:
        parts = urlsplit("//" + text.removeprefix("ray://"))
        port = parts.port  # ValueError: not a number, or out of range (and "[::1": unclosed)
        plain = not (parts.path or parts.query or parts.fragment or parts.username)
        good = plain and parts.hostname and port and not any(c.isspace() for c in text)
    except ValueError:
        good = False
    if not good:
        fail(f"--address: {quote(text)} is not auto, local, HOST:PORT or ray://HOST:PORT")
