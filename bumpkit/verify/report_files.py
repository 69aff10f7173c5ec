"""The report folder of a verification: its contact sheet and report.json."""

from __future__ import annotations

from pathlib import Path

from ..io.jsontext import json_bytes
from ..io.outputs import write_bytes_atomic
from ..render.contact import write_contact_sheet


def write_report_folder(report_dir, result, data: dict, *, force: bool = False, inputs=()) -> None:
    """``report_dir/contact_sheet.png`` (the views of ``result``) and ``report_dir/report.json``
    (``data``, undefined figures as null), the folder made if missing."""
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    write_contact_sheet(report_dir / "contact_sheet.png", result, force=force, inputs=inputs)
    path = report_dir / "report.json"
    write_bytes_atomic(path, json_bytes(data, where=str(path), nulls=True), force=force, inputs=inputs)
