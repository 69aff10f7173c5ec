"""A batch's results on one page: ``bumpkit review DIR -o review.html`` and ``bumpkit batch --review``.

The page is one HTML file made from the batch report (:mod:`bumpkit.batch.report`), with one
card per *asset*: the tasks whose chain of ``@STEP`` inputs starts at the same source file
(Spot's tangents, render, verification and bake are one card). A card shows each task's step,
status, time and peak memory in a table, the verify verdict with its figures and the failing
views marked, the glTF validator's counts, warnings and messages, and the image outputs (normal
map, baked maps, renders, contact sheets) as the small previews the batch made
(:mod:`bumpkit.batch.thumbnails`), lazy-loaded (``loading="lazy"``) and linked to the full files
relative to the page. A file the report names that is not there any more is a "missing" badge,
never a broken image. Other outputs (GLB, JSON) are links.

Without JavaScript every card is shown, in order; the page needs no network (no CDN: it works
offline and on an intranet). With it, a toolbar filters (failed only, with warnings, by recipe
step), sorts (name, time, memory) and searches (names and messages) over native form controls,
so the keyboard works; one pass sets ``hidden`` on each card (no DOM built per keystroke) and
the cards are reordered only when the sort key changes. A card with a GLB has a "3D view"
button: three.js, shipped with bumpkit (``bumpkit/batch/viewer/three``, its version and license
in ``VERSION.md`` and ``LICENSE`` there), is copied next to the page in ``bumpkit-viewer/`` and
loaded on demand, one view at a time (:file:`viewer/viewer.js`). Browsers load JavaScript
modules only over HTTP, so the 3D view needs the page served (``python3 -m http.server``);
everything else works from ``file:``.

Everything that comes from the report (names, messages, paths) is escaped: a task named
``<script>`` is text on the page.
"""

from __future__ import annotations

import html
import json
import os
from importlib import resources
from pathlib import Path

from ..errors import InputError
from ..io.jsontext import json_text
from ..io.outputs import check_output, write_bytes_atomic
from .report import REPORT_FORMAT
from .thumbnails import IMAGE_SUFFIXES, make_thumbnails, real_path, thumbnail_path

#: largest report read (a 10,000-task report is a few MiB)
MAX_REPORT_BYTES = 256 << 20
#: the folder next to the page that holds the 3D viewer's files
VIEWER_DIR = "bumpkit-viewer"
#: previews are drawn this wide (CSS pixels); the files are linked at full size
THUMB_PX = 160
#: what a browser shows (a TIFF or EXR without a preview is a link)
BROWSER_IMAGES = (".png", ".jpg", ".jpeg", ".webp")
#: reports looked at in a batch output folder that has no report.json
MAX_CANDIDATES = 32


