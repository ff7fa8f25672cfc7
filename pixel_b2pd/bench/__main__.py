"""``python -m pixel_b2pd.bench [OVERRIDES | sweep | compare | plot | sb3]`` (docs/performance.md, "Benchmark").

* ``python -m pixel_b2pd.bench OVERRIDES``: one configuration, one JSON line (:mod:`.measure`);
* ``sweep [--separately] [--repeats N] --output FILE OVERRIDES``: many, each in its own process (:mod:`.sweep`);
* ``compare A.jsonl B.jsonl`` or ``compare FILE --by FIELD``: a Markdown table of ratios (:mod:`.report`);
* ``plot FILE --output PNG``: the scaling curves (:mod:`.report`);
* ``sb3 [--rounds N] [--steps N] [OVERRIDES]``: SAC against Stable-Baselines3, side by side (:mod:`.sb3`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

COMMANDS = ("sweep", "compare", "plot", "sb3")


def _metrics(text: str) -> tuple[str, ...]:
    return tuple(name for name in text.split(",") if name)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m pixel_b2pd.bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    sweep = commands.add_parser("sweep", help="measure every configuration of a Hydra-style sweep")
    sweep.add_argument("overrides", nargs="+", help="e.g. agent=drqv2,b2pd_drqv2 batch_size=64,128")
    sweep.add_argument("--output", type=Path, required=True, help="JSON lines are appended to this file")
    sweep.add_argument("--repeats", type=int, default=1, help="rounds through all configurations (default 1)")
    sweep.add_argument("--separately", action="store_true",
                       help="vary each comma list alone, the others at their defaults (a scaling sweep)")
    compare = commands.add_parser("compare", help="a table of two files' (or two configurations') ratios")
    compare.add_argument("files", type=Path, nargs="+", help="A.jsonl B.jsonl, or one file with --by")
    compare.add_argument("--by", help="compare the configurations of one file that differ in this field")
    compare.add_argument("--metrics", type=_metrics, help="comma-separated fields (default: train_fps,"
                         "update_ms_median,seed_fps,eval_s_per_episode,peak_rss_mb)")
    plot = commands.add_parser("plot", help="the scaling curves of a sweep's lines, as a PNG")
    plot.add_argument("file", type=Path)
    plot.add_argument("--output", type=Path, required=True, help="the PNG to write")
    plot.add_argument("--metrics", type=_metrics, help="comma-separated fields, one row of panels each "
                      "(default: update_ms_median,sample_ms,peak_rss_mb)")
    sb3 = commands.add_parser("sb3", help="SAC on halfcheetah against Stable-Baselines3, side by side")
    sb3.add_argument("overrides", nargs="*", help="pixel_b2pd's side, e.g. precision=fp32")
    sb3.add_argument("--rounds", type=int, default=3)
    sb3.add_argument("--steps", type=int, default=500, help="training steps per round, each side")
    sb3.add_argument("--threads", type=int, default=1, help="PyTorch threads, both sides")
    sb3.add_argument("--output", type=Path, help="also append the JSON line to this file")
    return parser


def _write(line: dict, output: Path | None) -> None:
    text = json.dumps(line)
    print(text, flush=True)
    if output is not None:
        with open(output, "a") as f:
            f.write(text + "\n")


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.command == "sweep":
        from pixel_b2pd.bench import sweep

        return 1 if sweep.run(args.overrides, args.output, args.repeats, args.separately) else 0
    if args.command == "sb3":
        from pixel_b2pd.bench import sb3

        _write(sb3.compare(args.rounds, args.steps, args.overrides, args.threads), args.output)
        return 0
    from pixel_b2pd.bench import report

    if args.command == "compare":
        metrics = args.metrics or report.DEFAULT_METRICS
        if args.by:
            if len(args.files) != 1:
                raise SystemExit("compare --by FIELD takes one file.")
            print(report.compare_by(report.read_lines(args.files[0]), args.by, metrics))
        elif len(args.files) == 2:
            a, b = args.files
            print(report.compare_files(report.read_lines(a), report.read_lines(b), (a.stem, b.stem), metrics))
        else:
            raise SystemExit("compare takes two files (A.jsonl B.jsonl), or one file with --by FIELD.")
        return 0
    print(report.plot_scaling(report.read_lines(args.file), args.output, args.metrics or report.SCALING_METRICS))
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] in COMMANDS:
        sys.exit(main(sys.argv[1:]))
    from pixel_b2pd.bench.measure import main as measure_one

    measure_one()
