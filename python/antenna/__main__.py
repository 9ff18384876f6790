"""Command line: ``python -m antenna {demo,move,recognize,reproduce,sweep,bench,view,info,
experiment,identify,design,calibrate,verify} ...``.

Every command imports what it needs when it runs, so ``--help`` stays quick and a headless
install without the plotting extra still answers. A user's mistake (a missing file, a directory
that cannot be written, a bad value) ends in one line on standard error and the exit status of
its kind, as the Rust binary's; a traceback means a bug.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, NoReturn

PROG = "python -m antenna"

EXIT_CODES = """\
exit status:
  0  the command did what it says
  1  a run ended on a fault, or the twin's state left the range its model holds;
     verify: a check failed
  2  bad usage: an unknown command or flag, a bad value
  3  a configuration that cannot be read or is not physical (its key is named)
  4  a log that cannot be read or is not an antenna log
  5  a file, a folder, a device or a service that could not be opened or written
  6  a package the command needs is not installed (the message names the extra)
  130 interrupted (Ctrl-C)
sweep: 2, 3, 5 and 6 are said before any run starts; after the sweep the status is its
  number of failed runs, as GNU parallel counts failed jobs: 0 when every run succeeded,
  1 to 100 that many failed, 101 more than 100"""


class UsageError(Exception):
    """A value the command line refuses before anything runs (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error said in one line (the usage is one ``--help`` away)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not at least 1")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 0 <= value < 1 << 64:
        raise argparse.ArgumentTypeError(f"{value} is not a seed (0 to 2^64 - 1)")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text} is not a positive, finite number")
    return value


FORMATS = ("png", "pdf", "svg")


def _formats(text: str) -> tuple[str, ...]:
    formats = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise argparse.ArgumentTypeError(f"{text!r}: formats are a comma-separated list of {', '.join(FORMATS)}")
    return formats


