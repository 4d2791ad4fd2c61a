"""pathrl's Optuna sweeper as a Hydra plugin: ``python -m pathrl.train -m hydra/sweeper=optuna``.

Hydra finds it as it finds every plugin, by scanning the ``hydra_plugins`` namespace package
(this directory has no ``hydra_plugins/__init__.py``) for :class:`hydra.plugins.plugin.Plugin`
subclasses; the class is :class:`~hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper`,
the ``_target_`` of ``conf/hydra/sweeper/optuna.yaml``. The sweep itself is in
:mod:`pathrl.sweep` (docs/sweeps.md).
"""
