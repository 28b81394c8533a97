"""One lock for laying out and rendering matplotlib figures.

matplotlib is not thread-safe: its mathtext and font-pattern parsers (pyparsing grammars) keep
state between calls, so two threads that lay out or render text at the same time fail with a
``ParseException`` or an ``IndexError``. ``reproduce`` runs the studies' drivers as threads of one
process (each waits for its runs on the cluster, then draws its figures), so every place of the
package that lays out or renders a figure (:func:`tight_layout`, :func:`admit_course.atomic.save_figure`,
the capstone's film frames, the demo's plot) holds :data:`LOCK` while it does. Building a figure
(axes, lines, labels) renders no text and needs no lock.
"""
from __future__ import annotations

import threading

__all__ = ["LOCK", "tight_layout"]

#: held while a figure is laid out or rendered (re-entrant: a save may lay out the figure again)
LOCK = threading.RLock()


def tight_layout(fig, **kwargs) -> None:
    """``fig.tight_layout(**kwargs)`` holding :data:`LOCK` (it measures the text by rendering it)."""
    with LOCK:
        fig.tight_layout(**kwargs)
