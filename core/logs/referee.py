"""The referee's state during a logged game: command, stage, team names per colour and
the side each team defends (``blue_team_on_positive_half``; absent means unknown, never
false). Only running time counts by default (NORMAL_START, FORCE_START or a free kick
until STOP, HALT, a timeout or a break)."""

from __future__ import annotations

YELLOW, BLUE = 0, 1
COLOUR_NAMES = ("yellow", "blue")

# Referee commands (ssl.md): running from NORMAL_START, FORCE_START or a free kick ...
_RUNNING_COMMANDS = {2, 3, 8, 9, 10, 11}
# ... and stages during which the game can run (halves and the shoot-out).
_PLAYING_STAGES = {1, 4, 7, 10, 12}
STAGE_NAMES = [
    "NORMAL_FIRST_HALF_PRE",
    "NORMAL_FIRST_HALF",
    "NORMAL_HALF_TIME",
    "NORMAL_SECOND_HALF_PRE",
    "NORMAL_SECOND_HALF",
    "EXTRA_TIME_BREAK",
    "EXTRA_FIRST_HALF_PRE",
    "EXTRA_FIRST_HALF",
    "EXTRA_HALF_TIME",
    "EXTRA_SECOND_HALF_PRE",
    "EXTRA_SECOND_HALF",
    "PENALTY_SHOOTOUT_BREAK",
    "PENALTY_SHOOTOUT",
    "POST_GAME",
]


COMMAND_NAMES = [
    "HALT", "STOP", "NORMAL_START", "FORCE_START", "PREPARE_KICKOFF_YELLOW",
    "PREPARE_KICKOFF_BLUE", "PREPARE_PENALTY_YELLOW", "PREPARE_PENALTY_BLUE",
    "DIRECT_FREE_YELLOW", "DIRECT_FREE_BLUE", "INDIRECT_FREE_YELLOW", "INDIRECT_FREE_BLUE",
    "TIMEOUT_YELLOW", "TIMEOUT_BLUE", "GOAL_YELLOW", "GOAL_BLUE", "BALL_PLACEMENT_YELLOW",
    "BALL_PLACEMENT_BLUE",
]  # fmt: skip


def state_words(stage, command) -> str:
    """'NORMAL_FIRST_HALF, TIMEOUT_YELLOW': a referee state by its names."""

    def name(names, v, what):
        if v is None:
            return f"no {what}"
        return names[v] if 0 <= v < len(names) else f"{what} {v}"

    return f"{name(STAGE_NAMES, stage, 'stage')}, {name(COMMAND_NAMES, command, 'command')}"


def no_running_time(states: dict) -> str:
    """Why no time counted, in words: the referee states the logs hold (``states``:
    seconds per state, as LogSummary.referee_states) and what counts them."""
    states = {k: v for k, v in states.items() if round(v, 1) > 0}
    named = "; ".join(f"{k} {v:.1f} s" for k, v in
                      sorted(states.items(), key=lambda kv: -kv[1])[:4])  # fmt: skip
    more = f" and {len(states) - 4} more" if len(states) > 4 else ""
    return ("none of the logged time is running game time (the referee never leaves a "
            "stop, halt or timeout" + (f": {named}{more}" if named else "")
            + "): --all-time counts all of it")  # fmt: skip


class GameState:
    def __init__(self):
        self.seen = False
        self.command = None
        self.stage = None
        self.names = [None, None]  # yellow, blue
        self.blue_positive = None  # None: unknown

    def values(self) -> tuple:
        """(seen, command, stage, yellow name, blue name, blue on the positive half)."""
        return (self.seen, self.command, self.stage, *self.names, self.blue_positive)

    @staticmethod
    def after(values: tuple, ref) -> tuple:
        """The :meth:`values` of a state with ``values`` after referee packet ``ref``."""
        _, command, stage, yellow, blue, blue_positive = values
        if ref.HasField("command"):
            command = ref.command
        if ref.HasField("stage"):
            stage = ref.stage
        if ref.HasField("yellow") and ref.yellow.HasField("name"):
            yellow = text(ref.yellow.name)
        if ref.HasField("blue") and ref.blue.HasField("name"):
            blue = text(ref.blue.name)
        if ref.HasField("blue_team_on_positive_half"):
            blue_positive = ref.blue_team_on_positive_half
        return True, command, stage, yellow, blue, blue_positive

    def update(self, ref) -> None:
        seen, command, stage, yellow, blue, blue_positive = self.after(self.values(), ref)
        self.seen, self.command, self.stage = seen, command, stage
        self.names = [yellow, blue]
        self.blue_positive = blue_positive

    def copy(self) -> GameState:
        out = GameState()
        out.seen, out.command, out.stage = self.seen, self.command, self.stage
        out.names = list(self.names)
        out.blue_positive = self.blue_positive
        return out

    def key(self) -> tuple:
        """What the samples' states tell apart: (seen, running, yellow name, blue name,
        blue on the positive half)."""
        return (self.seen, self.running(), *self.names, self.blue_positive)

    def running(self) -> bool:
        if self.command not in _RUNNING_COMMANDS:
            return False
        return self.stage is None or self.stage in _PLAYING_STAGES

    def defends_positive(self, colour: int):
        if self.blue_positive is None:
            return None
        return self.blue_positive if colour == BLUE else not self.blue_positive


def text(value) -> str:
    """A protobuf string field as text: protobuf hands back bytes when a log's string is
    not valid UTF-8; those bytes become text with U+FFFD for what cannot be read (so
    that names and ids print and go into JSON)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value
