"""One model object per content in a process: the content digest, pickling by content.

A model pickles as its constructor fields (`Model.__reduce__`); unpickling
(`_restore`) returns the process's model of that content when there is one,
so the copies of a model that arrive with every task on a worker are one
object, with one set of kernels.
"""

from __future__ import annotations

import collections
import hashlib
import threading
import weakref
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

if TYPE_CHECKING:
    from .record import Model


#: One model object per content in this process (digest -> model, weak), and the last
#: models unpickled, kept alive: a worker that receives the model with every task of a
#: computation, and computation after computation, builds its kernels once.
_MODELS: weakref.WeakValueDictionary[str, Model] = weakref.WeakValueDictionary()
_RECENT: collections.deque[Model] = collections.deque(maxlen=8)
_REGISTRY = threading.Lock()


def _register(model: Model) -> Model:
    """The process's model of ``model``'s content: ``model`` itself unless an equal one came first."""
    with _REGISTRY:
        return _MODELS.setdefault(model.digest, model)


def _content_digest(fields: Mapping[str, Any]) -> str:
    h = hashlib.sha256()
    _feed(h, fields)
    return h.hexdigest()


def _restore(cls: type[Model], digest: str, fields: dict[str, Any]) -> Model:
    """Unpickle a model: the process's model of this content, else one built (and checked) from the fields.

    ``digest`` (the one the pickle carries) is not trusted: the content's
    digest is computed from ``fields``.
    """
    digest = _content_digest(fields)
    with _REGISTRY:
        model = _MODELS.get(digest)
    if model is None:
        model = cls(**fields)
        object.__setattr__(model, "_digest", digest)
        model = _register(model)
    _RECENT.append(model)
    return model


def _feed(h: Any, x: Any) -> None:
    """Hash a tree of dicts, sequences, arrays and scalars by value (not by object identity)."""
    if isinstance(x, np.ndarray):
        h.update(f"array {x.dtype.str} {x.shape}:".encode())
        h.update(np.ascontiguousarray(x).tobytes())
    elif isinstance(x, dict):
        h.update(f"dict {len(x)}:".encode())
        for k, v in x.items():
            _feed(h, k)
            _feed(h, v)
    elif isinstance(x, (tuple, list)):
        h.update(f"seq {len(x)}:".encode())
        for v in x:
            _feed(h, v)
    else:
        h.update(f"{type(x).__name__} {x!r};".encode())
