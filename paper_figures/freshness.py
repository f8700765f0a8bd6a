"""Is a committed figure what the code draws today from the logs?

``python -m paper_figures --check [DIR]`` draws every figure into a
temporary folder and compares each PNG with DIR's copy of the same name.
The pixels decide: a copy is stale when a pixel differs by more than
``TOLERANCE`` in a channel. The stamps (``paper_figures.stamp``) only say why:
drawn by other code, from other logs, or by another matplotlib.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image  # Pillow: matplotlib's own PNG dependency

from paper_figures.stamp import Stamp, read_stamp

# [0-255] per channel: the same code, logs and matplotlib draw the same
# pixels; this absorbs rounding in antialiased edges, while any drawn change
# (a line, a glyph, a moved marker) differs by far more
TOLERANCE = 8


@dataclass(frozen=True)
class Difference:
    """Where two images differ: pixels [count] beyond TOLERANCE out of total,
    their box (x0, x1, y0, y1) [px]; or sizes, when the images' sizes differ."""

    pixels: int
    total: int
    box: tuple[int, int, int, int] | None = None
    sizes: tuple[tuple[int, int], tuple[int, int]] | None = None

    def __str__(self) -> str:
        if self.sizes is not None:
            (w0, h0), (w1, h1) = self.sizes
            return f"size {w1}x{h1} px, committed {w0}x{h0} px"
        x0, x1, y0, y1 = self.box
        return f"{self.pixels} pixels differ ({100 * self.pixels / self.total:.2g} %) in x {x0}..{x1}, y {y0}..{y1}"


def pixels(png: Path) -> np.ndarray:
    """(H, W, 4) uint8 RGBA."""
    with Image.open(png) as image:
        return np.asarray(image.convert("RGBA"))


def compare(committed: Path, drawn: Path) -> Difference | None:
    """None when the two PNGs show the same pixels (within TOLERANCE)."""
    a, b = pixels(committed), pixels(drawn)
    if a.shape != b.shape:
        return Difference(0, 0, sizes=((a.shape[1], a.shape[0]), (b.shape[1], b.shape[0])))
    mask = np.max(np.abs(a.astype(np.int16) - b.astype(np.int16)), axis=2) > TOLERANCE
    if not mask.any():
        return None
    ys, xs = np.nonzero(mask)
    return Difference(int(mask.sum()), int(mask.size), (int(xs.min()), int(xs.max()), int(ys.min()), int(ys.max())))


def _short(commit: str) -> str:
    head, plus, dirty = commit.partition("+")
    return head[:12] + plus + dirty


def _names(paths: list[str], most: int = 3) -> str:
    shown = [p.removesuffix("/episode.rrd") for p in sorted(paths)[:most]]
    return ", ".join(shown) + (f" and {len(paths) - most} more" if len(paths) > most else "")


def explain(committed: Stamp | None, drawn: Stamp) -> str:
    """Why a stale copy differs, from the stamps: "drawn by other code",
    "drawn from other logs" (which), or neither."""
    if committed is None:
        return "the committed copy has no stamp"
    why = []
    if committed.code != drawn.code:
        why.append(f"drawn by other code (committed copy: commit {_short(committed.commit)}, "
                   f"now {_short(drawn.commit)})")
    if committed.logs_digest != drawn.logs_digest:
        changed = [p for p in drawn.logs if p in committed.logs and committed.logs[p] != drawn.logs[p]]
        new = [p for p in drawn.logs if p not in committed.logs]
        gone = [p for p in committed.logs if p not in drawn.logs]
        what = [f"{len(v)} {k}: {_names(v)}" for k, v in (("changed", changed), ("new", new), ("gone", gone)) if v]
        why.append(f"drawn from other logs ({'; '.join(what)})")
    if not why:
        if committed.matplotlib != drawn.matplotlib:
            return f"same code and logs, drawn by matplotlib {committed.matplotlib}, now {drawn.matplotlib}"
        return "same code, logs and matplotlib: this platform renders differently (fonts?)"
    return "; ".join(why)


@dataclass(frozen=True)
class Verdict:
    """One figure's line: status is "fresh", "stale", "missing" (no copy in
    the folder), "missing log" (not drawn: no log) or "not checked"."""

    name: str
    status: str
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.name}: {self.status}" + (f": {self.detail}" if self.detail else "")


def verdict(name: str, committed_dir: Path, drawn_png: Path, notes: list[str]) -> Verdict:
    """A drawn figure against its committed copy."""
    committed = committed_dir / drawn_png.name
    shown = f" (drawn here with {'; '.join(notes)})" if notes else ""
    if not committed.is_file():
        return Verdict(name, "missing", f"no {committed}{shown}")
    try:
        difference = compare(committed, drawn_png)
        stamp = read_stamp(committed)
    except OSError as e:  # not a PNG (PIL's UnidentifiedImageError is an OSError)
        return Verdict(name, "stale", f"cannot read {committed}: {e}")
    if difference is None:
        return Verdict(name, "fresh")
    why = explain(stamp, read_stamp(drawn_png))
    return Verdict(name, "stale", f"{why}; {difference}{shown}")
