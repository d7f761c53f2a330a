"""The disk cache of compiled code: where it lives, what may be loaded from it, how an entry is kept whole.

Generated modules (kernels, simulation steps, the loop) are Python files
``k<key>.py`` in one directory, with numba's index (a pickle: code that gets
loaded) and machine code beside them in ``__pycache__``.  Loading them is
running code, so:

* **One place, private.**  The directory is ``RNE_CACHE_DIR/kernels``
  (default ``$XDG_CACHE_HOME/rne/kernels`` or ``~/.cache/rne/kernels``),
  created with mode 0700; a directory or file that another user can write, or
  that is not the user's own, is never loaded from.  numba's own choice of a
  cache location (``NUMBA_CACHE_DIR``, ``~/.cache/numba`` when the directory
  is not writable, ``NUMBA_CACHE_LOCATOR_CLASSES``) is overridden while rne's
  modules load: their index and machine code go next to the module in the
  checked directory, nowhere else.  A cache directory that cannot be written
  (read-only) is reported as unused (`CacheWarning`) and the code compiled in
  memory, never silently written elsewhere.
* **Verified.**  Each entry carries a manifest ``k<key>.sha256`` with the
  SHA-256 of each of its files, written last and atomically (a temporary
  file, then a rename).  Before an entry is loaded its files are checked
  against it: a missing manifest, a file that differs or a file it does not
  list means the entry is deleted and rebuilt, never trusted.  (A bit flipped
  in numba's machine code can otherwise crash the process or give wrong
  numbers.)
* **Bounded.**  At most `MAX_ENTRIES` entries are kept; beyond that the least
  recently used are deleted (``RNE_CACHE_ENTRIES`` sets the bound).
* **Atomic.**  Files are written to a temporary name and renamed, so
  concurrent processes never see half a module; a compile interrupted (also
  by Ctrl-C) leaves no half-built module in ``sys.modules``.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import re
import stat
import sys
import tempfile
import threading
import warnings
from pathlib import Path
from types import ModuleType

__all__ = ["CacheWarning", "cache_dir", "on_disk", "load_module", "seal", "MAX_ENTRIES", "LOCK"]

#: Guards loading and compiling generated modules in this process.
LOCK = threading.RLock()


class CacheWarning(RuntimeWarning):
    """The compiled-kernel cache was not used (unsafe permissions, not writable, or a damaged entry)."""


def env_count(name, default):
    """A positive count from the environment variable ``name``; ``default`` when unset or not a number."""
    try:
        return max(1, int(os.environ.get(name, str(default))))
    except ValueError:
        return default


#: The most entries (generated modules with their machine code) the disk cache
#: keeps; the least recently used beyond it are deleted.  An entry is 50 kB to
#: 2 MB; ``RNE_CACHE_ENTRIES`` overrides the bound.
MAX_ENTRIES = env_count("RNE_CACHE_ENTRIES", 2000)

#: What a generated module's key may be: it names a module and a file.
_KEY = re.compile(r"[0-9a-z]{1,64}")


# ------------------------------------------------------------------ where
def cache_dir():
    """The private cache directory, created if needed; None if it is not safe or not writable.

    Returns
    -------
    pathlib.Path or None
    """
    root = os.environ.get("RNE_CACHE_DIR")
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(base, "rne")
    path = Path(root) / "kernels"
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        (path / "__pycache__").mkdir(mode=0o700, exist_ok=True)
    except OSError as err:
        _warn_once(f"cannot create the kernel cache {path} ({err}); compiling in memory")
        return None
    for p in (path.parent, path, path / "__pycache__"):
        if not _private(p):
            _warn_once(f"the kernel cache {p} is writable by other users (or not owned by you): not loading "
                       "compiled code from it; compiling in memory (set RNE_CACHE_DIR to a private directory)")
            return None
    for p in (path, path / "__pycache__"):
        if not os.access(p, os.W_OK | os.X_OK):
            _warn_once(f"the kernel cache {p} is not writable: not used; compiling in memory "
                       "(set RNE_CACHE_DIR to a writable private directory)")
            return None
    return path


def _private(path):
    """``path`` belongs to this user and no one else can write it."""
    try:
        st = os.stat(path)
    except OSError:
        return True                                    # not there yet: nothing to trust
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return False
    return not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


_WARNED = set()


def _warn_once(message):
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, CacheWarning, stacklevel=4)


def on_disk(key, function="one"):
    """A compiled module of this key (with ``function`` compiled) is in the (safe) disk cache."""
    directory = cache_dir()
    return directory is not None and (directory / f"k{key}.py").exists() and \
        (directory / f"k{key}.sha256").exists() and \
        any((directory / "__pycache__").glob(f"k{key}.{function}-*.nbi"))


# ------------------------------------------------------------------ numba's cache, kept here
@contextlib.contextmanager
def _numba_caches_beside_the_module():
    """While rne's modules load, numba caches next to the module file only (``__pycache__``), nowhere else.

    numba picks a location per function: ``NUMBA_CACHE_DIR`` first, then the
    ``__pycache__`` beside the source, then the user-wide ``~/.cache/numba``;
    ``NUMBA_CACHE_LOCATOR_CLASSES`` replaces the list.  For rne's modules
    only the second is acceptable (the checked directory).  Raises
    RuntimeError when this numba offers no way to say so.
    """
    from numba.core import caching, config

    saved = {}
    if hasattr(config, "CACHE_LOCATOR_CLASSES"):
        saved["CACHE_LOCATOR_CLASSES"] = config.CACHE_LOCATOR_CLASSES
        config.CACHE_LOCATOR_CLASSES = "InTreeCacheLocator"
    elif hasattr(caching, "CacheImpl") and hasattr(caching, "InTreeCacheLocator"):
        saved["locators"] = caching.CacheImpl._locator_classes
        caching.CacheImpl._locator_classes = [caching.InTreeCacheLocator]
    else:
        raise RuntimeError("this numba has no known way to choose its cache location")
    saved["CACHE_DIR"], config.CACHE_DIR = config.CACHE_DIR, ""
    try:
        yield
    finally:
        config.CACHE_DIR = saved["CACHE_DIR"]
        if "CACHE_LOCATOR_CLASSES" in saved:
            config.CACHE_LOCATOR_CLASSES = saved["CACHE_LOCATOR_CLASSES"]
        else:
            caching.CacheImpl._locator_classes = saved["locators"]


# ------------------------------------------------------------------ an entry: files and manifest
def _files(directory, key):
    """The files of an entry (the module and numba's files), sorted."""
    return [directory / f"k{key}.py", *sorted((directory / "__pycache__").glob(f"k{key}.*"))]


def _manifest_text(directory, key):
    lines = []
    for p in _files(directory, key):
        if p.exists():
            lines.append(f"{hashlib.sha256(p.read_bytes()).hexdigest()}  {p.relative_to(directory).as_posix()}")
    return "\n".join(lines) + "\n"


def seal(key):
    """Write the manifest of entry ``key`` anew (after numba added machine code to it, e.g. a lazy compile)."""
    directory = cache_dir()
    if directory is None or not (directory / f"k{key}.py").exists():
        return
    with LOCK, _entry_lock(directory, key):
        _write(directory / f"k{key}.sha256", _manifest_text(directory, key))


def _vouched(directory, key):
    """Keep of an entry only what its manifest vouches for: False (and the entry deleted) if it is not whole.

    A file the manifest does not list (numba's output of a compile that was
    not sealed, or a planted file) is deleted; a listed file that is missing
    or differs, or a missing or unsafe manifest, deletes the whole entry.
    """
    manifest = directory / f"k{key}.sha256"
    try:
        listed = dict(line.split("  ", 1)[::-1] for line in manifest.read_text().splitlines())
        whole = _private(manifest)
    except (OSError, UnicodeDecodeError, ValueError):
        listed, whole = {}, False
    for p in _files(directory, key):
        if p.relative_to(directory).as_posix() not in listed:
            with contextlib.suppress(OSError):
                p.unlink()
    for rel, digest in listed.items():
        try:
            whole = whole and hashlib.sha256((directory / rel).read_bytes()).hexdigest() == digest
        except OSError:
            whole = False
    if not whole:
        _purge(directory, key)
    return whole


def _write(path, text):
    """Write ``text`` to ``path`` atomically, private to the user."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".k", suffix=path.suffix)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o600)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _purge(directory, key):
    for p in [directory / f"k{key}.sha256", *_files(directory, key)]:
        with contextlib.suppress(OSError):
            p.unlink()


def _evict(directory, keep):
    """Delete the least recently used entries beyond `MAX_ENTRIES` (never ``keep``)."""
    manifests = list(directory.glob("k*.sha256"))          # rewritten at each load: the time of last use
    if len(manifests) <= MAX_ENTRIES:
        return

    def used(p):
        with contextlib.suppress(OSError):
            return p.stat().st_mtime
        return 0.0

    others = [p for p in sorted(manifests, key=used)
              if p.stem[1:] != keep and f"rne_kernel_{p.stem[1:]}" not in sys.modules]
    for p in others[:len(manifests) - MAX_ENTRIES]:
        key = p.stem[1:]
        _purge(directory, key)
        with contextlib.suppress(OSError):
            (directory / f"k{key}.lock").unlink()


# ------------------------------------------------------------------ loading
def load_module(key, source):
    """Import a generated module from the disk cache, or compile it in memory.

    Parameters
    ----------
    key : str
        Letters and digits; the module's name is ``rne_kernel_<key>``, its
        file ``k<key>.py``.
    source : callable
        ``source(cache) -> str``, the module text with numba's ``cache=``
        set to ``cache``.

    Returns
    -------
    module, cached : the module, and whether it came from (or went to) the disk cache.
    """
    if not isinstance(key, str) or not _KEY.fullmatch(key):
        raise ValueError(f"key: a generated module's key is letters and digits, got {key!r}")
    name = f"rne_kernel_{key}"
    with LOCK:
        if name in sys.modules:
            return sys.modules[name], True
        directory = cache_dir()
        if directory is not None:
            try:
                with _entry_lock(directory, key):
                    module = _load(directory, key, source(True))
                _evict(directory, key)
                return module, True
            except PermissionError as err:             # a file others can write: never loaded
                _warn_once(f"{err}: not loading compiled code from the kernel cache; compiling in memory")
            except Exception as err:                    # noqa: BLE001 - a bad entry is rebuilt, never trusted
                try:
                    with _entry_lock(directory, key):
                        _purge(directory, key)
                        return _load(directory, key, source(True)), True
                except Exception:                       # noqa: BLE001
                    _warn_once(f"the kernel cache {directory} could not be used ({err!r}); compiling in memory")
        text = source(False)
        return _execute(ModuleType(name), lambda module: exec(compile(text, f"<rne kernel {key}>", "exec"),
                                                             module.__dict__)), False


def _execute(module, run):
    """``run(module)`` with the module in ``sys.modules`` (numba finds its globals by name); on any exception,
    Ctrl-C included, it is taken out again, so that no half-built module stays behind."""
    sys.modules[module.__name__] = module
    try:
        run(module)
    except BaseException:
        sys.modules.pop(module.__name__, None)
        raise
    return module


def _load(directory, key, source):
    """Check the entry (rebuilt if it is not whole), write the module if new, import it, seal the entry."""
    path = directory / f"k{key}.py"
    if path.exists() and (not _vouched(directory, key) or path.read_text() != source):
        _purge(directory, key)                           # damaged, unfinished, planted or other text: rebuilt
    if not path.exists():
        _write(path, source)
    for p in _files(directory, key):
        if not _private(p):
            raise PermissionError(f"{p} is writable by other users (or not owned by you)")
    spec = importlib.util.spec_from_file_location(f"rne_kernel_{key}", path)

    def run(module):
        with _numba_caches_beside_the_module():
            spec.loader.exec_module(module)

    module = _execute(importlib.util.module_from_spec(spec), run)
    _write(directory / f"k{key}.sha256", _manifest_text(directory, key))     # last: the entry is whole
    return module


@contextlib.contextmanager
def _entry_lock(directory, key):
    """Hold entry ``key`` for this process (an advisory file lock where the system has one).

    Two processes building the same entry take turns: the second then finds
    it whole and loads it (a module rewritten under a running compile would
    invalidate numba's index, which is stamped with the file's time).
    """
    try:
        import fcntl
    except ImportError:                                  # no advisory locks here: atomic renames still hold
        yield
        return
    fd = os.open(directory / f"k{key}.lock", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                                     # releases the lock
