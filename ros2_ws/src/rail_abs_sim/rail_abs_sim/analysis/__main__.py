"""``python -m rail_abs_sim.analysis report BAG ...`` or ``... compare BAG_A BAG_B ...``."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from .cli import EXIT_BAD_INPUT, compare_main, report_main

COMMANDS = {"report": report_main, "compare": compare_main}


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] not in COMMANDS:
        print("usage: python -m rail_abs_sim.analysis {report,compare} ...", file=sys.stderr)
        return EXIT_BAD_INPUT if not args or args[0] not in {"-h", "--help"} else 0
    return COMMANDS[args[0]](args[1:])


if __name__ == "__main__":
    sys.exit(main())
