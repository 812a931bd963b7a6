"""The built-in controller kinds, one module each, each registering in :data:`mmpc.app.registry.CONTROLLERS`:
:mod:`.laws` (``fl-mpc``, ``fl-lq``, ``fl-pd``), :mod:`.pid`, :mod:`.cmpc` (``fl-cmpc``) and :mod:`.custom`
(``package.module:ClassName``). :mod:`.keys` holds the keys several kinds share."""

__all__: list[str] = []
