"""Command line: parses arguments and calls the library; every DeriveError becomes one line and an exit code."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .errors import DeriveError, ParameterError

__all__ = ["main"]

EXIT_CODES = """exit codes:
  0  success
  1  other derive error
  2  bad parameter file (the message names the file, the key and the rule)
  3  the model cannot be analysed as asked (rigid-body mode, resonance)
  4  rendering failed (template, figure, TeX, notebook)
  5  the output location cannot be written
  70 internal error (a bug in derive; --debug shows the traceback)
  129, 130, 143  stopped by SIGHUP, Ctrl-C or SIGTERM (nothing half-written is left)
"""


def _model(path: str | None):
    from pathlib import Path

    from .core.model import PRESETS, load, preset

    if path is None:
        return preset("paper")
    if path in PRESETS and not Path(path).exists():  # a preset by name; a file of that name wins
        return preset(path)
    return load(path)


def _analyze(args: argparse.Namespace) -> int:
    from .core.analysis import analyze, to_json
    from .progress import Progress
    from .outputs.summary import summary

    a = analyze(_model(args.params), Progress())
    sys.stdout.write(to_json(a) if args.json else summary(a))
    return 0


def _report(args: argparse.Namespace) -> int:
    import time

    from .outputs.painter import Painter

    t0 = time.perf_counter()
    # forked before SymPy loads: the figure process imports matplotlib while this one derives
    with Painter().start() as painter:
        return _report_with(args, painter, t0)


def _report_with(args: argparse.Namespace, painter, t0: float) -> int:
    import shutil
    import time

    from .core.analysis import analyze
    from .guard import check_report_folder
    from .progress import Progress
    from .outputs.report import write_report

    model = _model(args.params)
    if args.title is not None:
        from .core.model import check_title

        check_title(args.title)

    if args.format is None:  # the default: the PDF too when TeX is there (asked explicitly, a missing TeX is an error)
        formats = ("md", "tex", "pdf") if shutil.which("latexmk") else ("md", "tex")
        if "pdf" not in formats:
            print("derive: latexmk not found: writing Markdown and LaTeX only (install TeX Live for the PDF)",
                  file=sys.stderr)
    else:
        formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    out = Path(args.out) if args.out else Path("reports") / model.name
    check_report_folder(out, force=args.force, params=model.source)  # before any work; again when publishing
    # stages are shown with -v, and on a terminal so that a long run shows progress
    log = (lambda msg: print(f"  {msg}", file=sys.stderr)) if args.verbose or sys.stderr.isatty() else None
    if args.verbose:
        print(f"derive: analysing {model.source}", file=sys.stderr)
    a = analyze(model, Progress())
    if log:
        log(f"SymPy loaded, model read and analysed: {time.perf_counter() - t0:.2f} s")
    files = write_report(a, out, formats, title=args.title, force=args.force, log=log, painter=painter)
    print(f"derive: wrote {len(files)} files to {out}/ ({', '.join(p.name for p in files if p.parent == out)})")
    if args.verbose:
        print(f"  total: {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return 0


def _check_paper(args: argparse.Namespace) -> int:
    import json

    from .audit.paper import report_data, table

    data = report_data()
    if args.json:
        sys.stdout.write(json.dumps(data, indent=2, allow_nan=False) + "\n")
    else:
        sys.stdout.write(table(data, "md" if args.markdown else "text"))
    return 0


def _notebook(args: argparse.Namespace) -> int:
    from .outputs.notebook import write_notebook

    model = _model(args.params)
    out = Path(args.out) if args.out else Path("reports") / model.name / f"{model.name}.ipynb"
    write_notebook(model, out, run=args.execute)
    print(f"derive: wrote {out}{' (executed)' if args.execute else ''}")
    return 0


class _Version(argparse.Action):
    """``--version``, looked up only when asked (reading the package metadata costs every command ~30 ms)."""

    def __call__(self, parser, namespace, values, option_string=None):
        from . import __version__

        print(f"derive {__version__}")
        parser.exit()


def _sweep(args: argparse.Namespace) -> int:
    from .outputs.painter import Painter

    # forked before SymPy loads: the figure process imports matplotlib while this one compiles and sweeps
    with Painter().start() as painter:
        return _sweep_with(args, painter)


def _sweep_with(args: argparse.Namespace, painter) -> int:
    import json
    import shutil
    from dataclasses import replace

    from .guard import check_sweep_folder
    from .outputs.sweep_report import write_sweep_report
    from .progress import rate_printer
    from .sweep.optimize import Goal
    from .sweep.pipeline import sweep
    from .sweep.spec import spec_from

    model = _model(args.params)
    table = json.loads(model.sweep) if model.sweep else None
    spec = spec_from(table, set(model.values()), source=model.source, vary=args.vary, method=args.method,
                     samples=args.samples, seed=args.seed, tolerances=args.tolerance,
                     has_scheduler=bool(args.scheduler), columns=args.columns)
    cores = os.cpu_count() or 1  # each worker is a process of 0.2-0.3 GB: more than the cores only wait
    if args.workers is not None and args.scheduler:
        raise ParameterError("--workers", "", "cannot be given with --scheduler (the scheduler's cluster has its "
                                              "own workers)")
    if args.workers is not None and not 1 <= args.workers <= cores:
        raise ParameterError("--workers", "", f"must be between 1 and {cores} (the cores of this machine; for more, "
                                              f"a cluster of your own: --scheduler ADDRESS), got {args.workers}")
    if args.format is None:
        formats = ("md", "tex", "pdf") if shutil.which("latexmk") else ("md", "tex")
    else:
        formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
        bad = [f for f in formats if f not in ("md", "tex", "pdf")]
        if bad:
            raise ParameterError("--format", "", f"unknown format {bad[0]!r} (allowed: md, tex, pdf)")
    goal = Goal.parse(args.minimize, args.maximize, args.subject_to)
    if goal is not None and spec.columns is not None:  # the ranking reads its metric and constraints
        spec = replace(spec, columns=tuple(dict.fromkeys([*spec.columns, goal.metric,
                                                          *(c[0] for c in goal.constraints)])))
    out = Path(args.out) if args.out else Path("sweeps") / model.name
    check_sweep_folder(out, force=args.force, params=model.source)  # before any work; again when writing
    try:
        done = sweep(model, spec, out, workers=args.workers, scheduler=args.scheduler,
                     progress=rate_printer(sys.stderr), goal=goal, force=args.force)
        if formats:
            write_sweep_report(model, spec, done.digest, out, done.result, formats, best=done.best, painter=painter)
    except (KeyboardInterrupt, SystemExit) as exc:  # Ctrl-C, SIGTERM (143), SIGHUP (129)
        print(f"derive: stopped; the finished chunks in {out}/designs.parquet are kept: run the same command to "
              "resume", file=sys.stderr)
        return 130 if isinstance(exc, KeyboardInterrupt) else int(exc.code or 1)
    res, best = done.result, done.best
    more = f", {res.resumed} of {res.chunks} chunks kept from before" if res.resumed else ""
    print(f"derive: {res.designs} designs in {res.seconds:.1f} s ({res.designs / max(res.seconds, 1e-9):.3g}/s"
          f"{more}; {res.checked} checked against derive.analyze) -> {out}/", file=sys.stderr)
    if best is not None:
        r = best["refined"]
        shown = ", ".join(f"{n} = {r[n]:.6g}" for n in best["names"])
        print(f"derive: best design: {shown}: {goal.metric} = {r[goal.metric]:.6g} (refined from the best sampled "
              f"{best['top'][0][goal.metric]:.6g}) -> {out}/best.toml (derive report {out}/best.toml)", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="derive", description="From the parameters of a vibration isolator to a checked engineering analysis.",
        epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    p.add_argument("--debug", action="store_true", help="show a traceback on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    params_help = "TOML parameter file, or a preset's name: paper, hydromount (default: paper)"

    def command(name: str, text: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, epilog=EXIT_CODES,
                              formatter_class=argparse.RawDescriptionHelpFormatter)

    a = command("analyze", "derive everything and print a summary or JSON")
    a.add_argument("params", nargs="?", help=params_help)
    a.add_argument("--json", action="store_true", help="print the results document (schema derive.results/1)")
    a.set_defaults(func=_analyze)

    r = command("report", "write the report (Markdown, LaTeX, PDF), results.json and figures")
    r.add_argument("params", nargs="?", help=params_help)
    r.add_argument("--out", help="output folder (default: reports/<name>)")
    r.add_argument("--format", default=None,
                   help="comma-separated: md, tex, pdf (default: md,tex and pdf when latexmk is installed)")
    r.add_argument("--title", help="report title (default: the parameter file's title)")
    r.add_argument("--force", action="store_true",
                   help="also replace a folder of derive's outputs that lost its .derive-report marker "
                        "(never one that holds anything else)")
    r.add_argument("-v", "--verbose", action="store_true", help="print how long each stage took")
    r.set_defaults(func=_report)

    c = command("check-paper", "reproduce every number the paper prints, or find its error")
    c.add_argument("--json", action="store_true", help="print the findings as JSON (schema derive.check-paper/1)")
    c.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    c.set_defaults(func=_check_paper)

    sw = command("sweep", "evaluate many designs: verdict maps, margins, sensitivities (Parquet + report)")
    sw.add_argument("params", nargs="?", help=params_help)
    sw.add_argument("--vary", action="append", default=[], metavar="NAME=LO:HI[:N][:log]",
                    help="a parameter to vary (repeat: the full grid), e.g. b=1e3:1e5:40:log")
    sw.add_argument("--method", help="grid (default), Latin hypercube or random")
    sw.add_argument("--samples", type=int, help="designs for --method lhs/random and --tolerance")
    sw.add_argument("--tolerance", action="append", default=[], metavar="NAME=PCT[:normal|uniform]",
                    help="Monte-Carlo scatter around the design point (normal: PCT is one standard deviation)")
    sw.add_argument("--seed", type=int, help="random seed (default 0: the same designs every run)")
    sw.add_argument("--out", help="output folder (default: sweeps/<name>); a sweep derive wrote there resumes")
    sw.add_argument("--force", action="store_true",
                    help="also take a folder of derive sweep's outputs that lost its sweep.json (its files are "
                         "replaced; never a folder that holds anything else)")
    sw.add_argument("--workers", type=int, help="start a local dask cluster of N worker processes")
    sw.add_argument("--scheduler", help="use an existing dask scheduler (ADDRESS, e.g. tcp://host:8786)")
    sw.add_argument("--columns", metavar="NAME,...",
                    help="metric columns to write besides the report's seven (stable, paper_W_margin, aperiodic, "
                         "criterion_11, criterion_ratio, W_min, peak_transmissibility); 'amplitudes' for every "
                         "amp_ column; default: all")
    sw.add_argument("--format", default=None, help="report formats: md, tex, pdf (default: md,tex and pdf with TeX)")
    sw.add_argument("--minimize", metavar="METRIC", help="the best designs by this metric (e.g. peak_transmissibility)")
    sw.add_argument("--maximize", metavar="METRIC", help="the best designs by this metric, largest first")
    sw.add_argument("--subject-to", metavar="CONSTRAINT,...",
                    help='e.g. "stable,criterion_11,W_min>3" (verdicts, or NAME<op>NUMBER; never evaluated)')
    sw.set_defaults(func=_sweep)

    nb = command("notebook", "write a Jupyter notebook that re-derives everything live")
    nb.add_argument("params", nargs="?", help=params_help)
    nb.add_argument("--out", help="notebook file (default: reports/<name>/<name>.ipynb)")
    nb.add_argument("--execute", action="store_true", help="run it (nbclient, ipykernel) and save the outputs")
    nb.set_defaults(func=_notebook)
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
    except Exception as exc:  # a bug in derive: say so in one line, the traceback with --debug
        if args.debug:
            raise
        print(f"derive: internal error: {type(exc).__name__}: {exc} (rerun with --debug for a traceback)",
              file=sys.stderr)
        return 70


def _matplotlib_config() -> str | None:
    """A private MPLCONFIGDIR when matplotlib's own cannot be made (an unusable HOME): matplotlib would make a
    new ``/tmp/matplotlib-*`` on every run, warn on stderr, and leave it behind (derive exits without atexit).
    Returns a folder to remove at exit, or None."""
    import os
    import tempfile

    if os.environ.get("MPLCONFIGDIR"):
        return None
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    path = os.path.join(base, "matplotlib")
    try:
        os.makedirs(path, exist_ok=True)
        if os.access(path, os.W_OK):
            return None
    except OSError:
        pass
    # one folder per user, kept (matplotlib's font cache takes seconds to build), if it is safely ours
    import stat

    keep = os.path.join(tempfile.gettempdir(), f"derive-matplotlib-{os.getuid()}")
    try:
        os.mkdir(keep, 0o700)
    except FileExistsError:
        pass
    except OSError:
        keep = None
    if keep is not None:
        st = os.lstat(keep)
        if stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o077:
            os.environ["MPLCONFIGDIR"] = keep  # inherited by the figure process and the notebook kernel
            return None
    own = tempfile.mkdtemp(prefix="derive-mpl-")  # someone else's folder there: a private one, removed after
    os.environ["MPLCONFIGDIR"] = own
    return own


def run() -> None:  # pragma: no cover - the console script; exercised by the subprocess tests
    """``derive`` as a command: main(), then exit without tearing the interpreter down.

    Everything is written and closed by then (reports atomically, the figure process joined), so the
    ~0.1 s Python spends freeing SymPy's and matplotlib's objects at exit buys nothing.
    """
    import os
    import signal

    from .stopping import ask_to_stop, stop_asked

    # `timeout`, a CI runner or `kill` stop derive with SIGTERM: exit as on Ctrl-C, through the cleanup
    # (the figure process is stopped and the half-built report folder removed), with the usual code 143.
    # Both are also remembered, so that one landing in a finaliser (its exception dropped) still stops us.
    def stop(signum, _frame):
        if signum == signal.SIGTERM:
            print("derive: terminated", file=sys.stderr)
        elif signum == signal.SIGHUP:  # the terminal went away (ssh dropped): stop as cleanly, exit 129
            print("derive: hung up", file=sys.stderr)
        ask_to_stop(signum)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGHUP, stop)
    shown = sys.unraisablehook

    def unraisable(u):  # our stop, raised inside a finaliser and dropped: no traceback, the checkpoint raises it
        if not (stop_asked() is not None and isinstance(u.exc_value, (KeyboardInterrupt, SystemExit))):
            shown(u)

    sys.unraisablehook = unraisable
    own = _matplotlib_config()
    try:
        code = main()
    finally:
        if own is not None:
            import shutil

            shutil.rmtree(own, ignore_errors=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
