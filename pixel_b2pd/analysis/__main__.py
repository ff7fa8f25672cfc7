"""``python -m pixel_b2pd.analysis {table,curves,toy-heatmap,diagnostics,b2pd-diagnostics,runtime,precision,reevaluate} <sweep or run folders>``."""  # noqa: E501 (the --help text)

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pixel_b2pd.analysis.runs import LABELS, NoRunsError, find_runs


def score_range_argument(text: str) -> tuple[str, tuple[float, float]]:
    """``TASK=LOW,HIGH`` (``--score-range``) as (task, (low, high)), for argparse."""
    try:
        task, bounds = text.split("=", 1)
        low, high = (float(x) for x in bounds.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--score-range {text!r}: expected TASK=LOW,HIGH, e.g. toy=0,350") from None
    return task, (low, high)


def _table(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis import table

    runset = find_runs(args.paths, labels=args.labels, until=args.until)
    columns = args.column.split(",")
    if args.paired_with is not None:
        text = table.paired_table(runset, args.paired_with, args.last, args.decimals, args.latex, args.column,
                                  args.transpose)
    elif len(columns) > 1:
        text = table.columns_table(runset, columns, args.last, args.decimals, args.latex)
    else:
        print(table.report(runset, last=args.last, decimals=args.decimals, latex=args.latex,
                           aggregates=not args.no_aggregates, reps=args.reps, seed=args.seed,
                           score_ranges=dict(args.score_range), column=args.column, transpose=args.transpose,
                           improvements=[tuple(pair) for pair in args.improvement]),
              end="")
        return
    print(text, end="")   # without aggregates: the table and the notes on its runs
    print("\n\n".join(["", *runset.notes()]))


def _out_dir(args: argparse.Namespace) -> Path:
    return args.out if args.out is not None else args.paths[0] / "figures"


def _report_paths(paths: list[Path]) -> None:
    for path in paths:
        print(path)


def _curves(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.curves import read_reference, write_curves

    references = [read_reference(path) for path in args.reference]
    _report_paths(write_curves(find_runs(args.paths, labels=args.labels), _out_dir(args), args.smooth, references))


def _diagnostics(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.diagnostics import write_diagnostics

    _report_paths(write_diagnostics(find_runs(args.paths, labels=args.labels), _out_dir(args), args.smooth))


def _b2pd_diagnostics(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.diagnostics import write_b2pd_diagnostics

    _report_paths(write_b2pd_diagnostics(find_runs(args.paths, labels=args.labels), _out_dir(args), args.smooth))


def _toy_heatmap(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.toy_heatmap import write_toy_heatmap

    labels = args.agents.split(",") if args.agents else None
    runset = find_runs(args.paths, labels=args.labels)
    if not args.endings_only:
        _report_paths(write_toy_heatmap(runset, _out_dir(args), args.checkpoints, labels, args.bandwidth))
    if args.endings or args.endings_only:
        from pixel_b2pd.analysis.toy_heatmap import endings_table

        print(endings_table(runset, args.checkpoints), end="")


def _runtime(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.runtime import runtime_table

    print(runtime_table(find_runs(args.paths, labels=args.labels), args.decimals, args.latex), end="")


def _precision(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.precision import format_report, load_run, measure, sample_states

    agent, replay = load_run(args.run_dir)
    batch = sample_states(replay, args.states)   # every shift scores the same states
    for shift in args.shift or [0.0]:
        print(format_report(measure(agent, batch, shift)))


def _reevaluate(args: argparse.Namespace) -> None:
    from pixel_b2pd.analysis.reevaluate import format_report, reevaluate, write_episodes

    runset = find_runs(args.paths, labels=args.labels)
    results = []
    for run in sorted(runset.runs, key=lambda r: (r.row, r.label, r.seed)):
        results.append(reevaluate(run, args.episodes, args.seed, args.device, args.video))
        print(f"{run.path}: {results[-1].estimate.mean:.{args.decimals}f}", file=sys.stderr, flush=True)
    if args.csv is not None:
        write_episodes(results, args.csv)
    print(format_report(results, runset, args.decimals, args.latex), end="")


def _episodes(text: str) -> int:
    try:
        episodes = int(text)
    except ValueError:
        episodes = 0
    if episodes < 1:
        raise argparse.ArgumentTypeError(f"--episodes {text!r}: expected a whole number of episodes, 1 or more")
    return episodes


def _checkpoints(text: str) -> list[int]:
    try:
        return [int(float(x)) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--checkpoints {text!r}: expected frames, e.g. 30000,50000,100000") from None


def parser() -> argparse.ArgumentParser:
    main = argparse.ArgumentParser(prog="python -m pixel_b2pd.analysis", description=__doc__)
    commands = main.add_subparsers(dest="command", required=True)

    table = commands.add_parser("table", help="results table (mean ± 95%% CI) and rliable aggregates")
    table.add_argument("paths", nargs="+", type=Path, help="sweep folders, runs/ folders or run directories")
    table.add_argument("--latex", action="store_true", help="LaTeX (booktabs) instead of Markdown")
    table.add_argument("--column", default="episode_reward",
                       help="the eval.csv column scored (default: the return; e.g. actor_std); several, "
                            "comma-separated, give one table with a row per configuration and a column per column")
    table.add_argument("--transpose", action="store_true", help="a row per agent or configuration, a column per task")
    table.add_argument("--labels", choices=LABELS, default="variant",
                       help="columns by agent and options (variant) or by the run's parent folder (folder)")
    table.add_argument("--last", type=int, default=10, help="evaluations averaged into a run's score (10)")
    table.add_argument("--until", type=int, default=None, metavar="FRAME",
                       help="score each run as it stood at FRAME: its evaluations after it are not read")
    table.add_argument("--decimals", type=int, default=1)
    table.add_argument("--paired-with", default=None, metavar="LABEL",
                       help="each configuration's score minus LABEL's on the same seed (mean ± 95%% CI, seeds "
                            "above), instead of the scores")
    table.add_argument("--no-aggregates", action="store_true", help="only the per-task table")
    table.add_argument("--reps", type=int, default=2000, help="bootstrap resamples for the aggregates (2000)")
    table.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    table.add_argument("--score-range", type=score_range_argument, action="append", default=[], metavar="TASK=LOW,HIGH",
                       help="normalise TASK's scores with this range in the aggregates (repeatable)")
    table.add_argument("--improvement", nargs=2, action="append", default=[], metavar=("X", "Y"),
                       help="also the probability of improvement P(X > Y) of two labels (repeatable; each b2pd_X "
                            "against X is always given)")
    table.set_defaults(run=_table)

    def figure_command(name: str, help: str, run) -> argparse.ArgumentParser:
        command = commands.add_parser(name, help=help)
        command.add_argument("paths", nargs="+", type=Path, help="sweep folders, runs/ folders or run directories")
        command.add_argument("--out", type=Path, default=None, help="output folder (default: <first path>/figures)")
        command.add_argument("--labels", choices=LABELS, default="variant",
                             help="curves by agent and options (variant) or by the run's parent folder (folder)")
        command.set_defaults(run=run)
        return command

    curves = figure_command("curves", "learning curves per task (PNG + PDF), mean and 95%% band per agent", _curves)
    curves.add_argument("--smooth", type=int, default=1, metavar="N",
                        help="average each run's last N evaluations before averaging runs (1: none)")
    curves.add_argument("--reference", type=Path, action="append", default=[], metavar="FILE",
                        help="overlay curves in DrQ-v2's CSV format (agent,task,seed,frame,episode_reward)")

    diagnostics = figure_command("diagnostics", "Q estimate vs true return, Q bias and policy entropy per task",
                                 _diagnostics)
    diagnostics.add_argument("--smooth", type=int, default=1, metavar="N")
    b2pd = figure_command("b2pd-diagnostics", "what B2PD's components do in the runs: alpha, std, prior KL, "
                          "candidate spread, anchor wins, zeta, Q", _b2pd_diagnostics)
    b2pd.add_argument("--smooth", type=int, default=1, metavar="N")

    toy = figure_command("toy-heatmap", "reward map and state-visitation density per agent and checkpoint",
                         _toy_heatmap)
    toy.add_argument("--checkpoints", type=_checkpoints, default=[30000, 50000, 100000, 150000, 200000],
                     help="frames of the columns (default 30000,50000,100000,150000,200000)")
    toy.add_argument("--agents", default=None, help="rows, in order, comma-separated (default: every agent)")
    toy.add_argument("--bandwidth", type=float, default=None, help="KDE bandwidth in state units (default: Scott)")
    toy.add_argument("--endings", action="store_true",
                     help="also print the fraction of each seed's episodes ending at the goal and at the trap")
    toy.add_argument("--endings-only", action="store_true",
                     help="print that table and draw no figure (drawing takes most of the command's time)")

    runtime = commands.add_parser("runtime", help="training hours per 1M frames per agent and device")
    runtime.add_argument("paths", nargs="+", type=Path)
    runtime.add_argument("--latex", action="store_true")
    runtime.add_argument("--decimals", type=int, default=2)
    runtime.add_argument("--labels", choices=LABELS, default="variant")
    runtime.set_defaults(run=_runtime)

    precision = commands.add_parser("precision", help="a run's TD targets and B2PD comparisons under bf16 vs fp32")
    precision.add_argument("run_dir", type=Path, help="a run directory with its snapshot.pt and replay/")
    precision.add_argument("--states", type=int, default=2048, help="replay states sampled (2048)")
    precision.add_argument("--shift", type=float, action="append", default=None, metavar="Q",
                           help="add Q to the critics' output biases (repeatable; default: 0)")
    precision.set_defaults(run=_precision)

    reevaluate = commands.add_parser("reevaluate", help="runs' snapshots scored again on episodes of fresh seeds, "
                                     "beside the return each run logged at the snapshot's frame")
    reevaluate.add_argument("paths", nargs="+", type=Path, help="sweep folders, runs/ folders or run directories")
    reevaluate.add_argument("--episodes", type=_episodes, default=20, help="episodes per run (20)")
    reevaluate.add_argument("--seed", type=int, default=0,
                            help="another seed gives other episodes; each run's environment is seeded from its own "
                                 "seed and this one (0)")
    reevaluate.add_argument("--device", default="cpu", help="where the agents act (cpu)")
    reevaluate.add_argument("--video", type=Path, default=None, metavar="DIR",
                            help="also record each run's first episode as DIR/<task>_<agent>_s<seed>_<frame>.mp4")
    reevaluate.add_argument("--csv", type=Path, default=None, metavar="FILE",
                            help="also write every episode's return to FILE")
    reevaluate.add_argument("--labels", choices=LABELS, default="variant",
                            help="configurations by agent and options (variant) or by the run's parent folder (folder)")
    reevaluate.add_argument("--latex", action="store_true", help="LaTeX (booktabs) instead of Markdown")
    reevaluate.add_argument("--decimals", type=int, default=1)
    reevaluate.set_defaults(run=_reevaluate)
    return main


def _user_errors() -> tuple[type[Exception], ...]:
    from pixel_b2pd.analysis.curves import ReferenceError
    from pixel_b2pd.analysis.table import UnknownLabelError
    from pixel_b2pd.analysis.toy_heatmap import NoTrajectoriesError
    from pixel_b2pd.errors import RunError

    return (NoRunsError, ReferenceError, NoTrajectoriesError, UnknownLabelError, RunError)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        args.run(args)
    except _user_errors() as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
