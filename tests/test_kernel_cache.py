"""Compiled kernels are cached per version of the kernel sources (granpipe.kernels)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from granpipe import kernels


def test_digest_changes_with_any_kernel_source(tmp_path):
    for name in ("verlet.py", "recorders.py"):
        (tmp_path / name).write_text(f"# {name}\n")
    before = kernels.sources_digest(tmp_path)
    assert kernels.sources_digest(tmp_path) == before  # a re-read is no change
    (tmp_path / "recorders.py").write_text("# recorders.py, edited\n")
    assert kernels.sources_digest(tmp_path) != before


def test_cache_root_prefers_numba_cache_dir(tmp_path):
    assert kernels.cache_root({"NUMBA_CACHE_DIR": str(tmp_path)}) == tmp_path
    assert kernels.cache_root({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "granpipe" / "numba"


def test_kernels_compile_into_the_digest_folder(tmp_path):
    """A fresh process with NUMBA_CACHE_DIR caches the kernels under
    kernels-<digest of the sources>, not next to the sources."""
    code = ("from numba.core import config; import granpipe.kernels.verlet; "
            "from granpipe.kernels import sources_digest; print(config.CACHE_DIR, sources_digest())")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert Path(out[0]) == tmp_path / f"kernels-{out[1]}"
    assert out[1] == kernels.sources_digest()


def _compile_in_copy(copy: Path, cache: Path) -> dict:
    """Compile a small cached kernel from a copy of the package in a fresh process:
    numba's cache hits and misses, and the folder it cached in."""
    code = ("import json; from granpipe.kernels.contact import ramp_collision_coefficients as f; "
            "f(0.9); s = f.stats; "
            "print(json.dumps({'hits': sum(s.cache_hits.values()), 'misses': sum(s.cache_misses.values()), "
            "'path': s.cache_path}))")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(copy))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=copy)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_copies_of_the_sources_share_one_cache(tmp_path):
    """Two copies of the package at other paths, with other modification times,
    share the compiled kernels: the second copy loads what the first compiled (numba
    alone keys its cache by the source folder's path, so each checkout, worktree
    and test copy compiled everything again)."""
    package = Path(kernels.__file__).parents[1]
    for name in ("a", "b"):
        shutil.copytree(package, tmp_path / name / "granpipe", ignore=shutil.ignore_patterns("__pycache__"),
                        copy_function=shutil.copyfile)   # new modification times
    first = _compile_in_copy(tmp_path / "a", tmp_path / "cache")
    second = _compile_in_copy(tmp_path / "b", tmp_path / "cache")
    assert (first["misses"], first["hits"]) == (1, 0)
    assert (second["misses"], second["hits"]) == (0, 1)
    assert Path(first["path"]) == Path(second["path"]) == tmp_path / "cache" / f"kernels-{kernels.sources_digest()}"


def test_an_edited_copy_compiles_afresh(tmp_path):
    """A copy whose kernel sources differ does not load the other's kernels."""
    package = Path(kernels.__file__).parents[1]
    for name in ("a", "b"):
        shutil.copytree(package, tmp_path / name / "granpipe", ignore=shutil.ignore_patterns("__pycache__"))
    with open(tmp_path / "b" / "granpipe" / "kernels" / "contact.py", "a") as f:
        f.write("\n# edited\n")
    _compile_in_copy(tmp_path / "a", tmp_path / "cache")
    edited = _compile_in_copy(tmp_path / "b", tmp_path / "cache")
    assert (edited["misses"], edited["hits"]) == (1, 0)
