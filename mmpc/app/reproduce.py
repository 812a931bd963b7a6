"""``mmpc reproduce CHAPTER``: a thesis chapter's tables next to mmpc's numbers (docs/reproduction.md).

Chapter 2 lives in :mod:`mmpc.app.reports.chapter2`; chapters 3 and 4 in ``mmpc.app.reports.chapter3`` /
``mmpc.app.reports.chapter4`` (each imported only when asked for).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from mmpc.errors import MmpcError

#: chapter -> (module, report function)
_REPORTS = {
    "chapter2": ("mmpc.app.reports.chapter2", "chapter2_report"),
    "chapter3": ("mmpc.app.reports.chapter3", "chapter3_report"),
    "chapter4": ("mmpc.app.reports.chapter4", "chapter4_report"),
}
CHAPTERS = tuple(_REPORTS)


def reproduce(chapter: str, json_output: bool = False) -> str:
    """The report of ``chapter`` as plain text, or as one JSON object when ``json_output``.

    Raises:
        MmpcError: an unknown chapter.
    """
    if chapter not in _REPORTS:
        raise MmpcError(f"unknown chapter {chapter!r} (one of {', '.join(CHAPTERS)})")
    module, name = _REPORTS[chapter]
    return getattr(importlib.import_module(module), name)(json_output)


#: The comparisons each chapter overlays: label -> spec (Figs. 2.14-2.18: MPC vs LQ of sect. 2.4.2; the base's
#: predictive law vs the PD of Yamamoto and Yun, Figs. 3.10-3.16; chapter 4's decoupled vs coupled controllers).
OVERLAYS = {
    "chapter2": {"MPC": "thesis_2dof_mpc_97nm.toml", "LQ": "thesis_2dof_lq.toml"},
    "chapter3": {"MPC": "thesis_ddmr_mpc.toml", "PD": "thesis_ddmr_pd.toml"},
    "chapter4": {"decoupled": "thesis_mmr_6dof.toml", "coupled": "thesis_mmr_6dof.toml"},
}


def write_overlays(chapter: str, out_dir: Path, formats: tuple[str, ...] = ("png", "svg")) -> list[Path]:
    """Run the chapter's compared controllers on the same task and write the overlay figures."""
    from mmpc.app.experiment import run_spec
    from mmpc.app.resources import specs_dir
    from mmpc.app.spec import load_spec
    from mmpc.viz.figures import write_comparison

    if chapter not in OVERLAYS:
        raise MmpcError(f"unknown chapter {chapter!r} (one of {', '.join(OVERLAYS)})")
    root = specs_dir()
    results = {}
    for label, name in OVERLAYS[chapter].items():
        sets = ['controller.model="coupled"'] if label == "coupled" else []
        results[label] = run_spec(load_spec(root / name, sets))
    return write_comparison(results, out_dir, formats)
