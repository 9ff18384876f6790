"""Command line: ``python -m antenna {demo,move,recognize,reproduce,bench,view,info} ...``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m antenna", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="explore the slotted cylinder by tapping it, both control modes; write a report")
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--seed", type=int, default=0, help="sensor noise seed")

    move = sub.add_parser("move", help="simulate a 45 degree move and write a figure and a summary")
    move.add_argument("--out", default="out/move", help="output folder (default out/move)")
    move.add_argument("--plant", choices=["finite_element", "modal"], default="finite_element")

    recognize = sub.add_parser(
        "recognize", help="explore one object by touch and say what it is, where, and how it is turned"
    )
    what = recognize.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--object",
        choices=["plane", "sphere", "cylinder", "box", "slotted_cylinder"],
        help="a random pose of a library class",
    )
    what.add_argument("--config", help="a configuration file whose single [[objects]] entry to recognise")
    recognize.add_argument("--seed", type=int, default=0, help="the pose's and the sensor noise's seed")
    recognize.add_argument("--strategy", choices=["active", "uniform"], default="active")
    recognize.add_argument("--json", dest="json_path", help="write what was found and the truth as JSON")
    recognize.add_argument("--out", default="out/recognize", help="folder for the figure")

    from antenna.reproduce import DEFAULT_TRIALS, REPRODUCTIONS, write_json

    rep = sub.add_parser("reproduce", help="reproduce a figure or table of the paper")
    rep.add_argument("name", choices=sorted(REPRODUCTIONS))
    rep.add_argument("--json", dest="json_path", help="write the paper's values and ours as JSON")
    rep.add_argument("--out", default="out/reproduce", help="folder for the figure")
    rep.add_argument("--seed", type=int, default=0, help="sensor noise seed (the first, with --trials)")
    rep.add_argument(
        "--trials", type=int, default=None, help="trials per case, where the reproduction has trials (default 10)"
    )

    bench = sub.add_parser("bench", help="run a benchmark against its baseline")
    bench.add_argument("name", choices=["twin", "control", "estimation", "exploration", "runtime", "ipc"])
    bench.add_argument("--json", dest="json_path", help="write the figures as JSON")
    bench.add_argument("--quick", action="store_true", help="shorter runs (noisier figures)")
    bench.add_argument("--minutes", type=float, default=10.0, help="bench runtime: minutes per case")
    bench.add_argument(
        "--fast", action="store_true", help="bench exploration: the fast touch taps on the laboratory profile"
    )

    view = sub.add_parser("view", help="show a running engine's state live (iceoryx2)")
    view.add_argument("--prefix", default="antenna", help="the engine's iceoryx2 prefix (default antenna)")
    view.add_argument("--plot", action="store_true", help="also draw the last seconds in a window")
    view.add_argument("--seconds", type=float, default=None, help="stop after this long")
    view.add_argument("--wait", type=float, default=10.0, help="seconds to wait for an engine")

    info = sub.add_parser("info", help="describe an MCAP log: channels, counts, duration, gaps")
    info.add_argument("log")

    args = parser.parse_args(argv)
    if args.command == "demo":
        from antenna import demo as demo_module

        demo_module.main(args.out, args.seed)
    elif args.command == "move":
        from antenna import move as move_module

        move_module.main(args.out, args.plant)
    elif args.command == "recognize":
        from antenna import recognition

        return recognition.main(args.object, args.config, args.seed, args.strategy, args.json_path, Path(args.out))
    elif args.command == "reproduce":
        trials = args.trials if args.trials is not None else DEFAULT_TRIALS.get(args.name, 10)
        result = REPRODUCTIONS[args.name](out=Path(args.out), seed=args.seed, trials=trials)
        if args.json_path:
            write_json(result, args.json_path)
            print(f"wrote {args.json_path}")
    elif args.command == "view":
        from antenna import live

        return live.main(args.prefix, plot=args.plot, seconds=args.seconds, wait_s=args.wait)
    elif args.command == "info":
        from antenna import _engine

        print(_engine.describe_log(args.log), end="")
    elif args.command == "bench":
        from antenna.bench import control, estimation, exploration, ipc, runtime, twin

        benches = {
            "twin": twin.bench,
            "control": control.bench,
            "estimation": estimation.bench,
            "exploration": exploration.bench,
            "ipc": ipc.bench,
        }
        if args.name == "runtime":
            result = runtime.bench(quick=args.quick, minutes=args.minutes)
        elif args.name == "exploration" and args.fast:
            result = exploration.bench_fast(quick=args.quick)
        else:
            result = benches[args.name](quick=args.quick)
        if args.json_path:
            write_json(result, args.json_path)
            print(f"wrote {args.json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
