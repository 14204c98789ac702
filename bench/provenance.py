"""Where a result came from: the engine commit it ran on and the parameters it ran with.

Every study ends with `stamp(...)`, which writes `<out>/<study>.meta.json` beside its CSVs and
PNGs: the engine commit (the last commit touching flame_sim/engine, and whether that tree had
uncommitted changes), the study's settings, each scene's ModelParameters, quick or full, the
machine and the time. The PNGs also carry the commit in a footer and in their PNG text.
`bench/stale.py` compares these stamps with the engine as it is now: by commit, and where the
commits differ by the engine's code fingerprint (`engine_fingerprint`), so that a change of
comments or docstrings alone leaves the results current.
"""
from __future__ import annotations

import ast
import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
from functools import lru_cache
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ENGINE_DIR = "flame_sim/engine"
META_SUFFIX = ".meta.json"


def _git(*args) -> str:
    out = _git_bytes(*args)
    return "" if out is None else out.decode(errors="replace").strip()


def _git_bytes(*args) -> bytes | None:
    """git's raw output, or None where git fails."""
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, timeout=20,
                              check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None


@lru_cache(maxsize=1)
def engine_commit() -> dict:
    """{'commit': full hash or 'unknown', 'short': 7 chars, 'dirty': bool} of flame_sim/engine
    (cached: a process runs on one engine)."""
    return _engine_commit_now()


def _engine_commit_now() -> dict:
    commit = _git("log", "-1", "--format=%H", "--", ENGINE_DIR) or "unknown"
    # only files git tracks or would track; numba caches and __pycache__ are ignored
    dirty = bool(_git("status", "--porcelain", "--", ENGINE_DIR))
    return {"commit": commit, "short": commit[:7], "dirty": dirty}


def _code_of(path: str, data: bytes) -> bytes:
    """What a file contributes to the fingerprint: a Python file's syntax tree without its
    docstrings (comments are not in the tree), any other file as it is."""
    if not path.endswith(".py"):
        return data
    try:
        tree = ast.parse(data)
    except (SyntaxError, ValueError):
        return data
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            body[0] = ast.Pass()
    return ast.dump(tree).encode()


def code_fingerprint(files: dict) -> str:
    """sha256 over {path: bytes} as _code_of reads each file, in path order."""
    h = hashlib.sha256()
    for path in sorted(files):
        h.update(path.encode() + b"\0" + hashlib.sha256(_code_of(path, files[path])).digest())
    return h.hexdigest()


@lru_cache(maxsize=64)
def engine_fingerprint(commit: str | None = None) -> str | None:
    """The code fingerprint of flame_sim/engine at `commit`, or of the working tree (tracked
    and not-ignored files) with None; None where git cannot say (a commit a shallow clone
    lacks)."""
    if commit is None:
        names = _git("ls-files", "--cached", "--others", "--exclude-standard", "--",
                     ENGINE_DIR).splitlines()
        files = {}
        for name in names:
            path = REPO / name
            if path.is_file():
                files[name] = path.read_bytes()
        return code_fingerprint(files) if files else None
    names = _git("ls-tree", "-r", "--name-only", commit, "--", ENGINE_DIR).splitlines()
    if not names:
        return None
    files = {}
    for name in names:
        files[name] = _git_bytes("show", f"{commit}:{name}")
        if files[name] is None:
            return None
    return code_fingerprint(files)


def engine_label(info: dict | None = None) -> str:
    info = info or engine_commit()
    return info["short"] + ("+dirty" if info.get("dirty") else "")


def study_commit(study: str) -> str:
    """The last commit touching the study's script or the shared bench helpers."""
    return _git("log", "-1", "--format=%H", "--", f"bench/{study}.py", "bench/common.py",
                "bench/stats.py", "bench/observe.py") or "unknown"


def machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def scene_parameters(names) -> dict:
    """Each named scene's ModelParameters; with no scene, the defaults the study started from
    (its own overrides are in its settings and CSV rows)."""
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.model import ModelParameters
    if not names:
        return {"defaults": ModelParameters().as_dict()}
    return {name: load_scene(name).parameters.as_dict() for name in names}


def stamp(out, study: str, files, quick: bool, settings: dict | None = None,
          scenes=()) -> list:
    """Write <out>/<study>.meta.json naming `files`; returns files plus the meta's path.

    Files that an earlier run of the same study listed but this run did not write are
    removed, so no orphan of an older version of the study is left looking current."""
    out = Path(out)
    names = [Path(f).name for f in files]
    meta_path = out / f"{study}{META_SUFFIX}"
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text()).get("files", [])
        except (OSError, ValueError):
            old = []
        for name in old:
            if name not in names and (out / name).is_file():
                (out / name).unlink()
    info = engine_commit()
    meta = {
        "study": study,
        "engine_commit": info["commit"],
        "engine_dirty": info["dirty"],
        "study_commit": study_commit(study),
        "quick": bool(quick),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "machine": machine(),
        "settings": _jsonable(settings or {}),
        "parameters": _jsonable(scene_parameters(scenes)),
        "files": names,
    }
    meta_path.write_text(json.dumps(meta, indent=1) + "\n")
    return [Path(f) for f in files] + [meta_path]


def read_stamps(results_dir) -> dict:
    """{file name: its study's meta dict} for every file some meta under results_dir names."""
    stamps = {}
    for meta_path in sorted(Path(results_dir).glob(f"*{META_SUFFIX}")):
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, ValueError):
            continue
        for name in meta.get("files", []):
            stamps[name] = meta
    return stamps


# Records about engines, not results of one: bench/equivalence.py's proofs that two engine
# codes give the same output.
NOT_RESULTS = ("equivalence.json",)


def results_files(results_dir) -> list:
    """Every results file (not a meta, not a record of NOT_RESULTS, not hidden) under
    results_dir, sorted."""
    return sorted(p for p in Path(results_dir).iterdir()
                  if p.is_file() and not p.name.startswith(".")
                  and not p.name.endswith(META_SUFFIX) and p.name not in NOT_RESULTS)


def figure_footer(fig, quick: bool | None = None):
    """The engine commit in small print at the bottom right of a figure."""
    text = f"engine {engine_label()}"
    if quick:
        text += "  (--quick: smoke-test sizes, not a result)"
    fig.text(0.995, 0.003, text, ha="right", va="bottom", fontsize=6, color="0.4")


def png_metadata() -> dict:
    info = engine_commit()
    return {"Software": "flame_sim bench",
            "Comment": f"engine_commit={info['commit']} engine_dirty={info['dirty']}"}
