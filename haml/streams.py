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

__all__ = ["SessionStreams", "spawn_generators"]


def spawn_generators(seed, n_sessions: int) -> list[np.random.Generator]:
    """``n_sessions`` independent Generators from one root seed (``SeedSequence.spawn``)."""
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.Generator(np.random.PCG64(child)) for child in root.spawn(n_sessions)]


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
        self._buffer = np.empty((len(generators), buffer_size))
        self._position = buffer_size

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

    def random(self, size) -> np.ndarray:
        """Uniforms in [0, 1) of shape ``size``; ``size[0]`` must be the number of sessions."""
        if isinstance(size, int | np.integer):
            size = (int(size),)
        else:
            size = tuple(size)
        if not size or size[0] != self.n_sessions:
            raise ValueError(
                f"size must start with the number of sessions {self.n_sessions}, got {size}")
        per_session = math.prod(size[1:])
        if per_session > self.buffer_size:
            out = np.empty((self.n_sessions, per_session))
            for b, g in enumerate(self.generators):
                g.random(out=out[b])
            return out.reshape(size)
        if self._position + per_session > self.buffer_size:
            for b, g in enumerate(self.generators):
                self._buffer[b] = g.random(self.buffer_size)
            self._position = 0
        p = self._position
        self._position = p + per_session
        return self._buffer[:, p:p + per_session].reshape(size)