def find_report(path) -> Path:
    """The report file for ``path``: a report file itself, or a batch output folder's report.

    In a folder: ``report.json``, else the one ``*.json`` at its top that is a batch report.

    Raises
    ------
    InputError
        Nothing there, or a folder holding no batch report.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file or folder")
    if not p.is_dir():
        return p
    if (p / "report.json").exists():
        return p / "report.json"
    for candidate in sorted(p.glob("*.json"))[:MAX_CANDIDATES]:
        try:
            load_report(candidate)
        except InputError:
            continue
        return candidate
    what = "a batch output folder" if (p / ".bumpkit-manifest.json").exists() else "a folder"
    raise InputError(f"{p}: {what} without a batch report (write one with bumpkit batch RECIPE "
                     f"--report {p / 'report.json'}, or make the page then with --review)")


def load_report(path) -> dict:
    """The batch report at ``path`` (a report file, or a folder holding one: :func:`find_report`), checked.

    A report of an older version (no ``format``, tasks without ``asset``) is read: its cards are
    one per task. One of a newer format is refused.

    Raises
    ------
    InputError
        Missing, not a regular file, too large, not JSON, not a batch report (no ``tasks`` list
        of records) or of a newer format.
    """
    p = find_report(path)
    if not p.is_file():
        raise InputError(f"{p}: not a regular file")
    if p.stat().st_size > MAX_REPORT_BYTES:
        raise InputError(f"{p}: report larger than {MAX_REPORT_BYTES >> 20} MiB")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise InputError(f"{p}: not a JSON batch report") from None
    tasks = data.get("tasks") if isinstance(data, dict) else None
    if not isinstance(tasks, list) or not all(isinstance(t, dict) and "task" in t for t in tasks):
        raise InputError(f"{p}: not a batch report of this version (no list of task records)")
    fmt = data.get("format", 1)
    if not isinstance(fmt, int) or fmt > REPORT_FORMAT:
        raise InputError(f"{p}: a batch report of format {fmt!r}, newer than this bumpkit reads "
                         f"({REPORT_FORMAT}); review it with the bumpkit that wrote it")
    return data


def _e(value) -> str:
    return html.escape("" if value is None else str(value), quote=True)


def _href(target, page_dir: str) -> str:
    """``target`` (a path from the report) relative to the page's folder (a :func:`real_path`), as an
    escaped URL path."""
    rel = os.path.relpath(real_path(target), page_dir)
    return html.escape(rel if os.sep == "/" else Path(rel).as_posix(), quote=True)


def _num(value, default: float = 0.0) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else default


def _verify(v, step) -> str:
    if not isinstance(v, dict):
        return ""
    pooled = v.get("pooled") if isinstance(v.get("pooled"), dict) else {}
    figures = (f"mean {_num(pooled['mean_deg']):.2f}°, p95 {_num(pooled['p95_deg']):.2f}°"
               if isinstance(pooled.get("mean_deg"), (int, float)) and isinstance(pooled.get("p95_deg"), (int, float))
               else "")
    verdict = "PASS" if v.get("passed") else "FAIL"
    threshold = v.get("threshold_deg")
    rows = []
    for w in v.get("views") or ():
        if not isinstance(w, dict) or not isinstance(w.get("mean_deg"), (int, float)):
            continue
        bad = bool(w.get("failed")) if "failed" in w else (
            bool(w.get("judged")) and isinstance(threshold, (int, float)) and w["mean_deg"] > threshold)
        p95 = f", p95 {w['p95_deg']:.2f}°" if isinstance(w.get("p95_deg"), (int, float)) else ""
        rows.append(f'<li{" class=bad" if bad else ""}>{_e(w.get("view"))}: mean {w["mean_deg"]:.2f}°{p95}'
                    + (" <b>FAIL</b>" if bad else "") + ("" if w.get("judged", True) else " (not judged)") + "</li>")
    crit = f' title="{_e(v.get("criterion"))}"' if v.get("criterion") else ""
    return (f'<div class="verify {verdict.lower()}"><p{crit}>{_e(step)}: verify <b>{verdict}</b> {_e(figures)}</p>'
            + (f'<ul class="views">{"".join(rows)}</ul>' if rows else "") + "</div>")


def _validator(found) -> str:
    if not isinstance(found, dict):
        return ""
    parts = []
    for path, counts in found.items():
        if not isinstance(counts, dict):
            continue
        if "not_run" in counts:
            parts.append(f"{_e(Path(path).name)}: validator not run")
        else:
            parts.append(f"{_e(Path(path).name)}: {_e(counts.get('errors'))} errors, "
                         f"{_e(counts.get('warnings'))} warnings")
    return f'<p class="validator">{"; ".join(parts)}</p>' if parts else ""


def _image(path: str, step, page_dir: str, root: str | None) -> str:
    """A preview linked to the full image (the preview the batch made, else the image itself)."""
    src = path
    if root is not None:
        try:
            thumb = str(thumbnail_path(path, root))
        except ValueError:  # not under the output root
            thumb = None
        if thumb is not None and os.path.isfile(thumb):
            src = thumb
    if os.path.splitext(src)[1].lower() not in BROWSER_IMAGES:
        return ""
    href, name = _href(path, page_dir), _e(os.path.basename(path))
    return (f'<figure><a href="{href}"><img src="{_href(src, page_dir)}" alt="{_e(step)}: {name}" '
            f'loading="lazy" decoding="async" width="{THUMB_PX}" height="{THUMB_PX}"></a>'
            f"<figcaption>{name}</figcaption></figure>")


def _files(r: dict, page_dir: str, root: str | None) -> tuple[list[str], list[str], list[str]]:
    """(figures, links, (href, escaped name) of each GLB) of one task's outputs."""
    images, links, glbs = [], [], []
    outputs = r.get("outputs") if isinstance(r.get("outputs"), dict) else {}
    for out in outputs:
        path = str(out)
        name, suffix = _e(os.path.basename(path)), os.path.splitext(path)[1].lower()
        if not os.path.isfile(path):
            links.append(f'<span class="missing" title="{_e(path)}">{name} (missing)</span>')
        elif suffix in IMAGE_SUFFIXES and (figure := _image(path, r.get("step"), page_dir, root)):
            images.append(figure)
        else:
            href = _href(path, page_dir)
            links.append(f'<a href="{href}">{name}</a>')
            if suffix == ".glb":
                glbs.append((href, name))
    return images, links, glbs


