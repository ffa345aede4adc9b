"""How a running job and its result are said, the same in both front ends: a solve's
progress, the stages of the search on the replay (:func:`search_note` for the window,
:func:`search_line` for the command line) and how the search polished its layout."""

from __future__ import annotations

from typing import TYPE_CHECKING

from camplan.core.words import mm

if TYPE_CHECKING:  # the command line's start-up loads neither the kernels nor the records
    from camplan.core.replay.choice import ReplayChoice, ReplayPolish
    from camplan.core.replay.stages import SearchStage
    from camplan.core.solver.records import Progress


# -- the search on the replay, as it goes ------------------------------------------------------
def search_note(st: SearchStage) -> tuple[float | None, str]:
    """What the window says of one stage of the search on the replay: (the progress bar's
    fraction, or None where the stage gives none; the note)."""
    from camplan.core.replay.stages import Searching

    if isinstance(st, Searching):
        how = "compass search" if st.method == "compass" else "smoothed descent"
        on = " on them mirrored" if st.mirrored else ""
        return 0.0, f"Ranking the restarts on {st.samples} samples, then the {how}{on}…"
    frac, text = _stage_note(st)
    if st.mirrored and text.endswith("…"):
        text = text[:-1] + " (samples mirrored)…"
    return frac, text


def _stage_note(st: SearchStage) -> tuple[float | None, str]:
    from camplan.core.replay.stages import CompassPass, DescentStage, GridSearched, Ranked

    if isinstance(st, Ranked):
        return 0.0, (
            f"Ranked {st.words}: the best loses {100 * st.lost_share:.2f} % of samples. "
            "Polishing it…"
        )
    if isinstance(st, CompassPass):
        return min(1.0, st.evaluations / max(st.max_evaluations, 1)), (
            f"Compass search: {100 * st.lost_share:.2f} % lost after {st.evaluations} "
            f"replays (step {st.step_mm:g} mm)…"
        )
    if isinstance(st, GridSearched):
        return 1.0, (
            f"On the {st.grid_mm:g} mm mounting grid: {100 * st.lost_share_snapped:.2f} % "
            f"lost once snapped, {100 * st.lost_share_after:.2f} % after "
            f"{st.evaluations} replays on it…"
        )
    if isinstance(st, DescentStage):
        holes = f", {st.coverage_holes} coverage holes" if st.coverage_holes else ""
        its = f"{st.iterations} iteration" + ("" if st.iterations == 1 else "s")
        return st.step / max(st.steps, 1), (
            f"Smoothed descent: {100 * st.exact:.2f} % lost at width {st.width_mm:g} mm "
            f"({its}{holes})…"
        )
    return None, "Searching on the replay…"


def search_line(st: SearchStage, mirror: bool = False) -> str:
    """The command line's line for one stage of the search on the replay (on stderr);
    ``mirror``: the search after the ranking is on the mirrored samples."""
    from camplan.core.replay.stages import (
        CompassPass,
        DescentStage,
        GridSearched,
        Ranked,
        Searching,
    )

    if isinstance(st, Ranked):
        line = f"replay: {st.words} ranked, the best loses {100 * st.lost_share:.2f} %"
        if mirror:
            line += ("; the search goes on with the samples mirrored (the shares of its "
                     "steps are of those)")  # fmt: skip
        return line
    if isinstance(st, GridSearched):
        return (f"replay grid: {100 * st.lost_share_snapped:.2f} % lost once snapped to the "
                f"{st.grid_mm:g} mm grid, {100 * st.lost_share_after:.2f} % after "
                f"{st.evaluations} replays on it")  # fmt: skip
    if isinstance(st, CompassPass):
        return (f"replay compass: step {st.step_mm:g} mm, lost share "
                f"{100 * st.lost_share:.2f} % ({st.evaluations} replays)")  # fmt: skip
    if isinstance(st, DescentStage):
        return (f"replay descent: width {st.width_mm:g} mm, smoothed share "
                f"{100 * st.smoothed:.2f} %, exact {100 * st.exact:.2f} % "
                f"({st.iterations} iterations)")  # fmt: skip
    if isinstance(st, Searching):
        return f"replay: searching with the {st.method} on {st.samples} samples"
    return "replay: searching"


# -- a solve, as it goes -----------------------------------------------------------------------
def restarts_done(p: Progress) -> str:
    """'3 of 16 restarts done': how far a solve is (restarts run side by side: the count
    is of those that ended)."""
    return f"{p.completed} of {p.restarts} restarts done"


def solve_progress(p: Progress) -> str:
    """A solve's progress in one line, as both front ends say it."""
    return f"{restarts_done(p)}, best so far {mm(p.best_value)}"


# -- what the search on the replay did ---------------------------------------------------------
def descent_words(polish: ReplayPolish, period_s: float) -> str:
    """'4 stages, 0.1 s, fitted at 15 Hz': the descent's record in words (the rate only
    when it fitted on thinned samples; the shares are of them all)."""
    out = f"{len(polish.stages or [])} stages, {polish.elapsed_s:.1f} s"
    every = polish.fitted_every or 1
    if every > 1 and period_s > 0:
        out += f", fitted at {1.0 / (every * period_s):g} Hz"
    return out


def mirror_words(polish: ReplayPolish) -> str:
    """', searched with the samples mirrored (0.85 % lost there)' for the summary of a
    polish that searched on :func:`mirrored` samples, else ''."""
    if not polish.mirrored:
        return ""
    got = None if polish.searched is None else polish.searched.lost_share_after
    there = f" ({100 * got:.2f} % lost there)" if got is not None else ""
    return f", searched with the samples mirrored{there}"


def current_words(choice: ReplayChoice) -> str:
    """When the chosen layout replays worse than the plan's current one: both figures and
    why, coverage first ("" otherwise)."""
    cur = choice.current
    if not cur or not cur.get("worse"):
        return ""
    holes_c = cur["coverage_holes"]
    holes_n = cur.get("chosen_coverage_holes", 0)
    return (
        f"the layout chosen loses {100 * choice.lost_share:.2f} % of the logs' samples "
        f"({_holes_words(holes_n)}), the plan's current layout {100 * cur['lost_share']:.2f} % "
        f"({_holes_words(holes_c)}): {cur['why']}"
    )


def _holes_words(n: int) -> str:
    return "no coverage hole" if not n else f"{n} coverage hole{'s' if n != 1 else ''}"


def grid_words(polish: ReplayPolish) -> str:
    """', then 31 replays on the 250 mm grid' when the search went on on the grid."""
    g = polish.grid_search
    if g is None or polish.snapped_mm is None:
        return ""
    return f", then {g.evaluations} replays on the {polish.snapped_mm:g} mm grid"
