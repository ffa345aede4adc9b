"""What the replay's searches are said as, on the command line and in the window."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from camplan.core.replay.choice import ReplayChoice, ReplayPolish


def why_worse(cur: dict, chosen: tuple, record: ReplayPolish) -> str:
    """Why the layout chosen replays worse than the plan's current one, coverage first."""
    holes, _ = chosen
    if holes < cur["coverage_holes"]:
        return (f"the current layout leaves {cur['coverage_holes']} coverage holes and the "
                f"chosen {holes}: coverage comes first")  # fmt: skip
    if not cur["ranked"]:
        return f"the current layout was not ranked: {cur['why_not_ranked']}"
    why = []
    if record.snapped_mm:
        why.append(f"snapping to the {record.snapped_mm:g} mm mounting grid moved it")
    if record.mirrored:
        got = None if record.searched is None else record.searched.lost_share_after
        there = f" ({100 * got:.2f} % lost there)" if got is not None else ""
        why.append("the search lowered the share of the samples mirrored" + there
                   + ", not of the logs as they are")  # fmt: skip
    return "; ".join(why) or "the search ended there (the descent fits on samples thinned to 15 Hz)"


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


def ranked_words(ranked: list) -> str:
    """'6 restart layouts' (and '(and the solver's own)', '(and the plan's current
    layout)' when those were ranked too)."""
    restarts = sum(isinstance(r["restart"], int) for r in ranked)
    extra = [w for key, w in ((None, "the solver's own"), (CURRENT, "the plan's current layout"))
             if any(r["restart"] == key for r in ranked)]  # fmt: skip
    return f"{restarts} restart layouts" + (f" (and {' and '.join(extra)})" if extra else "")


#: ``ranked[].restart`` of the plan's current layout.
CURRENT = "plan"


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