def _measured(value, fmt: str, unit: str, status: str) -> str:
    """A task's time or memory; a dash where it was not measured (a skipped task did not run)."""
    if status == "skipped" or not isinstance(value, (int, float)) or isinstance(value, bool):
        return "–"
    return f"{value:{fmt}} {unit}"


def _task_failed(r: dict) -> bool:
    return r.get("status") == "failed" or (isinstance(r.get("verify"), dict) and r["verify"].get("passed") is False)


def _card(asset: str, records: list[dict], page_dir: str, root: str | None) -> str:
    failed = any(_task_failed(r) for r in records)
    warnings = [str(w) for r in records for w in r.get("warnings") or ()]
    wall = sum(_num(r.get("wall_s")) for r in records)
    rss = max(_num(r.get("peak_rss_mib")) for r in records)
    steps = [str(r.get("step")) for r in records]
    messages = [str(r.get("message") or "") for r in records]
    search = " ".join([asset, *(str(r.get("task")) for r in records), *steps, *messages]).lower()
    rows, figures, glbs, extra = [], [], [], []
    for r in records:
        images, links, glb = _files(r, page_dir, root)
        figures += images
        glbs += glb
        status = str(r.get("status") or "unknown")
        rows.append(f'<tr{" class=bad" if _task_failed(r) else ""}><td>{_e(r.get("step"))} ({_e(r.get("op"))})</td>'
                    f"<td>{_e(status)}</td><td>{_measured(r.get('wall_s'), '.2f', 's', status)}</td>"
                    f"<td>{_measured(r.get('peak_rss_mib'), '.0f', 'MiB', status)}</td>"
                    f"<td>{' · '.join(links)}</td></tr>")
        extra.append(_verify(r.get("verify"), r.get("step")) + _validator(r.get("validator")))
        if r.get("message") and status == "failed":
            extra.append(f'<pre class="message">{_e(r.get("step"))}: {_e(r.get("message"))}</pre>')
    warn = "".join(f"<li>{_e(w)}</li>" for w in dict.fromkeys(warnings))
    view = "".join(f'<button type="button" class="view3d" data-glb="{href}" data-name="{_e(asset)}: {name}" hidden>'
                   f"3D view{f' of {name}' if len(glbs) > 1 else ''}</button>" for href, name in glbs)
    attrs = (f'data-name="{_e(asset.lower())}" data-steps="{_e(" " + " ".join(steps) + " ")}" '
             f'data-failed="{int(failed)}" data-warned="{int(bool(warnings))}" data-wall="{wall:.4f}" '
             f'data-rss="{rss:.1f}" data-search="{_e(search)}"')
    return (f'<article class="card{" failed" if failed else ""}" {attrs}><h2>{_e(asset)}</h2>'
            f'<p class="meta">{len(records)} task{"s" if len(records) != 1 else ""} · '
            f'<b class="status">{"FAILED" if failed else "ok"}</b> · {wall:.2f} s · peak {rss:.0f} MiB {view}</p>'
            '<table class="tasks"><thead><tr><th scope="col">step</th><th scope="col">status</th>'
            '<th scope="col">time</th><th scope="col">peak memory</th><th scope="col">files</th></tr></thead>'
            f'<tbody>{"".join(rows)}</tbody></table>' + "".join(extra)
            + (f'<ul class="warnings">{warn}</ul>' if warn else "")
            + (f'<div class="thumbs">{"".join(figures)}</div>' if figures else "") + "</article>")


def group_by_asset(tasks: list[dict]) -> dict[str, list[dict]]:
    """Task records by asset (the source at the start of their chain), in report order; an older
    report's records, which name no asset, one per task."""
    groups: dict[str, list[dict]] = {}
    for t in tasks:
        groups.setdefault(str(t.get("asset") or t.get("task")), []).append(t)
    return groups


def _package_text(name: str) -> str:
    return resources.files("bumpkit").joinpath("batch", "viewer", name).read_text(encoding="utf-8")


