"""numba kernels: integrators and recorders over arrays (see layout.py).

numba keys a cached function by its own file's modification time, not by the
files of the functions it calls or inlines, nor by the module constants it
compiles in: an edit of recorders.py would leave verlet.py's cached variants,
with the old recorders compiled in, in use. So the cache lives in a folder
named after a digest of every kernel source and of physics.py (whose Hertz
constants the contact law compiles in): any edit compiles afresh, and a
checkout that leaves the sources as they were finds its cache again. The root is NUMBA_CACHE_DIR where set (the
workflow sets results/.numba), else the user's cache folder
($XDG_CACHE_HOME or ~/.cache)/granpipe/numba; where neither is writable,
numba's own default applies. A profiled build (GRANPIPE_KERNEL_PROFILE=1,
:mod:`granpipe.kernels.probes`) compiles its probes' counter address in, so it
caches in a folder of its own process and never reaches the shared cache.
"""

import atexit
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from numba.core import config as _numba_config
from numba.core.cpu import CPUTargetOptions

KERNEL_DIR = Path(__file__).parent
COMPILED_IN = (KERNEL_DIR.parent / "physics.py",)
"""Sources outside the kernel folder whose values the kernels compile in."""


def sources_digest(folder: Path = KERNEL_DIR, compiled_in: tuple[Path, ...] = COMPILED_IN) -> str:
    """SHA-256 (16 hex digits) of the names and contents of folder's *.py files
    and of the ``compiled_in`` files."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")) + list(compiled_in):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root(environ=os.environ) -> Path:
    """Where compiled kernels are cached, before the sources' digest."""
    if environ.get("NUMBA_CACHE_DIR"):
        return Path(environ["NUMBA_CACHE_DIR"])
    user_cache = environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(user_cache) / "granpipe" / "numba"


def _use_cache_folder() -> None:
    if os.environ.get("GRANPIPE_KERNEL_PROFILE", "") == "1":
        folder = tempfile.mkdtemp(prefix="granpipe-profiled-kernels-")
        atexit.register(shutil.rmtree, folder, True)
        _numba_config.CACHE_DIR = folder
        return
    folder = cache_root() / f"kernels-{sources_digest()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # not writable: numba's own default
    if os.access(folder, os.W_OK):
        # read by numba when each @njit(cache=True) below is decorated
        _numba_config.CACHE_DIR = str(folder)


_use_cache_folder()


# Kernel helpers that take arrays are compiled without numba's reference
# counting (_nrt=False): otherwise every call, inlined or not, increfs and
# decrefs each array argument with an atomic instruction, which cost more than
# a step's arithmetic (two follow_wall_force calls a step took 70 of the
# reference kernel's 107 ns). They allocate nothing and keep no reference past
# the call, so the caller's references suffice; LLVM still inlines them.
# _nrt is numba's own, undocumented switch (numba 0.68 has it); a release
# without it compiles them with reference counting: slower, same results.
NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
