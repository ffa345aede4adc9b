"""The Distribution panel's jobs: read what the chosen logs hold, then build the plan's
robot distribution from them."""

from __future__ import annotations

from pathlib import Path

from camplan.core.app import usecases
from camplan.core.errors import CamplanError
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.samplecache import SampleCache
from camplan.core.logs.sampling import read_log_steps
from camplan.gui.document import Document
from camplan.gui.layers import FieldLayers
from camplan.gui.messages import Messages
from camplan.gui.panels import DistributionPanel
from camplan.gui.presenters.common import cores, read_permille
from camplan.gui.presenters.runner import JobRunner
from camplan.gui.results import Results


class DistributionPresenter:
    """Logs scanned and a distribution built from them, set on the document."""

    def __init__(self, doc: Document, panel: DistributionPanel, runner: JobRunner,
                 results: Results, layers: FieldLayers, messages: Messages):  # fmt: skip
        self.doc = doc
        self.panel = panel
        self.runner = runner
        self.results = results
        self.layers = layers
        self.messages = messages
        self.paths: list = []  # the logs chosen
        self._scan_text = ""  # what the logs scanned hold, said again after a build

    def scan_logs(self, paths: list) -> None:
        """Read what the logs hold (teams, duration, damage) before building from them."""
        self.paths = list(paths)
        self.panel.show_logs([Path(p).name for p in paths])

        def make(cancel):
            return _scan(paths, cancel)

        self.runner.start("scan", make, self._progress, self._scan_done)

    def _progress(self, p) -> None:
        self.panel.show_progress(read_permille(p))

    def _scan_done(self, summaries) -> None:
        names: list = []
        lines: list = []
        for s in summaries:
            if isinstance(s, str):
                lines.append(s)
                continue
            lines.append(
                f"{Path(s.path).name}: {s.duration_s:.1f} s, running "
                f"{s.running_s:.1f} s, {s.messages['total']} messages"
            )
            for t in s.teams:
                if t["name"] not in names:
                    names.append(t["name"])
                lines.append(
                    f"  {t['name']}: yellow {t['yellow_s']:.0f} s, blue {t['blue_s']:.0f} s"
                )
            lines.extend(f"  warning: {w}" for w in s.warnings)
        self.panel.set_teams(names)
        self._scan_text = "\n".join(lines)
        self.panel.show_summary(self._scan_text, can_build=bool(self.paths))

    def build(self) -> None:
        """Build the plan's distribution from the logs scanned, with the panel's options."""
        if not self.paths:
            return
        try:
            opts = OccupancyOptions(**self.panel.options())
        except CamplanError as e:
            self.messages.error(str(e))
            return
        plan = self.doc.plan
        sigma = self.panel.sigma_mm()
        paths = list(self.paths)

        def make(cancel):
            return usecases.distribution_steps(
                paths, plan, opts, sigma_mm=sigma, cancel=cancel, jobs=cores(), cache=SampleCache()
            )

        self.runner.start("distribution", make, self._progress, self._built)

    def _built(self, result) -> None:
        self.doc.set_distribution(result.distribution)
        # what the logs hold, then this build's figures (not every build's so far)
        counted = int(result.distribution.counts.sum())
        extra = [f"Built: {counted} robot samples."] + [f"warning: {w}" for w in result.warnings]
        self.panel.show_summary(self._scan_text + "\n\n" + "\n".join(extra))
        if result.warnings:
            self.messages.note("; ".join(result.warnings), 10000)
        self.results.distribution_warnings = list(result.warnings)
        self.layers.show("distribution")


def _scan(paths, cancel):
    out = []
    for i, p in enumerate(paths):
        if cancel.is_set():
            break
        try:
            occ = yield from read_log_steps(p, None, index=i, files=len(paths), cache=SampleCache())
        except CamplanError as e:
            out.append(f"{Path(p).name}: {e}")
            continue
        out.append(occ.summary)
    return out
