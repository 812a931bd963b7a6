"""The thesis chapters' reproduction reports (``mmpc reproduce CHAPTER``), one module per chapter.

Imported on demand, so this package imports nothing.
"""

__all__: list[str] = []
