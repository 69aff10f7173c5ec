"""A batch's results on one page: ``bumpkit review REPORT -o review.html``.

The page is one self-contained HTML file (no network, no CDN: it works offline and on an
intranet) made from the JSON report ``bumpkit batch --report`` writes. One card per task,
in the report's order: the task's name, step and operation, its status, the verify verdict
with its figures (the failing views named), the glTF validator's counts, its warnings and
message, wall time and peak memory, and its image outputs (PNG, JPEG, WebP) linked
relative to the page and lazy-loaded (``loading="lazy"``, so 5,000 cards open fast); a
file the report names that is not there any more is a "missing" badge, never a broken
image. Other outputs (GLB, JSON) are links.

Without JavaScript every card is shown, in order. With it, a toolbar filters (status:
failed, warnings; step), sorts (name, time, memory) and searches (name and message):
native form controls, so the keyboard works, and the cards are shown or hidden by one
pass over them (no DOM built per keystroke).

Everything that comes from the report (names, messages, paths) is escaped: a task named
``<script>`` is text on the page.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path

from ..errors import InputError

#: largest report read (a 10,000-task report is a few MiB)
MAX_REPORT_BYTES = 256 << 20
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp")
#: thumbnails are drawn this wide (CSS pixels); the files are linked at full size
THUMB_PX = 160


def load_report(path) -> dict:
    """The batch report at ``path`` (a report.json, or a folder holding one), checked.

    Raises
    ------
    InputError
        Missing, not a regular file, too large, not JSON, or not a batch report (an older
        version's or another tool's file: no ``tasks`` list of records).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "report.json"
    if not p.exists():
        raise InputError(f"{p}: no batch report here (write one with bumpkit batch RECIPE --report FILE)")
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
    return data


def _e(value) -> str:
    return html.escape("" if value is None else str(value), quote=True)


def _href(target: str, page_dir: Path) -> str:
    """``target`` (a path from the report) relative to the page, as a URL path."""
    rel = os.path.relpath(Path(target).resolve(), page_dir.resolve())
    return html.escape(Path(rel).as_posix(), quote=True)


def _verify(v: dict | None) -> str:
    if not v:
        return ""
    pooled = v.get("pooled") or {}
    figures = (f"mean {pooled['mean_deg']:.2f}°, p95 {pooled['p95_deg']:.2f}°"
               if isinstance(pooled.get("mean_deg"), (int, float)) and isinstance(pooled.get("p95_deg"), (int, float))
               else "")
    verdict = "PASS" if v.get("passed") else "FAIL"
    worst = [w for w in v.get("views") or () if isinstance(w, dict) and isinstance(w.get("mean_deg"), (int, float))]
    views = "".join(f"<li>{_e(w.get('view'))}: mean {w['mean_deg']:.2f}°</li>" for w in worst)
    return (f'<p class="verify {verdict.lower()}">verify <b>{verdict}</b> {_e(figures)}</p>'
            + (f"<details><summary>views</summary><ul>{views}</ul></details>" if views else ""))


def _validator(found: dict | None) -> str:
    if not found:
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


def _outputs(outputs: dict, page_dir: Path) -> str:
    images, links = [], []
    for path in outputs or {}:
        name = _e(Path(path).name)
        if not Path(path).is_file():
            links.append(f'<span class="missing" title="{_e(path)}">{name} (missing)</span>')
        elif Path(path).suffix.lower() in IMAGE_SUFFIXES:
            href = _href(path, page_dir)
            images.append(f'<a href="{href}"><img src="{href}" alt="{name}" loading="lazy" '
                          f'width="{THUMB_PX}" height="{THUMB_PX}"></a>')
        else:
            links.append(f'<a href="{_href(path, page_dir)}">{name}</a>')
    return (f'<div class="thumbs">{"".join(images)}</div>' if images else "") + \
        (f'<p class="files">{" · ".join(links)}</p>' if links else "")


def _card(r: dict, page_dir: Path) -> str:
    status = str(r.get("status") or "unknown")
    failed = status == "failed" or (isinstance(r.get("verify"), dict) and r["verify"].get("passed") is False)
    warnings = [str(w) for w in r.get("warnings") or ()]
    wall = r.get("wall_s") if isinstance(r.get("wall_s"), (int, float)) else 0.0
    rss = r.get("peak_rss_mib") if isinstance(r.get("peak_rss_mib"), (int, float)) else 0.0
    message = str(r.get("message") or "")
    search = f"{r.get('task')} {r.get('step')} {message}".lower()
    attrs = (f'data-name="{_e(r.get("task"))}" data-step="{_e(r.get("step"))}" data-failed="{int(failed)}" '
             f'data-warned="{int(bool(warnings))}" data-wall="{wall}" data-rss="{rss}" data-search="{_e(search)}"')
    warn = "".join(f"<li>{_e(w)}</li>" for w in warnings)
    return (f'<article class="card{" failed" if failed else ""}" {attrs}>'
            f'<h2>{_e(r.get("task"))}</h2>'
            f'<p class="meta">step {_e(r.get("step"))} ({_e(r.get("op"))}) · <span class="status">{_e(status)}</span>'
            f' · {wall:.2f} s · {rss:.0f} MiB</p>'
            + _verify(r.get("verify")) + _validator(r.get("validator"))
            + (f'<ul class="warnings">{warn}</ul>' if warn else "")
            + (f'<pre class="message">{_e(message)}</pre>' if message and status == "failed" else "")
            + _outputs(r.get("outputs") or {}, page_dir) + "</article>")


