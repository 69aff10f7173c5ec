"""``bumpkit review REPORT -o review.html``: a batch's results on one page (:mod:`bumpkit.batch.review`).

Thin layer: read the report -> build the page -> write it atomically -> one summary line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..batch.review import load_report, review_html
from ..io.outputs import check_output, write_bytes_atomic


def register(sub) -> None:
    r = sub.add_parser(
        "review", help="a batch's results on one HTML page (cards, verdicts, images, filters)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Write one self-contained HTML page for a batch's JSON report (`bumpkit batch RECIPE "
                    "--report FILE`): a card per task with its status, verify verdict and figures, validator "
                    "counts, warnings, time, memory and image outputs (lazy-loaded, linked relative to the "
                    "page). Works offline; filters, sorting and search need JavaScript, the cards do not.")
    r.add_argument("report", type=Path, metavar="REPORT",
                   help="the batch report (report.json, or a folder holding one)")
    r.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.html", help="the page to write")
    r.add_argument("--title", default=None, help="page title (default: the recipe's path)")
    r.add_argument("-f", "--force", action="store_true", help="overwrite an existing page")
    r.set_defaults(func=run_review)


def run_review(args) -> int:
    report_path = args.report / "report.json" if args.report.is_dir() else args.report
    check_output(args.output, force=args.force, inputs=[report_path])
    report = load_report(report_path)
    page = review_html(report, args.output.resolve().parent, title=args.title)
    write_bytes_atomic(args.output, page.encode("utf-8"), force=args.force, inputs=[report_path])
    tasks = report["tasks"]
    failed = sum(1 for t in tasks if t.get("status") == "failed")
    print(f"wrote {args.output} ({len(tasks)} tasks, {failed} failed; {len(page) / 1e6:.2f} MB)", file=sys.stderr)
    return 0
