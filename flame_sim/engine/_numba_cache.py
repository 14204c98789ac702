"""Keep numba's on-disk cache consistent across engine modules.

numba keys a cached function on its own source file only, yet a cached caller embeds the
compiled code of the callees it inlined from other files: after an edit of neighbors.py, the
cached step in simulation.py would still run the old search (and mixing versions has crashed).
So the cache is stamped with a hash of all engine sources and dropped when they change.
"""
import hashlib
import os
from pathlib import Path

import numba
from numba.core.caching import UserProvidedCacheLocator

from .threads import PARALLEL

_PACKAGE = Path(__file__).resolve().parent
_STAMP = "engine_sources.sha256"
# the modules with compiled code (front ends are left out: editing them needs no recompile)
_COMPILED = ("kernels.py", "neighbors.py", "sph.py", "combustion.py", "resampling.py",
             "simulation.py", "particles.py", "threads.py", "layout.py", "step.py",
             "ghost_air.py", "emission.py", "models/paper.py", "models/physical.py")


def _cache_dirs():
    """(directories numba may cache this package in, the stamp file). Beside the sources, or
    under numba's cache directory (NUMBA_CACHE_DIR, or the parallel build's: threads.py) in
    one folder per source folder, named as numba names it."""
    root = numba.config.CACHE_DIR  # NUMBA_CACHE_DIR, or the parallel build's (threads.py)
    if not root:
        cache = _PACKAGE / "__pycache__"
        return [cache, _PACKAGE / "models" / "__pycache__"], cache / _STAMP
    root = Path(root)
    tag = hashlib.sha1(str(_PACKAGE).encode()).hexdigest()[:12]
    # numba's own name for each source folder's cache (numba 0.68: <folder>_<sha1 of its
    # path>, e.g. engine_1b65..., models_28e1...); matching "flame_sim" in the path missed
    # them once the engine moved into flame_sim/engine/, and stale callers ran old callees
    dirs = {root / UserProvidedCacheLocator.get_suitable_cache_subpath(str(_PACKAGE / name))
            for name in _COMPILED}
    dirs.add(root / str(_PACKAGE).lstrip(os.sep))
    return sorted(dirs), root / f"{_PACKAGE.name}_{tag}_{_STAMP}"


def ensure_consistent_cache():
    digest = hashlib.sha256()
    digest.update(f"parallel={PARALLEL}".encode())  # serial and parallel builds differ
    for name in _COMPILED:
        digest.update(name.encode())
        digest.update((_PACKAGE / name).read_bytes())
    dirs, stamp = _cache_dirs()
    try:
        if stamp.read_text() == digest.hexdigest():
            return
    except OSError:
        pass
    try:
        for cache in dirs:
            for entry in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
                entry.unlink(missing_ok=True)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass  # a read-only install: numba then falls back to compiling in memory
