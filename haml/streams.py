"""One random stream per session, drawn as a batch.

Every random draw in haml has the shape ``(B, ...)``: one row per session. Parts call
``rng.random((B, ...))`` on whatever ``rng`` they are given:

- a :class:`numpy.random.Generator` serves the whole batch from one stream (simple; a
  session's numbers then depend on the batch it runs in);
- :class:`SessionStreams` serves row ``b`` from session ``b``'s own Generator, so a
  session gives the same result alone or in any batch, on any worker (DESIGN.md,
  "Randomness"). Experiments use it.

Small draws are served from a per-session buffer refilled every few thousand steps, so
the Python loop over sessions happens once per refill, not once per step.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SessionStreams", "fill_random", "spawn_generators"]


def spawn_generators(seed, n_sessions: int) -> list[np.random.Generator]:
    """``n_sessions`` independent Generators from one root seed (``SeedSequence.spawn``)."""
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.Generator(np.random.PCG64(child)) for child in root.spawn(n_sessions)]


def fill_random(rng, out: np.ndarray) -> np.ndarray:
    """``out[...] = rng.random(out.shape)``, in place where ``rng`` can (SessionStreams).

    The same numbers as ``rng.random(out.shape)`` for a Generator and for SessionStreams.
    """
    if isinstance(rng, SessionStreams):
        return rng.random(out.shape, out=out)
    out[...] = rng.random(out.shape)
    return out


class SessionStreams:
    """A batch of per-session Generators behind the ``Generator.random`` interface.

    Parameters
    ----------
    generators : sequence of numpy.random.Generator
        One per session, in batch order.
    buffer_size : int
        Uniforms buffered per session; draws of at most this many values per session are
        served from the buffer, larger ones directly from each Generator.

    Row ``b`` of every draw comes from ``generators[b]`` alone, and which of its values
    it gets depends only on the sequence of draw sizes, which all sessions of a batch
    share. Hence a session's numbers do not depend on the batch it is in.
    """

    def __init__(self, generators, buffer_size: int = 4096):
        generators = list(generators)
        if not generators:
            raise ValueError("generators must hold at least one numpy.random.Generator, got []")
        for g in generators:
            if not isinstance(g, np.random.Generator):
                raise TypeError(f"generators must be numpy.random.Generator, got {g!r}")
        if isinstance(buffer_size, bool) or not isinstance(buffer_size, int) or buffer_size < 1:
            raise ValueError(f"buffer_size must be a positive int, got {buffer_size!r}")
        self.generators = generators
        self.buffer_size = buffer_size
        # (L, B): the draw of one value per session is a contiguous row
        self._buffer = np.empty((buffer_size, len(generators)))
        self._position = buffer_size
        self._n = len(generators)
        self._one = (self._n,)  # the sizes drawn at every step, compared first
        self._two = (self._n, 2)

    @classmethod
    def from_seed(cls, seed, n_sessions: int, buffer_size: int = 4096) -> SessionStreams:
        """Streams for ``n_sessions`` sessions spawned from one root seed."""
        if isinstance(n_sessions, bool) or not isinstance(n_sessions, int) or n_sessions < 1:
            raise ValueError(f"n_sessions must be a positive int, got {n_sessions!r}")
        return cls(spawn_generators(seed, n_sessions), buffer_size)

    @property
    def n_sessions(self) -> int:
        """``B``."""
        return len(self.generators)

    def random(self, size, out: np.ndarray | None = None) -> np.ndarray:
        """Uniforms in [0, 1) of shape ``size``; ``size[0]`` must be the number of sessions.

        With ``out`` (a float64 array of shape ``size``, contiguous or not), the uniforms
        are written there and ``out`` is returned: the same numbers, without a temporary
        of the whole draw (a learner's initial Q at 1000 sessions is 300 MB).
        """
        if out is not None:
            return self._random_into(size, out)
        p = self._position
        if p + 2 <= self.buffer_size:  # the hot paths: one or two values per session
            if size == self._one:
                self._position = p + 1
                return self._buffer[p].copy()
            if size == self._two:
                self._position = p + 2
                return self._buffer[p:p + 2].T.copy()
        if type(size) is tuple and 1 <= len(size) <= 2 and size[0] == self._n:
            per_session = 1 if len(size) == 1 else int(size[1])  # the hot paths
        else:
            if isinstance(size, int | np.integer):
                size = (int(size),)
            else:
                size = tuple(size)
            if not size or size[0] != self._n:
                raise ValueError(f"size must start with the number of sessions {self._n}, "
                                 f"got {size}")
            per_session = math.prod(size[1:])
        if per_session > self.buffer_size:
            out = np.empty((self._n, per_session))
            for b, g in enumerate(self.generators):
                g.random(out=out[b])
            return out.reshape(size)
        p = self._position
        if p + per_session > self.buffer_size:
            fresh = np.empty((self._n, self.buffer_size))
            for b, g in enumerate(self.generators):
                g.random(out=fresh[b])
            self._buffer[:] = fresh.T
            p = 0
        self._position = p + per_session
        # copies: a caller may keep what it drew past the next refill
        if per_session == 1:
            return self._buffer[p].copy() if len(size) == 1 else self._buffer[p].reshape(size)
        out = self._buffer[p:p + per_session].T.copy()
        return out if len(size) == 2 else out.reshape(size)

    def _random_into(self, size, out):
        if not isinstance(out, np.ndarray) or out.dtype != np.float64 or not out.flags.writeable:
            raise TypeError(f"out must be a writeable float64 numpy array, got {out!r}")
        shape = (int(size),) if isinstance(size, int | np.integer) else tuple(size)
        if out.shape != shape:
            raise ValueError(f"out must have the shape size={shape}, got {out.shape}")
        if not shape or shape[0] != self._n:
            raise ValueError(f"size must start with the number of sessions {self._n}, "
                             f"got {shape}")
        per_session = math.prod(shape[1:])
        if per_session <= self.buffer_size:
            out[...] = self.random(shape)
            return out
        scratch = None
        for b, g in enumerate(self.generators):  # each session straight from its stream
            if out[b].flags.c_contiguous:
                g.random(out=out[b])
                continue
            if scratch is None:
                scratch = np.empty(shape[1:])
            g.random(out=scratch)
            out[b] = scratch
        return out

    # -- for play()'s compiled session loop (haml/_session_loop.py) ----------------------
    def _session_state(self, b: int) -> tuple[np.ndarray, int]:
        """Session ``b``'s buffered uniforms (a copy) and the read position."""
        return np.ascontiguousarray(self._buffer[:, b]), self._position

    def _set_session_states(self, buffers, position: int) -> None:
        """Put back every session's buffer (in batch order) and the shared position."""
        for b, column in enumerate(buffers):
            self._buffer[:, b] = column
        self._position = int(position)
