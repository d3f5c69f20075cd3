"""Convert SB3 policy zips into safetensors weights + JSON metadata (docs/policies.md).

Without arguments: every ``<stem>.zip`` of the checkout's ``python/snake/policies`` whose
stem is a shipped policy (:data:`snake.control.registry.POLICY_NAMES`) becomes
``<stem>.safetensors`` with its ``<stem>.json`` updated (``network``, ``files``,
``converted_from``), and the zip is removed (the package ships no pickles). These zips are
part of the repository, trusted like its code.

With paths: each zip is converted next to itself (or to ``--out STEM`` for one zip); a zip
outside a run directory needs ``--trust`` (converting unpickles it once).

Usage::

    python tools/convert_policies.py                     # the package's policies
    python tools/convert_policies.py runs/c1/checkpoints/ckpt_000000409600.zip --out my_c1
    python tools/convert_policies.py --trust downloaded_policy.zip
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from snake.control.registry import POLICY_NAMES
from snake.learning.policy_file import UntrustedPolicyError
from snake.training.ship import convert_policy

log = logging.getLogger("convert_policies")

#: The package's policy folder in this checkout.
PACKAGE_POLICIES = Path(__file__).resolve().parents[1] / "python" / "snake" / "policies"


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("zips", nargs="*", type=Path, help="zips to convert (default: the package's)")
    p.add_argument("--out", type=Path, default=None,
                   help="output path without suffix (one zip only)")
    p.add_argument("--trust", action="store_true",
                   help="convert zips outside a run directory (they are unpickled)")
    p.add_argument("--keep-zip", action="store_true",
                   help="keep the package's zips after converting them")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.out is not None and len(args.zips) != 1:
        p.error("--out needs exactly one zip")
    try:
        if args.zips:
            for z in args.zips:
                convert_policy(z, args.out, trust=args.trust)
            return 0
        stems = set(POLICY_NAMES.values())
        found = sorted(z for z in PACKAGE_POLICIES.glob("*.zip") if z.stem in stems)
        if not found:
            log.info("no policy zips in %s: nothing to convert", PACKAGE_POLICIES)
        for z in found:
            convert_policy(z, trust=True, remove_zip=not args.keep_zip)
    except (UntrustedPolicyError, ValueError, FileNotFoundError) as err:
        log.error("error: %s", err)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
