"""``bumpkit review DIR -o review.html``: a batch's results on one page (:mod:`bumpkit.batch.review`).

Thin layer: find and read the report -> build the page and copy its viewer -> write -> one summary line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..batch.review import find_report, group_by_asset, load_report, write_review


def register(sub) -> None:
    r = sub.add_parser(
        "review", help="a batch's results on one HTML page (cards, verdicts, images, filters, 3D view)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Write one HTML page for a batch's results: a card per asset with its tasks' status, "
                    "verify verdict and figures, validator counts, warnings, time, memory and image previews "
                    "(lazy-loaded, linked to the full files relative to the page), filters, sorting and search, "
                    "and a 3D view of its GLB (three.js, copied next to the page into bumpkit-viewer/; "
                    "served over HTTP). Works offline; filters and the 3D view need JavaScript, the cards do not.")
    r.add_argument("report", type=Path, metavar="DIR|REPORT",
                   help="a batch output folder (its report.json, or the report among its top .json files), "
                        "or the report file")
    r.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.html", help="the page to write")
    r.add_argument("--title", default=None, help="page title (default: the recipe's path)")
    r.add_argument("-f", "--force", action="store_true", help="overwrite an existing page")
    r.set_defaults(func=run_review)


def run_review(args) -> int:
    report_path = find_report(args.report)
    report = load_report(report_path)
    size = write_review(report, args.output, force=args.force, inputs=[report_path], title=args.title)
    tasks = report["tasks"]
    failed = sum(1 for t in tasks if t.get("status") == "failed")
    print(f"wrote {args.output} ({len(group_by_asset(tasks))} assets, {len(tasks)} tasks, {failed} failed; "
          f"{size / 1e6:.2f} MB)", file=sys.stderr)
    return 0