def _output_folder(path: str) -> Path:
    """The folder a command writes to, made and tried before the work starts: a run of minutes
    must not end in a folder it cannot write."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".antenna-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise OSError(f"cannot write to {folder}: {e.strerror or e}") from None
    return folder


def _output_file(path: str) -> Path:
    """A file a command will write at its end, its folder made and tried first."""
    target = Path(path)
    if target.is_dir():
        raise OSError(f"cannot write {target}: it is a folder")
    _output_folder(str(target.parent))
    return target


def _format_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--format",
        dest="formats",
        type=_formats,
        default=("png",),
        help="figure formats, comma-separated: png, pdf, svg (default png)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command; building it imports nothing heavy (``--help`` is quick)."""
    from antenna import reproduce
    from antenna._engine import __version__

    parser = _Parser(
        prog=PROG,
        description="A 2-DOF robotic sensing antenna on its digital twin: demos, the paper's\n"
        "reproductions, recognition, benchmarks and logs.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"antenna {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = sub.add_parser(
        "demo",
        help="explore the slotted cylinder by tapping it, both control modes; write a report",
        description="The paper's last experiment (Table 8, Fig. 15) on the twin, then the recogniser "
        "on the same object; writes report.md, report.json, taps.csv, the figure and MCAP logs.",
    )
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--seed", type=_seed, default=0, help="sensor noise seed")
    _format_option(demo)

    move = sub.add_parser(
        "move",
        help="simulate a 45 degree move and write a figure and a summary",
        description="A 45 degree move of both motors under each control mode; move.png and summary.json.",
    )
    move.add_argument("--out", default="out/move", help="output folder (default out/move)")
    move.add_argument("--plant", choices=["finite_element", "modal"], default="finite_element")
    _format_option(move)

    recognize = sub.add_parser(
        "recognize",
        help="explore one object by touch and say what it is, where, and how it is turned",
        description="Active (or uniform) tapping of one object, then its class, pose and dimensions.",
    )
    what = recognize.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--object",
        choices=["plane", "sphere", "cylinder", "box", "slotted_cylinder"],
        help="a random pose of a library class",
    )
    what.add_argument("--config", help="a configuration file whose single [[objects]] entry to recognise")
    recognize.add_argument("--seed", type=_seed, default=0, help="the pose's and the sensor noise's seed")
    recognize.add_argument("--strategy", choices=["active", "uniform"], default="active")
    recognize.add_argument("--json", dest="json_path", help="write what was found and the truth as JSON")
    recognize.add_argument("--out", default="out/recognize", help="folder for the figure")

    rep = sub.add_parser(
        "reproduce",
        help="reproduce a figure or table of the paper (NAME --help says which)",
        description="Reproduce one of the paper's figures or tables on the twin: the paper's values "
        "beside ours, the figure, and with --json both as JSON.",
    )
    names = rep.add_subparsers(dest="name", required=True, metavar="NAME")
    for name, entry in reproduce.REPRODUCTIONS.items():
        one = names.add_parser(name, help=entry.summary, description=entry.summary)
        one.add_argument("--json", dest="json_path", help="write the paper's values and ours as JSON")
        one.add_argument("--out", default="out/reproduce", help="folder for the figure (default out/reproduce)")
        _format_option(one)
        seed_help = "sensor noise seed (the first trial's)" if entry.default_trials is not None else "sensor noise seed"
        one.add_argument("--seed", type=_seed, default=0, help=seed_help)
        if entry.default_trials is not None:
            one.add_argument(
                "--trials",
                type=_positive_int,
                default=entry.default_trials,
                help=f"trials per case (default {entry.default_trials})",
            )

    sweep = sub.add_parser(
        "sweep",
        help="run a sweep of experiments in parallel (a spec file), its table written as it comes",
        description="Run the experiment of a spec file at every point of its design, on local processes "
        "or on Ray; each chunk of runs is written to the folder as a Parquet file as it completes, and "
        "a sweep started again on its folder runs only what is missing. See antenna.sweep.spec for the "
        "spec's format; sweeps/ holds examples. The exit status is the number of failed runs (see below).",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sweep.add_argument("spec", help="the sweep's spec file (TOML)")
    sweep.add_argument("--out", help="folder of the table (default sweeps/<spec's name> here)")
    sweep.add_argument("--workers", type=_positive_int, help="processes, or a local Ray's CPUs (default: all CPUs)")
    sweep.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run on Ray: a cluster's address, or none for a local cluster of --workers CPUs",
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    sweep.add_argument(
        "--plot",
        action="store_true",
        help="draw the experiment's figure beside the table (a spec's plot key draws its own without it)",
    )
    _format_option(sweep)

    bench = sub.add_parser(
        "bench",
        help="run a benchmark against its baseline",
        description="A benchmark of the engine, printed as a ratio against a baseline run beside it.",
    )
    bench.add_argument("name", choices=["twin", "control", "estimation", "exploration", "runtime", "ipc", "sweep"])
    bench.add_argument("--json", dest="json_path", help="write the figures as JSON")
    bench.add_argument("--quick", action="store_true", help="shorter runs (noisier figures)")
    bench.add_argument("--minutes", type=_positive_float, default=10.0, help="bench runtime: minutes per case")
    bench.add_argument(
        "--fast", action="store_true", help="bench exploration: the fast touch taps on the laboratory profile"
    )

    view = sub.add_parser("view", help="show a running engine's state live (iceoryx2)")
    view.add_argument("--prefix", default="antenna", help="the engine's iceoryx2 prefix (default antenna)")
    view.add_argument("--plot", action="store_true", help="also draw the last seconds in a window")
    view.add_argument("--seconds", type=_positive_float, default=None, help="stop after this long")
    view.add_argument("--wait", type=_positive_float, default=10.0, help="seconds to wait for an engine")

    info = sub.add_parser("info", help="describe an MCAP log: channels, counts, duration, gaps")
    info.add_argument("log")

    # Bring-up (antenna.bringup): experiment -> identify -> design -> calibrate -> verify.
    experiment = sub.add_parser(
        "experiment",
        help="run a bring-up experiment on the twin and log it, as `antenna run --experiment` does on the robot",
    )
    experiment.add_argument("kind", choices=("identify", "free_moves"))
    experiment.add_argument("--config", help="the antenna (TOML; default the paper's)")
    experiment.add_argument("--log", required=True, help="the MCAP log to write")

    identify = sub.add_parser(
        "identify", help="identify an antenna from a log of its identify experiment and write its configuration"
    )
    identify.add_argument("log", help="the MCAP log of `antenna run --experiment identify`")
    identify.add_argument("--out", default="antenna.toml", help="the configuration to write (default antenna.toml)")
    identify.add_argument("--figures", help="a folder for the fit's figure")
    _format_option(identify)

    design = sub.add_parser(
        "design", help="design an antenna's inner and outer loops and write them into its configuration"
    )
    design.add_argument("config", help="the antenna (TOML), identified")
    design.add_argument("--phase-margin", type=_positive_float, default=60.0, help="degrees (default 60)")
    design.add_argument(
        "--crossover", type=_positive_float, default=None, help="rad/s (default 0.8 times the first mode)"
    )
    design.add_argument(
        "--inner-pole",
        type=_positive_float,
        default=None,
        help="rad/s (default the configuration's, or 60/16.4 times the first mode if below 3 times it)",
    )
    design.add_argument("--out", help="the configuration to write (default: the input, updated)")
    design.add_argument("--figures", help="a folder for the report and the Bode and Nyquist plots")
    _format_option(design)

    calibrate = sub.add_parser(
        "calibrate", help="the detectors' thresholds and mu of eq. (13) from a log of the free moves"
    )
    calibrate.add_argument("log", help="the MCAP log of `antenna run --experiment free_moves`")
    calibrate.add_argument("--out", default="antenna.toml", help="the configuration to write (default antenna.toml)")

    verify = sub.add_parser("verify", help="the paper's checks on the configuration's twin, pass or fail")
    verify.add_argument("config", help="the antenna (TOML)")
    verify.add_argument(
        "--limit",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a limit (repeatable), e.g. max_residual_mm=1.5 (see antenna.bringup.Limits)",
    )
    verify.add_argument("--json", dest="json_path", help="write the checks as JSON")
    return parser


def _write_json(result: Any, path: Path) -> None:
    from antenna.reproduce import write_json

    write_json(result, path)
    print(f"wrote {path}")


def _reproduce(args: argparse.Namespace) -> int:
    from antenna import reproduce

    out = _output_folder(args.out)
    json_path = _output_file(args.json_path) if args.json_path else None
    run = reproduce.load(args.name)
    kwargs: dict[str, Any] = {"out": out, "seed": args.seed, "formats": args.formats}
    if hasattr(args, "trials"):
        kwargs["trials"] = args.trials
    result = run(**kwargs)
    if json_path is not None:
        _write_json(result, json_path)
    return 0


def _bench(args: argparse.Namespace) -> int:
    import importlib

    from antenna.extras import MissingExtra

    json_path = _output_file(args.json_path) if args.json_path else None
    try:
        module = importlib.import_module(f"antenna.bench.{args.name}")
    except ModuleNotFoundError as e:
        # The baselines' libraries (scipy, threadpoolctl) come with the bench extra.
        if e.name is None or e.name.split(".")[0] == "antenna":
            raise
        raise MissingExtra("bench", e.name, f"bench {args.name}") from e
    if args.name == "runtime":
        result = module.bench(quick=args.quick, minutes=args.minutes)
    elif args.name == "exploration" and args.fast:
        result = module.bench_fast(quick=args.quick)
    else:
        result = module.bench(quick=args.quick)
    if json_path is not None:
        _write_json(result, json_path)
    return 0


# The status of a sweep with more failed runs than this: GNU parallel's convention.
MAX_FAILED_STATUS = 100


def sweep_status(failed: int) -> int:
    """A sweep's exit status: 0 when every run succeeded, else the failed runs up to 100, then 101."""
    return failed if failed <= MAX_FAILED_STATUS else MAX_FAILED_STATUS + 1


def _sweep(args: argparse.Namespace) -> int:
    import time

    from antenna import sweep

    spec = sweep.load_spec(args.spec)
    if args.plot and spec.figure is None:
        raise UsageError(f"--plot: the spec names no plot (plot = one of {', '.join(sweep.spec.PLOTS)})")
    if args.plot or spec.plot:
        from antenna.extras import require

        # Before the sweep, not after its hours: the figure needs matplotlib.
        require("matplotlib.figure", extra="plots", feature="a sweep's figure")
    out = _output_folder(args.out or str(Path("sweeps") / Path(args.spec).stem))
    start = time.monotonic()
    table = spec.run(
        out=out,
        workers=args.workers,
        backend="ray" if args.ray is not None else "local",
        address=args.ray or None,
        progress=not args.no_progress,
    )
    failed = int(table["error"].notna().sum())
    if args.plot or spec.plot:
        from antenna import plots

        draw = {"thresholds": sweep.plot_thresholds, "damping": sweep.plot_damping}[spec.figure or ""]
        for path in plots.save(draw(table), out / (spec.figure or ""), args.formats):
            print(f"wrote {path}")
    print(
        f"sweep {spec.experiment}: {len(table)} runs, {failed} failed, {time.monotonic() - start:.1f} s; "
        f"the table: {out}/ (antenna.sweep.read)"
    )
    return sweep_status(failed)


BRINGUP = ("experiment", "identify", "design", "calibrate", "verify")


def _limits(pairs: list[str]) -> dict[str, Any]:
    """``NAME=VALUE`` pairs as a dict of numbers (a movement list for ``movements``)."""
    limits: dict[str, Any] = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise UsageError(f"--limit {pair!r}: write NAME=VALUE")
        if name in ("movements",):
            limits[name] = tuple(v for v in value.split(",") if v)
        elif name in ("detector",):
            limits[name] = value
        else:
            try:
                limits[name] = float(value)
            except ValueError:
                raise UsageError(f"--limit {pair!r}: {value!r} is not a number") from None
    return limits


def _bringup(args: argparse.Namespace) -> int:
    import antenna
    from antenna import bringup, plots

    if args.command == "experiment":
        log = _output_file(args.log)
        config = antenna.Config.load(args.config) if args.config else antenna.Config()
        run_experiment = {"identify": bringup.run_identification_experiment, "free_moves": bringup.run_free_moves}
        run = run_experiment[args.kind](config, log)
        print(f"{args.kind}: {len(run.states)} ticks ({run.report['end']}); wrote {log}")
        return 0 if run.report["end"] == "source_done" else 1
    if args.command == "identify":
        out = _output_file(args.out)
        figures = _output_folder(args.figures) if args.figures else None
        found = bringup.identify(args.log)
        print(found.report())
        print(f"wrote {found.write(out)}")
        if figures is not None:
            for path in plots.save(found.figure(), figures / "identification", args.formats):
                print(f"wrote {path}")
        return 0
    if args.command == "design":
        out = _output_file(args.out or args.config)
        config = antenna.Config.load(args.config)
        result = bringup.design(
            config,
            phase_margin_deg=args.phase_margin,
            crossover_rad_s=args.crossover,
            inner_pole_rad_s=args.inner_pole,
        )
        print(result.report())
        if args.figures:
            for path in result.write(_output_folder(args.figures), args.formats):
                print(f"wrote {path}")
        out.write_text(result.config.to_toml())
        print(f"wrote {out}")
        return 0
    if args.command == "calibrate":
        out = _output_file(args.out)
        calibration = bringup.calibrate(args.log)
        print(calibration.report())
        out.write_text(calibration.config.to_toml())
        print(f"wrote {out}")
        return 0
    # verify
    json_path = _output_file(args.json_path) if args.json_path else None
    limits = bringup.Limits.from_dict(_limits(args.limit))
    verification = bringup.verify(antenna.Config.load(args.config), limits=limits)
    print(verification.report())
    if json_path is not None:
        import json

        json_path.write_text(json.dumps(verification.to_dict(), indent=2) + "\n")
        print(f"wrote {json_path}")
    print("verify: " + ("pass" if verification.passed else "FAIL"))
    return 0 if verification.passed else 1


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "demo":
        from antenna import demo

        demo.main(_output_folder(args.out), args.seed, args.formats)
        return 0
    if args.command == "move":
        from antenna import move

        move.main(_output_folder(args.out), args.plant, args.formats)
        return 0
    if args.command == "recognize":
        from antenna import recognition

        if args.json_path:
            _output_file(args.json_path)
        out = _output_folder(args.out)
        return recognition.main(args.object, args.config, args.seed, args.strategy, args.json_path, out)
    if args.command == "reproduce":
        return _reproduce(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "bench":
        return _bench(args)
    if args.command == "view":
        from antenna import live

        return live.main(args.prefix, plot=args.plot, seconds=args.seconds, wait_s=args.wait)
    if args.command in BRINGUP:
        return _bringup(args)
    if args.command == "info":
        from antenna import _engine

        print(_engine.describe_log(args.log), end="")
        return 0
    raise AssertionError(f"unknown command {args.command}")  # argparse refuses it first


def exit_status(error: BaseException) -> int | None:
    """The exit status of a user's mistake (see ``EXIT_CODES``); None for a bug (a traceback)."""
    from antenna import _engine
    from antenna.extras import MissingExtra

    kinds: list[tuple[type[BaseException] | tuple[type[BaseException], ...], int]] = [
        (MissingExtra, 6),
        (UsageError, 2),
        (_engine.ConfigError, 3),
        (_engine.LogError, 4),
        # A file or folder, a service, the Rust binary a benchmark needs (BinaryNotFound).
        ((_engine.StorageError, _engine.IpcError, OSError), 5),
        (_engine.TooLargeError, 2),
        (_engine.InputError, 2),
        (_engine.TwinStopped, 1),
        (_engine.AntennaError, 1),
    ]
    try:
        from antenna.ipc import LayoutMismatch
    except ImportError:  # pragma: no cover - ipc needs only ctypes
        pass
    else:
        kinds.insert(1, (LayoutMismatch, 4))
    for kind, status in kinds:
        if isinstance(error, kind):
            return status
    return None


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see ``EXIT_CODES``).

    Parameters
    ----------
    argv
        The arguments after the program's name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    command = f"{PROG} {args.command}"
    try:
        return _dispatch(args)
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # A reader that went away (`... | head`): nothing left to say to it.
        sys.stderr.close()
        return 0
    except Exception as error:
        status = exit_status(error)
        if status is None:
            raise
        print(f"{command}: error: {_one_line(error)}", file=sys.stderr)
        return status


if __name__ == "__main__":
    sys.exit(main())
