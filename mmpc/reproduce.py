"""``mmpc reproduce CHAPTER``: a thesis chapter's tables next to mmpc's numbers (docs/reproduction.md).

Chapter 2 lives in :mod:`mmpc.reproduce_ch2`; chapters 3 and 4 in ``mmpc.tasks.chapter3`` /
``mmpc.tasks.chapter4`` (imported only when asked for, so a missing chapter does not break the others).
"""

from __future__ import annotations

import importlib

from mmpc.errors import MmpcError

CHAPTERS = ("chapter2", "chapter3", "chapter4")
_LATER = {"chapter3": "chapter3_report", "chapter4": "chapter4_report"}


def reproduce(chapter: str, json_output: bool = False) -> str:
    """The report of ``chapter`` as plain text, or as one JSON object when ``json_output``.

    Raises:
        MmpcError: an unknown chapter, or a chapter whose report is not available yet.
    """
    if chapter not in CHAPTERS:
        raise MmpcError(f"unknown chapter {chapter!r} (one of {', '.join(CHAPTERS)})")
    if chapter == "chapter2":
        from mmpc.reproduce_ch2 import chapter2_report

        return chapter2_report(json_output)
    try:
        module = importlib.import_module(f"mmpc.tasks.{chapter}")
    except ModuleNotFoundError as exc:
        if exc.name not in (f"mmpc.tasks.{chapter}", "mmpc.tasks"):
            raise
        raise MmpcError(f"{chapter} report is not available yet") from None
    report = getattr(module, _LATER[chapter], None)
    if report is None:
        raise MmpcError(f"{chapter} report is not available yet")
    return report(json_output)
