"""Robot distributions P_R on the model's raster (Eq. 1).

A distribution is a grid of probabilities, one per raster cell centre, with
shape ``(len(x_mm), len(y_mm))`` summing to 1. It is stored as ``.npz`` with
the keys ``x_mm``, ``y_mm``, ``p``, ``counts`` and ``meta`` (a JSON string).
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camplan.core._io import atomic_write_bytes
from camplan.core.errors import FileFormatError, ParameterError
from camplan.core.model import Raster


def normalise(p, where: str = "distribution") -> np.ndarray:
    """Check that ``p`` is finite, non-negative with positive sum; return it summing to 1."""
    p = np.array(p, dtype=np.float64)
    if p.ndim != 2:
        raise ParameterError(where, f"must be a 2-D grid, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        i = np.argwhere(~np.isfinite(p))[0]
        raise ParameterError(where, f"has a non-finite value at index {tuple(int(k) for k in i)}")
    if np.any(p < 0):
        i = np.argwhere(p < 0)[0]
        raise ParameterError(where, f"has a negative value at index {tuple(int(k) for k in i)}")
    total = p.sum()
    if not total > 0:
        raise ParameterError(where, "sums to zero: no robot position has any weight")
    # A grid that already sums to 1 is kept bit for bit, so that saving and reading it
    # again gives the same sha256 (a plan refers to its distribution by that).
    return p if abs(total - 1.0) <= 1e-12 else p / total


def grid_sha256(p: np.ndarray) -> str:
    """sha256 of the grid's shape and float64 values (C order)."""
    p = np.ascontiguousarray(p, dtype="<f8")
    h = hashlib.sha256()
    h.update(f"{p.shape[0]}x{p.shape[1]}:".encode())
    h.update(p.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Distribution:
    """Probability of a robot standing at each raster cell centre.

    Attributes
    ----------
    x_mm, y_mm : ndarray
        Cell centres along x and y.
    p : ndarray, shape (len(x_mm), len(y_mm))
        Probabilities summing to 1.
    counts : ndarray or None
        Raw sample counts behind ``p`` (same shape), when it came from data.
    source : str
        Where it came from: ``"uniform"``, a file path, or a description.
    meta : dict
        Anything else worth keeping (sources with sha256, options, summary).
    """

    x_mm: np.ndarray
    y_mm: np.ndarray
    p: np.ndarray
    counts: np.ndarray | None = None
    source: str = "uniform"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        x = np.asarray(self.x_mm, dtype=np.float64)
        y = np.asarray(self.y_mm, dtype=np.float64)
        p = normalise(self.p, f"distribution {self.source!r}")
        if p.shape != (x.size, y.size):
            raise ParameterError(
                "distribution",
                f"p has shape {p.shape}, expected (len(x_mm), len(y_mm)) = ({x.size}, {y.size})",
            )
        object.__setattr__(self, "x_mm", x)
        object.__setattr__(self, "y_mm", y)
        object.__setattr__(self, "p", p)
        for a in (x, y, p):
            a.setflags(write=False)

    @property
    def raster(self) -> Raster:
        return Raster.from_axes(self.x_mm, self.y_mm, where=f"distribution {self.source!r}")

    @property
    def sha256(self) -> str:
        return grid_sha256(self.p)

    @classmethod
    def uniform(cls, raster: Raster) -> Distribution:
        return cls(raster.x, raster.y, np.ones(raster.shape), source="uniform")

    def describe(self) -> dict:
        return {"source": self.source, "sha256": self.sha256, "shape": list(self.p.shape)}

    def save(self, path) -> None:
        """Write the ``.npz`` file atomically."""
        buf = io.BytesIO()
        counts = self.counts if self.counts is not None else np.zeros_like(self.p)
        meta = dict(self.meta)
        meta.setdefault("source", self.source)
        np.savez_compressed(
            buf,
            x_mm=self.x_mm,
            y_mm=self.y_mm,
            p=self.p,
            counts=np.asarray(counts, dtype=np.float64),
            meta=np.array(json.dumps(meta)),
        )
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path) -> Distribution:
        """Read a ``.npz`` distribution; a bad file raises :class:`FileFormatError`."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise FileFormatError(path, "no such file") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
            raise FileFormatError(path, f"not a readable .npz distribution ({e})") from None
        for key in ("x_mm", "y_mm", "p"):
            if key not in data:
                raise FileFormatError(path, f"missing key {key!r}")
        meta = {}
        if "meta" in data:
            try:
                meta = json.loads(str(data["meta"]))
            except json.JSONDecodeError as e:
                raise FileFormatError(path, f"key 'meta' is not JSON ({e})") from None
            if not isinstance(meta, dict):
                raise FileFormatError(path, "key 'meta' is not a JSON object")
        try:
            counts = data.get("counts")
            dist = cls(
                data["x_mm"], data["y_mm"], data["p"], counts=counts, source=str(path), meta=meta
            )
            dist.raster  # noqa: B018 - validates that the axes are a regular raster
        except ParameterError as e:
            raise FileFormatError(path, str(e)) from None
        return dist


def grid_csv(dist: Distribution) -> str:
    """The grid as CSV, one row per cell: ``x_mm,y_mm,p,count``."""
    counts = dist.counts if dist.counts is not None else np.zeros_like(dist.p)
    lines = ["x_mm,y_mm,p,count"]
    for i, x in enumerate(dist.x_mm):
        for j, y in enumerate(dist.y_mm):
            lines.append(f"{x:g},{y:g},{dist.p[i, j]:.9g},{counts[i, j]:g}")
    return "\n".join(lines) + "\n"
