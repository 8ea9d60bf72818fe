"""How the kernels are compiled: numba's cache, and the options of array helpers.

Every kernel module takes ``njit`` (and ``NO_REFCOUNT``) from here, so that
the cache below is set up before its first function is decorated; importing
the package alone loads no numba (granpipe.kernels).

numba keys a cached function by its own file, not by the files of the
functions it calls or inlines, nor by the module constants it compiles in: an
edit of recorders.py would leave verlet.py's cached variants, with the old
recorders compiled in, in use. So the cache lives in a folder named after a
digest of every kernel source and of physics.py (whose Hertz constants the
contact law compiles in): any edit compiles afresh, and any checkout or copy
of the same sources, wherever it lies, finds its cache again (numba alone
would key it by the folder's path as well). The root is NUMBA_CACHE_DIR where
set (the workflow sets results/.numba), else the user's cache folder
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

from numba import njit  # noqa: F401  (the kernels' njit, for use once the set-up below has run)
from numba.core import caching as _numba_caching
from numba.core import config as _numba_config
from numba.core.cpu import CPUTargetOptions

KERNEL_DIR = Path(__file__).parent
PACKAGE_DIR = KERNEL_DIR.parent
COMPILED_IN = (PACKAGE_DIR / "physics.py",)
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


def _use_cache_folder(digest: str) -> str | None:
    """Point numba at the cache folder; the digest folder where it is used."""
    if os.environ.get("GRANPIPE_KERNEL_PROFILE", "") == "1":
        folder = tempfile.mkdtemp(prefix="granpipe-profiled-kernels-")
        atexit.register(shutil.rmtree, folder, True)
        _numba_config.CACHE_DIR = folder
        return None
    folder = cache_root() / f"kernels-{digest}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # not writable: numba's own default
    if not os.access(folder, os.W_OK):
        return None
    # read by numba when each @njit(cache=True) below is decorated
    _numba_config.CACHE_DIR = str(folder)
    return str(folder)


def _share_cache_between_copies(digest_folder: str, digest: str) -> None:
    """numba files a function's cache under a hash of its source folder's path, so
    a second checkout, a worktree or a test's copy of the package compiled
    everything again (the event kernel alone takes about a minute). The digest
    folder already names the kernel sources' content, so in it the compiled
    functions of every copy of the package share one cache: a locator without the
    path, whose freshness stamp for a kernel is that digest (a kernel inlines the
    others) and elsewhere numba's own stamp of the file."""
    base = getattr(_numba_caching, "UserProvidedCacheLocator", None) \
        or getattr(_numba_caching, "_UserProvidedCacheLocator", None)
    impl = getattr(_numba_caching, "CacheImpl", None) or getattr(_numba_caching, "_CacheImpl", None)
    if base is None or not hasattr(impl, "_locator_classes"):
        return  # another numba layout: its own path-keyed locators apply

    class SourcesDigestLocator(base):
        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            folder = Path(py_file).parent.relative_to(PACKAGE_DIR)
            self._cache_path = str(Path(digest_folder) / ("" if folder == Path("kernels") else folder))

        def get_source_stamp(self):
            return digest if Path(self._py_file).parent == KERNEL_DIR else super().get_source_stamp()

        @classmethod
        def from_function(cls, py_func, py_file):
            if PACKAGE_DIR not in Path(py_file).parents or _numba_config.CACHE_DIR != digest_folder:
                return None
            return super().from_function(py_func, py_file)

    impl._locator_classes = [SourcesDigestLocator, *impl._locator_classes]


_digest = sources_digest()
_digest_folder = _use_cache_folder(_digest)
if _digest_folder:
    _share_cache_between_copies(_digest_folder, _digest)


# Kernel helpers that take arrays are compiled without numba's reference
# counting (_nrt=False): otherwise every call, inlined or not, increfs and
# decrefs each array argument with an atomic instruction, which cost more than
# a step's arithmetic (two follow_wall_force calls a step took 70 of the
# reference kernel's 107 ns). They allocate nothing and keep no reference past
# the call, so the caller's references suffice; LLVM still inlines them.
# _nrt is numba's own, undocumented switch (numba 0.68 has it); a release
# without it compiles them with reference counting: slower, same results.
NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
