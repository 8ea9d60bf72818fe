"""Compiled kernels are cached per version of the kernel sources (granpipe.kernels)."""

import os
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
