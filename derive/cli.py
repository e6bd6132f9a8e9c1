"""Command line: parses arguments and calls the library; every DeriveError becomes one line and an exit code."""
from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from .errors import DeriveError, ParameterError
from .stopping import stop_asked

__all__ = ["main"]

EXIT_CODES = """exit codes:
  0  success
  1  other derive error
  2  bad input: a parameter file or an option (the message names the file or option, the key, the rule)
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
    import time

    from .core.analysis import analyze
    from .guard import check_report_folder
    from .progress import Progress
    from .outputs.render import parse_formats
    from .outputs.report import write_report

    model = _model(args.params)
    if args.title is not None:
        from .core.model import check_title

        check_title(args.title)

    formats = parse_formats(args.format)  # the default: the PDF too when TeX is there (asked, a missing TeX is an error)
    if args.format is None and "pdf" not in formats:
        print("derive: latexmk not found: writing Markdown and LaTeX only (install TeX Live for the PDF)",
              file=sys.stderr)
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
    print(f"derive: wrote {len(files) - len(files.kept)} files to {out}/ "
          f"({', '.join(p.name for p in files if p.parent == out and p.name not in files.kept)})")
    if files.kept:  # what --format left of the previous report (it describes that report's run)
        names = [k for k in files.kept if "/" not in k]
        figs = len(files.kept) - len(names)
        shown = ", ".join(names) + (" and " if names and figs else "") + (f"{figs} figure files" if figs else "")
        print(f"derive: kept {shown} of the previous report in {out}/ (not rewritten with --format "
              f"{args.format}: they describe that run)", file=sys.stderr)
    if args.verbose:
        print(f"  total: {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return 0


def _check_paper(args: argparse.Namespace) -> int:
    import json
    import shutil

    from .audit.paper import report_data, table

    data = report_data()
    if args.json:
        sys.stdout.write(json.dumps(data, indent=2, allow_nan=False) + "\n")
    else:
        # wrapped to the terminal (or $COLUMNS; 100 columns when piped)
        sys.stdout.write(table(data, "md" if args.markdown else "text", width=shutil.get_terminal_size((100, 24)).columns))
    return 0


def _notebook(args: argparse.Namespace) -> int:
    from .outputs.kernel import Kernel

    kernel = Kernel() if args.execute else None  # first: it starts while SymPy loads (derive.outputs.kernel)
    try:
        from .outputs.notebook import write_notebook

        model = _model(args.params)
        out = Path(args.out) if args.out else Path("reports") / model.name / f"{model.name}.ipynb"
        write_notebook(model, out, run=args.execute, kernel=kernel)
    finally:
        if kernel is not None:
            kernel.close()
    print(f"derive: wrote {out}{' (executed)' if args.execute else ''}")
    return 0


def _fit(args: argparse.Namespace) -> int:
    import shlex

    from .fit import fit, read_csv
    from .outputs.fit_report import check_fit_folder, write_fit
    from .outputs.render import parse_formats

    model = _model(args.params)
    data = read_csv(args.data)
    formats = parse_formats(args.format)
    out = Path(args.out) if args.out else Path("fits") / model.name
    check_fit_folder(out, force=args.force, params=model.source)  # before any work; again when publishing
    r = fit(model, data, args.free)
    command = " ".join(["derive fit", *map(shlex.quote, [args.params, args.data, "--free", args.free])])
    files = write_fit(r, out, formats, params=args.params, data=args.data, command=command, force=args.force)
    for p in r.parameters:
        lo, hi = (f"{x:.4g}" if x is not None else "?" for x in p.ci95)
        print(f"{p.name} = {p.value:.6g} {p.unit} +- {p.stderr:.3g} (95 %: {lo} to {hi})")
    print(f"relative residual {100 * r.rms_residual:.3g} % rms over {r.data.n_points} points ({r.seconds:.2f} s)")
    for w in r.warnings:
        print(f"derive: warning: {w}", file=sys.stderr)
    print(f"derive: wrote {len(files)} files to {out}/ ({', '.join(p.name for p in files if p.parent == out)})")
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
    from dataclasses import replace

    from .guard import check_sweep_folder
    from .outputs.render import parse_formats
    from .outputs.sweep_report import write_sweep_report
    from .progress import rate_printer
    from .sweep.optimize import Goal
    from .sweep.pipeline import sweep
    from .sweep.spec import spec_from

    model = _model(args.params)
    table = json.loads(model.sweep) if model.sweep else None
    spec = spec_from(table, set(model.values()), source=model.source, vary=args.vary, method=args.method,
                     samples=args.samples, seed=args.seed, tolerances=args.tolerance,
                     has_scheduler=bool(args.scheduler), columns=args.columns, variant=args.variant, model=model)
    cores = os.cpu_count() or 1  # each worker is a process of 0.2-0.3 GB: more than the cores only wait
    if args.workers is not None and args.scheduler:
        raise ParameterError("--workers", "", "cannot be given with --scheduler (the scheduler's cluster has its "
                                              "own workers)")
    if args.workers is not None and not 1 <= args.workers <= cores:
        raise ParameterError("--workers", "", f"must be between 1 and {cores} (the cores of this machine; for more, "
                                              f"a cluster of your own: --scheduler ADDRESS), got {args.workers}")
    formats = parse_formats(args.format)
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
    n = res.recomputed
    more += f", {n} damaged or foreign part{'s' * (n != 1)} recomputed" if n else ""
    more += f", {res.removed} part{'s' * (res.removed != 1)} past the run's last chunk removed" if res.removed else ""
    print(f"derive: {res.designs} designs in {res.seconds:.1f} s ({res.designs / max(res.seconds, 1e-9):.3g}/s"
          f"{more}; {res.checked} checked against derive.analyze) -> {out}/", file=sys.stderr)
    if best is not None:
        r = best["refined"]
        shown = ", ".join(f"{n} = {r[n]:.6g}" for n in best["names"])
        print(f"derive: best design: {shown}: {goal.metric} = {r[goal.metric]:.6g} (refined from the best sampled "
              f"{best['top'][0][goal.metric]:.6g}) -> {out}/best.toml (derive report {out}/best.toml)", file=sys.stderr)
        for b in best.get("on_bounds", ()):
            print(f"derive: warning: the best design sits on the {b['end']} bound of its range, {b['name']} = "
                  f"{b['bound']:.6g}: the optimum may lie outside the ranges (widen them)", file=sys.stderr)
    return 0


class _Parser(argparse.ArgumentParser):
    """A command line derive cannot read is bad input: one line and exit 2, like every other refusal (argparse
    prints its whole usage first); the subcommands' parsers are of this class too."""

    def error(self, message: str):
        self.exit(2, f"derive: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="derive", description="From the parameters of a vibration isolator to a checked engineering analysis.",
        epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    p.add_argument("--debug", action="store_true", help="show a traceback on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    params_help = "TOML parameter file, or a preset's name: paper, hydromount (default: paper)"

    def command(name: str, text: str) -> argparse.ArgumentParser:
        c = sub.add_parser(name, help=text, description=text, epilog=EXIT_CODES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        # --debug before or after the command (not given here: the one before it stands)
        c.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show a traceback on errors")
        return c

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
    shown = c.add_mutually_exclusive_group()  # one or the other: --json --markdown is refused
    shown.add_argument("--json", action="store_true", help="print the findings as JSON (schema derive.check-paper/1)")
    shown.add_argument("--markdown", action="store_true", help="print the table as Markdown")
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
    sw.add_argument("--variant", metavar="NAME",
                    help="the transient or random variant of peak_relative_displacement, peak_acceleration "
                         "(transient) and rms_acceleration (random), of the impedance output (default: [sweep] "
                         "variant)")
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

    ft = command("fit", "fit free values of a network to a measured dynamic stiffness K*(omega)")
    ft.add_argument("params", help=params_help.replace(" (default: paper)", "") + "; the values are the start")
    ft.add_argument("data", help="CSV: hz or omega; stiffness and loss_angle_deg, or real and imag; optional weight, "
                                 "amplitude")
    ft.add_argument("--free", required=True, metavar="NAME[,NAME...]", help="the values to fit (elements, masses)")
    ft.add_argument("--out", help="output folder (default: fits/<name>)")
    ft.add_argument("--format", default=None, help="report formats: md, tex, pdf (default: md,tex and pdf with TeX)")
    ft.add_argument("--force", action="store_true",
                    help="also replace a folder of derive fit's outputs that lost its .derive-fit marker")
    ft.set_defaults(func=_fit)
    return p


def _unrepeated(message: str) -> str:
    """``message`` without a repeated leading prefix: a rule that names its option again below an error that
    names it already (``--vary: --vary: ...``) is said once.

    >>> _unrepeated("--vary: --vary: 'b=1': write NAME=LO:HI")
    "--vary: 'b=1': write NAME=LO:HI"
    """
    parts = message.split(": ")
    while len(parts) > 2 and parts[0] == parts[1]:
        del parts[0]
    return ": ".join(parts)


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
        print(f"derive: error: {_unrepeated(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("derive: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug in derive: say so in one line, the traceback with --debug
        signum = stop_asked()
        if signum is not None:  # our stop, turned into another error on the way (numpy wraps it in ImportError)
            if signum == signal.SIGINT:
                print("derive: interrupted", file=sys.stderr)
            return 128 + signum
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
    home = os.path.expanduser("~")
    # matplotlib keeps its configuration and its font cache in two places; both must be usable
    usable = True
    for var, default in (("XDG_CONFIG_HOME", ".config"), ("XDG_CACHE_HOME", ".cache")):
        path = os.path.join(os.environ.get(var) or os.path.join(home, default), "matplotlib")
        try:
            os.makedirs(path, exist_ok=True)
            usable = usable and os.access(path, os.W_OK)
        except OSError:
            usable = False
    if usable:
        return None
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
