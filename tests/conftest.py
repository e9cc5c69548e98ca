"""Shared fixtures, hypothesis profiles, and numba's cache under pytest-xdist.

``HYPOTHESIS_PROFILE=ci`` (set by .ci/run) keeps the example counts modest and the run
deterministic; ``dev`` (default) is the same; ``thorough`` runs many more examples.

The suite runs on two processes (``-n 2`` in pyproject.toml's addopts; ``-n 0`` runs it in
one). numba's on-disk cache is not safe for two processes compiling the same functions at
once (numba issue 4807: an index entry of one process can name the data file the other
overwrote), so the workers never share it: the first worker (``gw0``) and the processes its
tests start use numba's usual cache (``__pycache__`` beside the sources, or
``$NUMBA_CACHE_DIR``), the one a run on one process or an example uses too; every other
worker, and the processes its tests start, a folder of its own, ``.pytest_cache/numba/gw1``
(``$NUMBA_CACHE_DIR/gw1`` when that is set), filled on its first run and reused after.
That folder is named after a hash of the package's sources
(``.pytest_cache/numba/<hash>/gw1``): numba's cache does not notice a change in a function
compiled into another file's (an inlined kernel, a callee whose signature changed), and a
stale entry there can run the old machine code against the new work-space layout.
"""

import hashlib
import os
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

def _sources_hash() -> str:
    """A short hash of every compiled module's source (haml/, games/, heuristics/)."""
    digest = hashlib.sha1()
    for folder in ("haml", "games", "heuristics"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


_WORKER = os.environ.get("PYTEST_XDIST_WORKER")  # set before this file is imported
if _WORKER and _WORKER != "gw0":
    _base = os.environ.get("NUMBA_CACHE_DIR") or str(ROOT / ".pytest_cache" / "numba")
    os.environ["NUMBA_CACHE_DIR"] = str(Path(_base) / _sources_hash() / _WORKER)
    if "numba" in sys.modules:  # numba reads its settings when first imported
        import numba.core.config

        numba.core.config.reload_config()

# --doctest-modules imports every module of tests/ for its docstrings: not the fuzz child
# script, whose module-level code builds its games (about 1 s in each worker)
collect_ignore = ["_fuzz_child.py"]

settings.register_profile("dev", max_examples=50, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=50, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))
