"""Rendering: static HTML animations of recorded motions (meshcat)."""

from mmpc.viz.html import HtmlExport, export_html
from mmpc.viz.protocol import RunResult

__all__ = ["HtmlExport", "RunResult", "export_html"]
