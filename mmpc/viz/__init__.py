"""Rendering: static HTML animations of recorded motions (meshcat)."""

from mmpc.viz.html import HtmlExport, export_html

__all__ = ["HtmlExport", "export_html"]
