"""The ``pinleg`` command line: ``reproduce``, ``solve``, ``animate``.

Errors are one line on stderr and a non-zero exit status, never a traceback. Degrees at this edge only.
"""

from __future__ import annotations

import argparse
import sys

from .errors import PinlegError


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line on stderr (exit 2)."""

    def error(self, message):
        self.exit(2, f"pinleg {self.prog.split()[-1]}: error: {message}\n" if " " in self.prog
                  else f"pinleg: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pinleg", description="Human lower-limb inverse kinematics on Pinocchio and URDF.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    _add_reproduce(sub)
    _add_solve(sub)
    _add_animate(sub)
    return parser


# ---- reproduce (owned by the reproduce engineer) ------------------------------------------------------------
def _add_reproduce(sub):
    p = sub.add_parser("reproduce", help="run every method on the paper trajectory: table, figures, joint files")
    p.set_defaults(func=_not_yet)


# ---- solve (owned by the reproduce engineer) ----------------------------------------------------------------
def _add_solve(sub):
    p = sub.add_parser("solve", help="solve one target; answer as JSON")
    p.set_defaults(func=_not_yet)


# ---- animate (owned by the viewer engineer) -----------------------------------------------------------------
def _add_animate(sub):
    p = sub.add_parser("animate", help="replay a solved trajectory in meshcat (HTML file or live server)")
    p.set_defaults(func=_not_yet)


def _not_yet(args):
    raise PinlegError(f"'{args.command}' is not available yet")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PinlegError as exc:
        print(f"pinleg {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"pinleg {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"pinleg {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
