"""Put the user's config directories before pathrl's shipped ``pathrl/conf`` in Hydra's search path."""

from __future__ import annotations

from hydra.core.config_search_path import ConfigSearchPath, SearchPathQuery
from hydra.plugins.search_path_plugin import SearchPathPlugin


class PathrlSearchPathPlugin(SearchPathPlugin):
    """``$PATHRL_CONFIG_DIR`` (``os.pathsep``-separated) and ``./conf`` are searched first, in that order."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        from pathrl.config import is_pathrl_source, user_config_dirs

        main = next((e for e in search_path.get_path() if e.provider == "main"), None)
        if main is None or not is_pathrl_source(main.path):
            return
        for directory in user_config_dirs():
            search_path.prepend(provider="pathrl-user", path=f"file://{directory}", anchor=SearchPathQuery("main"))
