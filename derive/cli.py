"""Command line: parses arguments and calls the library; every DeriveError becomes one line and an exit code."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import DeriveError

__all__ = ["main"]

EXIT_CODES = """exit codes:
  0  success
  1  other derive error
  2  bad parameter file (the message names the file, the key and the rule)
  3  the model cannot be analysed as asked (rigid-body mode, resonance)
  4  rendering failed (template, figure, TeX, notebook)
  5  the output location cannot be written
"""


def _model(path: str | None):
    from .model import load, preset

    return preset("paper") if path in (None, "paper") else load(path)


def _analyze(args: argparse.Namespace) -> int:
    from .analysis import analyze, to_json
    from .summary import summary

    a = analyze(_model(args.params))
    sys.stdout.write(to_json(a) if args.json else summary(a))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="derive", description="From the parameters of a vibration isolator to a checked engineering analysis.",
        epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"derive {__version__}")
    p.add_argument("--debug", action="store_true", help="show a traceback on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    params_help = "TOML parameter file (default: the paper's parameter set)"

    a = sub.add_parser("analyze", help="derive everything and print a summary or JSON", epilog=EXIT_CODES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("params", nargs="?", help=params_help)
    a.add_argument("--json", action="store_true", help="print the results document (schema derive.results/1)")
    a.set_defaults(func=_analyze)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except DeriveError as exc:
        if args.debug:
            raise
        print(f"derive: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("derive: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
