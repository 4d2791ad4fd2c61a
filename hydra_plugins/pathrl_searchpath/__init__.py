"""The user's own config directories ahead of pathrl's shipped configs (:mod:`pathrl.config`).

Hydra runs every :class:`hydra.plugins.search_path_plugin.SearchPathPlugin` it discovers in the
``hydra_plugins`` namespace package (and the ``hydra.plugins`` entry points) for every app; this one
changes only the search paths whose primary config is pathrl's (``pkg://pathrl.conf``).
"""
