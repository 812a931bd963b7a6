"""mkdocs hooks of the site (mkdocs.yml ``hooks:``).

Units in brackets follow brackets in the docstrings and the generated pages (``[x, y] [m]``, ``τ [N m]``);
Python-Markdown reads ``[text] [id]``, with a space, as a reference link, and mkdocs-autorefs then reports
every such unit as a missing cross-reference. Here a reference takes its ``[id]`` right after ``[text]``.
"""

from __future__ import annotations

import re

from mkdocs_autorefs import AutorefsInlineProcessor


def on_config(config):  # type: ignore[no-untyped-def]
    AutorefsInlineProcessor.RE_LINK = re.compile(r"\[([^\]]*)\]", re.DOTALL | re.UNICODE)
    return config
