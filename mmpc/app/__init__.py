"""The application: specs, building from a spec, task runners, the thesis reports, the robustness study, the CLI.

It imports the library (:mod:`mmpc.robot`, :mod:`mmpc.control`, :mod:`mmpc.sim`, ...); the library never imports
it. The shipped specs and URDFs are its package data (:mod:`mmpc.app.resources`).
"""

__all__: list[str] = []
