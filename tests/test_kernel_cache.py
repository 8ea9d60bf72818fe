"""Compiled kernels are cached per version of the kernel sources (granpipe.kernels.compiled)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from granpipe.kernels import compiled


def test_digest_changes_with_any_kernel_source(tmp_path):
    for name in ("verlet.py", "recorders.py"):
        (tmp_path / name).write_text(f"# {name}\n")
    before = compiled.sources_digest(tmp_path)
    assert compiled.sources_digest(tmp_path) == before  # a re-read is no change
    (tmp_path / "recorders.py").write_text("# recorders.py, edited\n")
    assert compiled.sources_digest(tmp_path) != before


def test_cache_root_prefers_numba_cache_dir(tmp_path):
    assert compiled.cache_root({"NUMBA_CACHE_DIR": str(tmp_path)}) == tmp_path
    assert compiled.cache_root({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "granpipe" / "numba"


def test_kernels_compile_into_the_digest_folder(tmp_path):
    """A fresh process with NUMBA_CACHE_DIR caches the kernels under
    kernels-<digest of the sources>, not next to the sources."""
    code = ("from numba.core import config; import granpipe.kernels.verlet; "
            "from granpipe.kernels.compiled import sources_digest; print(config.CACHE_DIR, sources_digest())")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert Path(out[0]) == tmp_path / f"kernels-{out[1]}"
    assert out[1] == compiled.sources_digest()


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
    package = Path(compiled.__file__).parents[1]
    for name in ("a", "b"):
        shutil.copytree(package, tmp_path / name / "granpipe", ignore=shutil.ignore_patterns("__pycache__"),
                        copy_function=shutil.copyfile)   # new modification times
    first = _compile_in_copy(tmp_path / "a", tmp_path / "cache")
    second = _compile_in_copy(tmp_path / "b", tmp_path / "cache")
    assert (first["misses"], first["hits"]) == (1, 0)
    assert (second["misses"], second["hits"]) == (0, 1)
    assert Path(first["path"]) == Path(second["path"]) == tmp_path / "cache" / f"kernels-{compiled.sources_digest()}"


def test_an_edited_copy_compiles_afresh(tmp_path):
    """A copy whose kernel sources differ does not load the other's kernels."""
    package = Path(compiled.__file__).parents[1]
    for name in ("a", "b"):
        shutil.copytree(package, tmp_path / name / "granpipe", ignore=shutil.ignore_patterns("__pycache__"))
    with open(tmp_path / "b" / "granpipe" / "kernels" / "contact.py", "a") as f:
        f.write("\n# edited\n")
    _compile_in_copy(tmp_path / "a", tmp_path / "cache")
    edited = _compile_in_copy(tmp_path / "b", tmp_path / "cache")
    assert (edited["misses"], edited["hits"]) == (1, 0)


# Imports numba once, then each module that mentions njit or numba in a child forked from
# that state, so that each is the first granpipe module its process decorates
# from (a module that decorated before the cache set-up would be caught only
# there). Prints {module: {function: cache folder, or "inline" for an uncached
# inline="always" helper, or None}}.
_EACH_MODULE_FIRST = r"""
import importlib, json, os, sys
from pathlib import Path
import numba
from numba.core.dispatcher import Dispatcher
from numba.core.caching import NullCache

package = Path(sys.argv[1])
names = sorted(".".join(("granpipe",) + p.relative_to(package).with_suffix("").parts)
               for p in package.rglob("*.py") if "njit" in p.read_text() or "numba" in p.read_text())
found = {}
for name in names:
    read, write = os.pipe()
    if os.fork() == 0:
        os.close(read)
        module = importlib.import_module(name.removesuffix(".__init__"))
        out = {}
        for attr, value in vars(module).items():
            if isinstance(value, Dispatcher) and value.py_func.__module__ == module.__name__:
                if not isinstance(value._cache, NullCache):
                    out[attr] = value._cache.cache_path
                else:
                    out[attr] = "inline" if value.targetoptions.get("inline") == "always" else None
        os.write(write, json.dumps(out).encode())
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as pipe:
        text = pipe.read()
    os.wait()
    found[name] = json.loads(text) if text else "failed to import"
print(json.dumps(found))
"""


def test_every_compiled_function_caches_in_the_digest_folder(tmp_path):
    """Each module that compiles, imported first in a fresh process, caches every
    function in the sources-digest folder (analysis/ in its subfolder): a module
    that took numba's njit, decorating before granpipe.kernels.compiled set the
    cache up, would cache under numba's path-keyed folders and compile again in
    every copy."""
    package = Path(compiled.__file__).parents[1]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    env.pop("GRANPIPE_KERNEL_PROFILE", None)
    out = subprocess.run([sys.executable, "-c", _EACH_MODULE_FIRST, str(package)], env=env, capture_output=True,
                         text=True, check=True).stdout
    found = json.loads(out.strip().splitlines()[-1])
    digest_folder = tmp_path / f"kernels-{compiled.sources_digest()}"
    functions = {f"{module}.{name}": where for module, names in found.items() for name, where in names.items()}
    assert {"granpipe.kernels.event.run_event", "granpipe.kernels.verlet.run_verlet",
            "granpipe.kernels.contact.ramp_collision_coefficients"} <= set(functions)
    assert any(name.startswith("granpipe.analysis.steady.") for name in functions)
    elsewhere = {name: where for name, where in functions.items() if where != "inline"
                 and (where is None or digest_folder not in (Path(where), *Path(where).parents))}
    assert elsewhere == {}
    # only the profiling probes are inlined without a cache of their own
    assert {name.rsplit(".", 1)[0] for name, where in functions.items() if where == "inline"} \
        <= {"granpipe.kernels.probes"}


def test_the_memory_estimate_loads_no_numba_nor_xarray():
    """granpipe.resources also runs in the workflow's parse step, which imports nothing heavy."""
    code = ("import sys; import granpipe.resources, granpipe.kernels.layout\n"
            "from granpipe.resources import estimate_memory; from granpipe.scene import Scene\n"
            "estimate_memory(Scene().replace(observables={'trajectory_windows': [[990, 1000]]}), 500)\n"
            "print([m for m in ('numba', 'xarray', 'numpy', 'netCDF4') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
