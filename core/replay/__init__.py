"""Replay logged games against a layout: how much running game time was the ball lost?

E''' is the paper's surrogate (one robot at a time, the worst alignment, the best
camera). A replay answers directly: at every sample time of a logged game (sampled as
for distributions, on the log's clock), is the ball visible to some camera? A camera
sees the ball when the ball lies in its view and the straight segment from the
camera's optical centre to the top of the ball (z = 2 r_B) meets no robot (a vertical
cylinder of radius r_R and the robot's height when the log gives it, else z_R). The
ball is lost when no camera sees it.

The package, from the bottom up: :mod:`.data` (reading the logs into samples; thinning
and mirroring them), :mod:`.exact` (the exact replay), :mod:`.smooth` (the smoothed lost
share and its descent), :mod:`.search` (the replay as the objective: ranking and
polishing; what it chose and how, in :mod:`.choice`) and :mod:`.words` (how the searches
are said). The names below are the
package's interface.
"""

from __future__ import annotations

from camplan.core.replay.choice import (
    CURRENT,
    GridSearch,
    ReplayChoice,
    ReplayPolish,
    Shares,
    ranked_words,
)
from camplan.core.replay.data import (
    BLOCK,
    MIRRORS,
    ReplayData,
    check_logs,
    mirrored,
    replay_steps,
    thinned,
)
from camplan.core.replay.exact import (
    DROPOUT_S,
    FRONT_MM,
    REPLAY_RATE_HZ,
    ReplayResult,
    RobotShape,
    in_robot,
    in_view,
    lost_runs,
    replay,
    robot_array,
    seen_matrix,
    team_heights,
)
from camplan.core.replay.search import (
    GRID_MAX_EVALS,
    RANKED_KEYS,
    REPLAY_METHODS,
    rank_and_polish,
    rank_and_polish_steps,
)
from camplan.core.replay.smooth import (
    SMOOTH_LINE_EVALS,
    SMOOTH_RATE_HZ,
    SMOOTH_RTOL,
    SMOOTH_WIDTHS_MM,
    TRUST_MM,
    LossChoice,
    optimize_loss,
    optimize_loss_steps,
    smoothed_lost,
    view_factor,
)

__all__ = [
    "BLOCK",
    "CURRENT",
    "DROPOUT_S",
    "FRONT_MM",
    "GRID_MAX_EVALS",
    "LossChoice",
    "MIRRORS",
    "RANKED_KEYS",
    "REPLAY_METHODS",
    "REPLAY_RATE_HZ",
    "ReplayChoice",
    "ReplayPolish",
    "GridSearch",
    "Shares",
    "ReplayData",
    "ReplayResult",
    "RobotShape",
    "SMOOTH_LINE_EVALS",
    "SMOOTH_RATE_HZ",
    "SMOOTH_RTOL",
    "SMOOTH_WIDTHS_MM",
    "TRUST_MM",
    "check_logs",
    "in_robot",
    "in_view",
    "lost_runs",
    "mirrored",
    "optimize_loss",
    "optimize_loss_steps",
    "rank_and_polish",
    "rank_and_polish_steps",
    "ranked_words",
    "replay",
    "replay_steps",
    "robot_array",
    "seen_matrix",
    "smoothed_lost",
    "team_heights",
    "thinned",
    "view_factor",
]
