"""Checkpoints of a long optimization: every flow evaluation on disk, for an exact resume.

A :class:`Checkpoint` is one JSON file holding the run's configuration and, per named section
(``"initial"``, ``"phase1"``, ``"phase2"``), a :class:`PhaseLog` of every objective evaluation
and gradient computed so far, keyed by the exact design vector, plus the iteration records.  It
is rewritten through :func:`shapeparam.io.atomic_write` after every evaluation, so an
interrupted run leaves the last complete state and never a torn file.

Resuming *replays* the optimization: SLSQP is deterministic, so started again from the same
point with the same configuration it asks for the same designs, which the log answers without
a flow analysis (JSON floats round-trip exactly), until it reaches the point where the run
stopped and continues from there with its quasi-Newton state rebuilt — the same path as an
uninterrupted run.  A changed configuration (other than the iteration limits) is refused.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from shapeparam.errors import FileFormatError, InputError
from shapeparam.io.atomic import atomic_write

from .evaluator import Evaluation, Gradient, _plain

__all__ = ["Checkpoint", "PhaseLog"]

FORMAT = "shapeparam-airfoil-opt-checkpoint"
VERSION = 1


def _key(x: ArrayLike) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(x, dtype=np.float64).reshape(-1))


class PhaseLog:
    """Evaluations, gradients and iteration records of one phase (a section of a checkpoint)."""

    def __init__(self, data: dict[str, Any] | None = None) -> None:
        data = data or {}
        self.evaluations: list[dict[str, Any]] = list(data.get("evaluations", []))
        self.gradients: list[dict[str, Any]] = list(data.get("gradients", []))
        self.iterations: list[dict[str, Any]] = list(data.get("iterations", []))
        self.extra: dict[str, Any] = dict(data.get("extra", {}))
        self._ev = {_key(r["x"]): i for i, r in enumerate(self.evaluations)}
        self._gr = {_key(r["x"]): i for i, r in enumerate(self.gradients)}
        self.hits = 0

    def lookup_evaluation(self, x: ArrayLike) -> Evaluation | None:
        """The stored evaluation at exactly ``x``, or None."""
        i = self._ev.get(_key(x))
        if i is None:
            return None
        self.hits += 1
        return Evaluation.from_record(self.evaluations[i])

    def lookup_gradient(self, x: ArrayLike) -> Gradient | None:
        """The stored gradient at exactly ``x``, or None."""
        i = self._gr.get(_key(x))
        if i is None:
            return None
        self.hits += 1
        return Gradient.from_record(self.gradients[i])

    def add_evaluation(self, ev: Evaluation) -> None:
        """Store an evaluation (replacing one at the same design)."""
        rec = ev.as_record()
        k = _key(ev.x)
        if k in self._ev:
            self.evaluations[self._ev[k]] = rec
        else:
            self._ev[k] = len(self.evaluations)
            self.evaluations.append(rec)

    def add_gradient(self, g: Gradient) -> None:
        """Store a gradient (replacing one at the same design)."""
        rec = g.as_record()
        k = _key(g.x)
        if k in self._gr:
            self.gradients[self._gr[k]] = rec
        else:
            self._gr[k] = len(self.gradients)
            self.gradients.append(rec)

    def as_dict(self) -> dict[str, Any]:
        """The JSON-able content."""
        return {
            "evaluations": self.evaluations,
            "gradients": self.gradients,
            "iterations": self.iterations,
            "extra": _plain(self.extra),
        }


class Checkpoint:
    """A checkpoint file (or an in-memory log when ``path`` is None).

    Parameters
    ----------
    path : str or os.PathLike or None
        The JSON file.  None keeps everything in memory (nothing is written).
    config : dict
        The run's configuration (JSON-able).  An existing file must have been written with the
        same configuration, apart from the keys in ``mutable``.
    resume : bool
        Load an existing file (default); with False an existing file is replaced.
    mutable : iterable of str
        Configuration keys that may differ on resume (iteration limits, worker count).

    Raises
    ------
    FileFormatError
        The file exists but is not a checkpoint of this kind.
    InputError
        It was written with a different configuration (the differing keys are named).
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None,
        config: dict[str, Any],
        *,
        resume: bool = True,
        mutable: Iterable[str] = (),
    ) -> None:
        self.path = None if path is None else Path(path)
        self.config = _plain(config)
        self.mutable = set(mutable)
        self.sections: dict[str, PhaseLog] = {}
        self.resumed = False
        if self.path is not None and resume and self.path.exists():
            self._load()

    def _load(self) -> None:
        assert self.path is not None
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise FileFormatError(self.path, f"not a readable checkpoint: {exc}") from exc
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise FileFormatError(self.path, f"not a {FORMAT} file")
        if data.get("version") != VERSION:
            raise FileFormatError(
                self.path,
                f"checkpoint version {data.get('version')!r}, this program reads version {VERSION}",
            )
        old = data.get("config", {})
        keys = sorted((set(old) | set(self.config)) - self.mutable)
        diff = [k for k in keys if old.get(k) != self.config.get(k)]
        if diff:
            raise InputError(
                f"checkpoint `{self.path}` was written with a different configuration "
                f"(differs in {', '.join(diff)}); use another checkpoint file or start afresh"
            )
        self.sections = {name: PhaseLog(sec) for name, sec in data.get("sections", {}).items()}
        self.resumed = True

    def section(self, name: str) -> PhaseLog:
        """The log of section ``name`` (created empty if new)."""
        if name not in self.sections:
            self.sections[name] = PhaseLog()
        return self.sections[name]

    def save(self) -> None:
        """Write the file atomically (no-op in memory)."""
        if self.path is None:
            return
        data = {
            "format": FORMAT,
            "version": VERSION,
            "config": self.config,
            "sections": {name: log.as_dict() for name, log in self.sections.items()},
        }
        with atomic_write(self.path) as fh:
            json.dump(data, fh, allow_nan=True)
