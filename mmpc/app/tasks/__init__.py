"""Task runners beyond the joint task: each module registers its runner in :data:`mmpc.app.experiment.RUNNERS`.

``base_task`` (``[task] kind = "base"``, thesis chapter 3) and ``chapter3`` (its reproduction report). The
modules are imported on demand by :func:`mmpc.app.experiment.run_spec`, so this package imports nothing.
"""

__all__: list[str] = []
