"""Puts a report's tables, as its report.sh prints them, into the page they belong to.

Usage, from anywhere: ``python docs/results/update_page.py REPORT [--check]``, REPORT one of the B2PD study's
stages (1, 1_100k, 2, 2_100k, 3: ``b2pd_study/report.sh STAGE``, into b2pd_study.md) or ``baselines``
(``baselines/report.sh``, into baselines/README.md). The page holds each report's tables between two marker
lines, ``<!-- report.sh REPORT: begin -->`` and ``<!-- report.sh REPORT: end -->`` (HTML comments: they do not
show): what lies between is replaced by report.sh's output, each ``### `` title a ``#### `` heading, so the
prose about the tables goes outside the markers. With ``--check`` the page is not written: the command fails,
naming the tables that differ, when the page's tables are not the committed runs' (the test suite runs it,
so a run collected without its tables, or a change to the tables' format, shows there). The figures are left
alone (report.sh's TABLES_ONLY): ``bash <report.sh> [STAGE]`` remakes them.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
STUDY_STAGES = ("1", "1_100k", "2", "2_100k", "3")
# Each report: its page and the command that prints its tables.
REPORTS = {**{stage: (HERE / "b2pd_study.md", ["bash", str(HERE / "b2pd_study" / "report.sh"), stage])
              for stage in STUDY_STAGES},
           "baselines": (HERE / "baselines" / "README.md", ["bash", str(HERE / "baselines" / "report.sh")])}


def markers(report: str) -> tuple[str, str]:
    return f"<!-- report.sh {report}: begin -->", f"<!-- report.sh {report}: end -->"


def titled(lines: list[str], prefix: str) -> dict[str, list[str]]:
    """Each title (a line starting with ``prefix``) and the lines under it, up to the next title."""
    sections: dict[str, list[str]] = {}
    title = None
    for line in lines:
        if line.startswith(prefix):
            title = line[len(prefix):]
            sections[title] = []
        elif title is not None:
            sections[title].append(line)
    return sections


def splice(page: str, name: str, report: str) -> tuple[str, list[str]]:
    """The page with report ``name``'s tables replaced by ``report`` (what its report.sh printed), and the
    titles of the tables that changed, appeared or went."""
    lines = page.splitlines()
    begin, end = markers(name)
    for marker in (begin, end):
        if lines.count(marker) != 1:
            raise ValueError(f"the page has {lines.count(marker)} lines '{marker}', not one: report {name}'s "
                             f"tables go between '{begin}' and '{end}'")
    first, last = lines.index(begin) + 1, lines.index(end)
    if first > last:
        raise ValueError(f"the page has '{end}' before '{begin}'")
    new = report.strip("\n").splitlines()
    if new and not new[0].startswith("### "):
        raise ValueError(f"report {name} printed {new[0]!r} before its first '### ' title")
    new = [f"#{line}" if line.startswith("### ") else line for line in new]
    old_tables, new_tables = titled(lines[first:last], "#### "), titled(new, "#### ")
    changed = [title for title in dict.fromkeys([*new_tables, *old_tables])
               if old_tables.get(title) != new_tables.get(title)]
    lines[first:last] = new
    return "\n".join(lines) + "\n", changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("report", choices=REPORTS)
    parser.add_argument("--check", action="store_true", help="fail if the page's tables differ; write nothing")
    args = parser.parse_args(argv)
    path, command = REPORTS[args.report]
    page_name = path.relative_to(HERE.parents[1])
    made = subprocess.run(command, stdout=subprocess.PIPE, text=True, env={**os.environ, "TABLES_ONLY": "1"})
    if made.returncode:
        print(f"update_page.py: '{' '.join(command[1:])}' failed (exit {made.returncode}; its message is above); "
              f"{page_name} is left as it was.", file=sys.stderr)
        return 2
    report = made.stdout
    original = path.read_text()
    try:
        page, changed = splice(original, args.report, report)
    except ValueError as error:
        print(f"update_page.py: {page_name}: {error}", file=sys.stderr)
        return 2
    if args.check:
        if page != original:
            print(f"{page_name}: report {args.report}'s tables are not the committed runs' (they differ in: "
                  f"{'; '.join(changed) or 'the lines between the tables'}). Run 'python "
                  f"{Path(__file__).relative_to(HERE.parents[1])} {args.report}' to update them, then read the "
                  f"prose around them.", file=sys.stderr)
            return 1
        return 0
    path.write_text(page)
    print(f"{page_name}: report {args.report}: " + (f"updated {'; '.join(changed)}" if page != original
                                                    else "unchanged"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
