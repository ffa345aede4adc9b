"""The side and bottom panels of the window, one module each."""

from camplan.gui.panels.cameras import CamerasPanel
from camplan.gui.panels.distribution import DistributionPanel
from camplan.gui.panels.failures import FailuresPanel
from camplan.gui.panels.field import FieldPanel
from camplan.gui.panels.model import ModelPanel
from camplan.gui.panels.mount import MountPanel
from camplan.gui.panels.optimize import OptimizePanel
from camplan.gui.panels.replay import ReplayPanel
from camplan.gui.panels.sweep import SweepPanel

__all__ = [
    "CamerasPanel",
    "DistributionPanel",
    "FailuresPanel",
    "FieldPanel",
    "ModelPanel",
    "MountPanel",
    "OptimizePanel",
    "ReplayPanel",
    "SweepPanel",
]
