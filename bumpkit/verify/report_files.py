"""The report folder of a verification: its contact sheet and report.json."""

from __future__ import annotations

from pathlib import Path

from ..io.jsontext import json_bytes
from ..io.outputs import OutputSet, write_bytes_atomic
from ..render.contact import write_contact_sheet


def write_report_folder(report_dir, result, data: dict, *, force: bool = False, inputs=()) -> None:
    """``report_dir/contact_sheet.png`` (the views of ``result``) and ``report_dir/report.json``
    (``data``, undefined figures as null), the folder made if missing; published together
    (:class:`~bumpkit.io.outputs.OutputSet`): an error or a signal on the way leaves neither
    file and no new folder."""
    report_dir = Path(report_dir)
    path = report_dir / "report.json"
    with OutputSet(force=force, inputs=inputs) as outputs:
        write_contact_sheet(outputs.stage(report_dir / "contact_sheet.png"), result, force=force, inputs=inputs)
        write_bytes_atomic(outputs.stage(path), json_bytes(data, where=str(path), nulls=True), force=force,
                           inputs=inputs)