_STYLE = """
body{font:14px/1.4 system-ui,sans-serif;margin:0;background:#f4f4f4;color:#222}
header{position:sticky;top:0;background:#fff;border-bottom:1px solid #ccc;padding:8px 16px;z-index:1}
header form{display:flex;gap:12px;flex-wrap:wrap;align-items:center}
main{display:grid;grid-template-columns:repeat(auto-fill,minmax(360px,1fr));gap:12px;padding:16px}
.card{background:#fff;border:1px solid #ccc;border-radius:6px;padding:8px 12px}
.card.failed{border-color:#c00;box-shadow:0 0 0 2px #fcc}
.card h2{font-size:15px;margin:0 0 4px;word-break:break-all}
.meta{color:#555;margin:0}.verify.pass b{color:#070}.verify.fail b{color:#c00}
.warnings{color:#850;padding-left:18px}.missing{color:#c00}
.thumbs img{margin:2px;background:#ddd;width:160px;height:160px;object-fit:contain}
pre{white-space:pre-wrap}
"""

_SCRIPT = """
(function(){
  var cards = Array.prototype.slice.call(document.querySelectorAll('article.card'));
  var main = document.querySelector('main'), form = document.getElementById('filters');
  var count = document.getElementById('count');
  function apply(){
    var show = form.show.value, step = form.step.value, q = form.q.value.toLowerCase(), key = form.sort.value;
    var n = 0;
    cards.forEach(function(c){
      var ok = (show === 'all' || (show === 'failed' && c.dataset.failed === '1') ||
                (show === 'warnings' && c.dataset.warned === '1')) &&
               (step === '' || c.dataset.step === step) && (q === '' || c.dataset.search.indexOf(q) >= 0);
      c.hidden = !ok; if (ok) n++;
    });
    var sorted = cards.slice();
    if (key === 'wall' || key === 'rss') sorted.sort(function(a, b){ return b.dataset[key] - a.dataset[key]; });
    else if (key === 'name') sorted.sort(function(a, b){ return a.dataset.name < b.dataset.name ? -1 : 1; });
    var frag = document.createDocumentFragment();
    sorted.forEach(function(c){ frag.appendChild(c); });
    main.appendChild(frag);
    count.textContent = n + ' of ' + cards.length + ' shown';
  }
  form.addEventListener('input', apply); form.addEventListener('change', apply);
  form.hidden = false; apply();
})();
"""


def review_html(report: dict, page_dir, *, title: str | None = None) -> str:
    """The review page (a str of HTML) for a :func:`load_report` report, its links relative to ``page_dir``."""
    page_dir = Path(page_dir)
    tasks = report.get("tasks") or []
    summary = report.get("summary") if isinstance(report.get("summary"), dict) else {}
    counts = summary.get("counts") if isinstance(summary.get("counts"), dict) else {}
    steps = sorted({str(t.get("step")) for t in tasks if t.get("step") is not None})
    title = title or f"bumpkit review: {summary.get('recipe', 'batch')}"
    head = (f"{len(tasks)} tasks · " + ", ".join(f"{_e(v)} {_e(k)}" for k, v in counts.items())
            + (f" · {summary['wall_s']:.1f} s" if isinstance(summary.get("wall_s"), (int, float)) else ""))
    options = "".join(f'<option value="{_e(s)}">{_e(s)}</option>' for s in steps)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width\"><title>{_e(title)}</title>"
            f"<style>{_STYLE}</style></head><body><header><h1>{_e(title)}</h1><p>{head}</p>"
            '<form id="filters" hidden onsubmit="return false">'
            '<label>show <select name="show"><option value="all">all</option>'
            '<option value="failed">failed only</option><option value="warnings">with warnings</option>'
            f'</select></label><label>step <select name="step"><option value="">every step</option>{options}'
            '</select></label><label>sort <select name="sort"><option value="report">report order</option>'
            '<option value="name">name</option><option value="wall">time</option><option value="rss">memory</option>'
            '</select></label><label>search <input name="q" type="search"></label>'
            '<output id="count"></output></form></header><main>'
            + "".join(_card(t, page_dir) for t in tasks)
            + f"</main><script>{_SCRIPT}</script></body></html>\n")