def review_html(report: dict, page_dir, *, title: str | None = None) -> str:
    """The review page (a str of HTML) for a :func:`load_report` report, its links relative to ``page_dir``."""
    page_dir = os.path.realpath(page_dir)
    tasks = report.get("tasks") or []
    summary = report.get("summary") if isinstance(report.get("summary"), dict) else {}
    counts = summary.get("counts") if isinstance(summary.get("counts"), dict) else {}
    root = os.path.dirname(summary["manifest"]) if isinstance(summary.get("manifest"), str) else None
    groups = group_by_asset(tasks)
    steps = list(dict.fromkeys(str(t.get("step")) for t in tasks if t.get("step") is not None))
    title = title or f"bumpkit review: {summary.get('recipe', 'batch')}"
    head = (f"{len(groups)} assets, {len(tasks)} tasks · " + ", ".join(f"{_e(v)} {_e(k)}" for k, v in counts.items())
            + (f" · {summary['wall_s']:.1f} s" if isinstance(summary.get("wall_s"), (int, float)) else ""))
    if report.get("format", 1) < 2:
        head += " · a report of an older bumpkit: one card per task"
    options = "".join(f'<option value="{_e(s)}">{_e(s)}</option>' for s in steps)
    imports = json_text({"imports": {"three": f"./{VIEWER_DIR}/three/build/three.module.min.js",
                                     "three/addons/": f"./{VIEWER_DIR}/three/examples/jsm/"}}, where="import map")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width\"><title>{_e(title)}</title>"
            f'<style>{_package_text("review.css")}</style><script type="importmap">{imports}</script>'
            f"</head><body><header><h1>{_e(title)}</h1><p>{head}</p>"
            '<form id="filters" hidden onsubmit="return false">'
            '<label>show <select name="show"><option value="all">all</option>'
            '<option value="failed">failed only</option><option value="warnings">with warnings</option>'
            f'</select></label><label>step <select name="step"><option value="">every step</option>{options}'
            '</select></label><label>sort <select name="sort"><option value="report">report order</option>'
            '<option value="name">name</option><option value="wall">time</option><option value="rss">memory</option>'
            '</select></label><label>search <input name="q" type="search"></label>'
            '<output id="count" aria-live="polite"></output></form></header>'
            '<dialog id="viewer" aria-label="3D view"><form method="dialog" class="bar"><b id="viewer-name"></b> '
            '<label><input type="checkbox" name="normalmap" checked> normal map</label> '
            '<label><input type="checkbox" name="frames"> tangent frames</label> '
            '<label><input type="checkbox" name="checker"> UV checker</label> '
            '<label><input type="checkbox" name="wireframe"> wireframe</label> '
            '<button value="close">close</button></form><div id="viewer-canvas"></div>'
            '<p id="viewer-status" role="status"></p></dialog><main>'
            + "".join(_card(asset, records, page_dir, root) for asset, records in groups.items())
            + f'</main><script>{_package_text("review.js")}</script></body></html>\n')


def copy_viewer(page_dir) -> Path:
    """Copy the 3D viewer (``viewer.js`` and the vendored three.js files) to ``page_dir/bumpkit-viewer``.

    Files already there with the same bytes are left alone; these are bumpkit's own files,
    so others are replaced.
    """
    target = Path(page_dir) / VIEWER_DIR
    source = resources.files("bumpkit").joinpath("batch", "viewer")
    todo = [(source.joinpath("viewer.js"), target / "viewer.js")]
    stack = [(source.joinpath("three"), target / "three")]
    while stack:
        src, dst = stack.pop()
        for item in src.iterdir():
            if item.is_dir():
                stack.append((item, dst / item.name))
            elif not item.name.endswith(".py"):
                todo.append((item, dst / item.name))
    for src, dst in todo:
        data = src.read_bytes()
        if dst.is_file() and not dst.is_symlink() and dst.read_bytes() == data:
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(dst, data, force=True)
    return target


def fill_thumbnails(report: dict) -> int:
    """Make the previews a report's images lack (tasks an earlier run made without them); how many."""
    summary = report.get("summary") if isinstance(report.get("summary"), dict) else {}
    if not isinstance(summary.get("manifest"), str):
        return 0
    root = Path(summary["manifest"]).parent
    todo = []
    for t in report.get("tasks") or ():
        for out in t.get("outputs") or {}:
            path = Path(str(out))
            try:
                if path.suffix.lower() in IMAGE_SUFFIXES and not thumbnail_path(path, root).is_file():
                    todo.append(path)
            except ValueError:
                continue
    return len(make_thumbnails(todo, root))


def write_review(report: dict, page, *, force: bool = False, inputs=(), title: str | None = None) -> int:
    """Write the review page of ``report`` to ``page`` and its 3D viewer next to it; the page's size in bytes."""
    page = Path(page)
    check_output(page, force=force, inputs=inputs)
    data = review_html(report, page.resolve().parent, title=title).encode("utf-8")
    copy_viewer(page.resolve().parent)
    write_bytes_atomic(page, data, force=force, inputs=inputs)
    return len(data)
