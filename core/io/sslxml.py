"""ssl-vision's settings file (``robocup-ssl.xml``), both ways.

ssl-vision keeps its settings in VarTypes XML: a ``<VarXML>`` root, nested
``<Var name=".." type="list">`` lists, and values (``double``, ``int``, ``string``,
``bool``...) as each element's text, on a line of its own. Under the root:

- ``Global`` > ``Field Configuration``: ``Field Length``, ``Field Width`` (the playing
  area, mm), the goal, boundary, penalty area and centre circle, ``Total Number of
  Cameras``;
- one ``Thread i`` per camera (ssl-vision before 2015 named it ``Camera i``), whose
  ``Camera Calibrator`` holds ``Camera Parameters`` (``focal length``, ``principal point
  x``/``y``, ``distortion``, ``q0``..``q3``, ``tx``, ``ty``, ``tz``: the legacy model of
  :mod:`camplan.core.vision.sslcam`) and ``Calibration Parameters`` (``Control Point 0``..
  ``3``, each with its ``Control point j name``, ``... image x``/``y`` and ``... field
  x``/``y``; the ``camera index`` ssl-vision sends the camera as; ``Image width``/``height``).

:func:`settings_xml` writes a plan's cameras so: each camera's exact parameters, its
control points at its tile's corners where that camera sees them, under the thread of
its ssl-vision id, so that the crew's calibration starts from the answer.
:func:`read_settings` reads such a file back (written by camplan or by ssl-vision, in
any locale: ``793,043436`` is read as 793.043436), its cameras as a log's calibration
packets give them (:class:`camplan.core.logs.venue.CameraCalibration`), so that camplan
scores a venue's calibrated cameras. A file ssl-vision points to from ``settings.xml``
(``type="external"``) is followed, one level.
"""

from __future__ import annotations

import math
import os
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camplan.core.errors import CamplanError, FileFormatError
from camplan.core.logs.venue import DEFAULT_Q, DEFAULT_T, CameraCalibration
from camplan.core.model.field import Field
from camplan.core.system import read_limited
from camplan.core.vision.sslcam import MAX_TZ_MM, SSLCamera
from camplan.core.vision.tiles import tiles, unsupported_words

#: The largest settings file read (ssl-vision's, with its field lines, is some 100 kB).
MAX_SETTINGS_BYTES = 32 * 1024 * 1024

_PARAMS = ("focal length", "principal point x", "principal point y", "distortion",
           "q0", "q1", "q2", "q3", "tx", "ty", "tz")  # fmt: skip
# ssl-vision's ranges for the two bounded ones (its CameraParameters, NOLOAD_ATTRIBUTES)
_BOUNDS = {"distortion": (-1.0, 2.0), "tz": (0.0, MAX_TZ_MM)}


# -- writing -------------------------------------------------------------------------------


class _Writer:
    """VarTypes XML as ssl-vision writes it: tab-indented, each value on its own line."""

    def __init__(self):
        self.lines = ['<?xml version="1.0" encoding="utf-8"?>', "<VarXML>"]
        self.depth = 1

    def _tab(self) -> str:
        return "\t" * self.depth

    def open(self, name: str) -> None:
        self.lines.append(f'{self._tab()}<Var name="{_attr(name)}" type="list">')
        self.depth += 1

    def close(self) -> None:
        self.depth -= 1
        self.lines.append(f"{self._tab()}</Var>")

    def value(self, name: str, kind: str, text: str, attrs: str = "") -> None:
        t = self._tab()
        self.lines.append(f'{t}<Var name="{_attr(name)}" type="{kind}"{attrs}>')
        self.lines.append(f"{t}\t{_text(text)}")
        self.lines.append(f"{t}</Var>")

    def double(self, name: str, v: float, bounds: tuple | None = None) -> None:
        lo, hi = ("", "") if bounds is None else (f"{bounds[0]:f}", f"{bounds[1]:f}")
        self.value(name, "double", f"{float(v):f}", f' minval="{lo}" maxval="{hi}"')

    def integer(self, name: str, v: int, minval: str = "") -> None:
        self.value(name, "int", str(int(v)), f' minval="{minval}" maxval=""')

    def string(self, name: str, v: str) -> None:
        self.value(name, "string", v)

    def text(self) -> str:
        self.lines.append("</VarXML>")
        return "\n".join(self.lines) + "\n"


def _attr(s: str) -> str:
    return s.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")


def _text(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


@dataclass(frozen=True)
class PlannedCamera:
    """One camera of a plan as the settings file gives it to ssl-vision."""

    ssl_vision_id: int
    plan_id: int
    camera: SSLCamera
    control_points: tuple  # ((field x, field y), (image u, image v)) of CP 0..3
    outside: tuple  # the control points (0..3) that are not in its image

    def to_dict(self) -> dict:
        return {
            "ssl_vision_id": self.ssl_vision_id,
            "camera": self.plan_id,
            "thread": f"Thread {self.ssl_vision_id}",
            **self.camera.to_dict(),
            "control_points": [
                {"name": f"CP {j}", "field": list(fxy), "image": [round(u, 3), round(v, 3)],
                 "in_image": j not in self.outside}
                for j, (fxy, (u, v)) in enumerate(self.control_points)
            ],
        }  # fmt: skip


def planned_cameras(layout) -> list[PlannedCamera]:
    """The plan's cameras in ssl-vision's model, by ssl-vision id; a ParameterError (one
    line) for a plan ssl-vision cannot take: a count it cannot split the field for, a
    camera without a lens, a tz outside ssl-vision's range."""
    from camplan.core.errors import ParameterError

    sv = layout.ssl_vision
    n = layout.plan.n_cameras
    ts = tiles(n, layout.plan.scenario.field.length, layout.plan.scenario.field.width)
    if not ts:
        raise ParameterError("cameras", unsupported_words(n))
    out = []
    for pid, sid, cam in zip(layout.plan.ids, sv.ids, sv.cameras):
        if cam is None:
            raise ParameterError("lens", f"camera {pid} has no lens: ssl-vision needs each "
                                 "camera's image (give it a catalogue or custom lens)")  # fmt: skip
        tz = cam.t[2]
        if not 0.0 <= tz <= MAX_TZ_MM:
            raise ParameterError("tz", f"camera {pid} (ssl-vision {sid}) would have tz "
                                 f"{tz:.0f} mm; ssl-vision's model holds 0 to "
                                 f"{MAX_TZ_MM:.0f} mm")  # fmt: skip
        tile = ts[sid]
        corners = np.array([[x, y, 0.0] for x, y in tile.corners])
        px = cam.field_to_image(corners)
        inside = cam.in_image(px)
        cps = tuple(((float(c[0]), float(c[1])), (float(p[0]), float(p[1])))
                    for c, p in zip(corners, px))  # fmt: skip
        out.append(PlannedCamera(sid, pid, cam, cps,
                                 tuple(j for j in range(4) if not inside[j])))  # fmt: skip
    return sorted(out, key=lambda c: c.ssl_vision_id)


def settings_xml(layout) -> str:
    """ssl-vision's ``robocup-ssl.xml`` for the plan of ``layout`` (see the module's
    docstring); a ParameterError for a plan ssl-vision cannot take."""
    cams = planned_cameras(layout)
    f = layout.plan.scenario.field
    w = _Writer()
    w.open("Global")
    w.open("Field Configuration")
    for name, v in (("Field Length", f.length), ("Field Width", f.width),
                    ("Goal Width", f.goal_width), ("Goal Depth", f.goal_depth),
                    ("Boundary Width", f.margin_touch), ("Line Thickness", f.line_width),
                    ("Penalty Area Depth", f.defense_depth),
                    ("Penalty Area Width", f.defense_width),
                    ("Center Circle Radius", f.center_circle_radius)):  # fmt: skip
        w.double(name, v)
    w.integer("Total Number of Cameras", len(cams))
    w.integer("Local Number of Cameras", len(cams))
    w.close()
    w.close()
    for c in cams:
        m = c.camera
        w.open(f"Thread {c.ssl_vision_id}")
        w.open("Camera Calibrator")
        w.open("Camera Parameters")
        values = (m.focal_length, m.principal_point[0], m.principal_point[1], m.distortion,
                  *m.q, *m.t)  # fmt: skip
        for name, v in zip(_PARAMS, values):
            w.double(name, v, _BOUNDS.get(name))
        w.close()
        w.open("Calibration Parameters")
        for j, ((fx, fy), (u, v)) in enumerate(c.control_points):
            w.open(f"Control Point {j}")
            w.string(f"Control point {j} name", f"CP {j}")
            w.double(f"Control point {j} image x", u)
            w.double(f"Control point {j} image y", v)
            w.double(f"Control point {j} field x", fx)
            w.double(f"Control point {j} field y", fy)
            w.close()
        w.integer("camera index", c.ssl_vision_id)
        w.integer("Image width", m.image[0], "0")
        w.integer("Image height", m.image[1], "0")
        w.close()
        w.close()
        w.close()
    return w.text()


def merged_settings_xml(layout, base_path) -> str:
    """The venue's own settings file ``base_path`` with the plan's cameras written into
    it: the Field Configuration's field and camera counts, and under each camera's
    ``Thread i`` (or the older ``Camera i``) its Camera Parameters, control points,
    camera index and image size; everything else the file holds (colour thresholds,
    capture settings, other plugins) kept as it was. A FileFormatError for a base that
    is not a settings file."""
    import xml.etree.ElementTree as ET

    read_settings(base_path)  # one line naming the file and the element, if it is not one
    name = os.fspath(base_path)
    data = read_limited(name, MAX_SETTINGS_BYTES)
    root = ET.fromstring(data)
    mine = ET.fromstring(settings_xml(layout).encode("utf-8"))

    def child(node, var):
        for c in node.findall("Var"):
            if c.get("name") == var:
                return c
        return None

    def merge(into, new) -> None:
        """``new``'s Vars into ``into``: values replaced, lists merged, the missing added."""
        for n in new.findall("Var"):
            have = child(into, n.get("name"))
            if have is None:
                into.append(n)
            elif n.get("type") == "list":
                merge(have, n)
            else:
                have.text = n.text
                for k in ("type", "minval", "maxval"):
                    if n.get(k) is not None and have.get(k) is None:
                        have.set(k, n.get(k))

    old_names = {c.get("name") for c in root.findall("Var")}
    for n in mine.findall("Var"):
        nm = n.get("name", "")
        if nm.startswith("Thread ") and nm not in old_names:
            older = "Camera " + nm.split(" ", 1)[1]  # an ssl-vision of before 2015
            if older in old_names:
                n.set("name", older)
        have = child(root, n.get("name"))
        if have is None:
            root.append(n)
        else:
            merge(have, n)
    ET.indent(root, space="\t")
    return ('<?xml version="1.0" encoding="utf-8"?>\n'
            + ET.tostring(root, encoding="unicode") + "\n")  # fmt: skip


# -- reading -------------------------------------------------------------------------------


@dataclass
class _Node:
    tag: str
    attrs: dict
    line: int
    byte: int
    parent: _Node | None = None
    children: list = field(default_factory=list)
    chunks: list = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.attrs.get("name", "")

    @property
    def kind(self) -> str:
        return self.attrs.get("type", "")

    @property
    def text(self) -> str:
        return "".join(self.chunks).strip()

    def child(self, name: str) -> _Node | None:
        for c in self.children:
            if c.tag == "Var" and c.name == name:
                return c
        return None

    def path(self) -> str:
        names = []
        n: _Node | None = self
        while n is not None and n.tag == "Var":
            names.append(n.name)
            n = n.parent
        return " > ".join(reversed(names))

    def where(self) -> str:
        return f'line {self.line}, <Var name="{self.name}"> ({self.path()})'


def _parse(path, data: bytes) -> _Node:
    """The element tree of ``data`` with each element's line and byte offset; a
    FileFormatError naming the line, column and byte offset of broken XML."""
    root = _Node("", {}, 0, 0)
    stack = [root]
    p = xml.parsers.expat.ParserCreate()

    def start(tag, attrs):
        n = _Node(tag, dict(attrs), p.CurrentLineNumber, p.CurrentByteIndex, stack[-1])
        stack[-1].children.append(n)
        stack.append(n)

    def end(_tag):
        stack.pop()

    def chars(s):
        stack[-1].chunks.append(s)

    p.StartElementHandler = start
    p.EndElementHandler = end
    p.CharacterDataHandler = chars
    try:
        p.Parse(data, True)
    except xml.parsers.expat.ExpatError as e:
        raise FileFormatError(path, f"not well-formed XML at line {e.lineno}, column "
                              f"{e.offset + 1} (byte {p.ErrorByteIndex}): "
                              f"{xml.parsers.expat.ErrorString(e.code)}") from None  # fmt: skip
    if not root.children:
        raise FileFormatError(path, "no XML element in the file")
    return root.children[0]


def _number(path, node: _Node) -> float:
    """The number of a ``double`` or ``int`` element, a decimal comma taken as a point."""
    s = node.text
    try:
        v = float(s.replace(",", ".")) if s.count(",") <= 1 else math.nan
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise FileFormatError(path, f"{node.where()}: {s!r} is not a number")
    return v


@dataclass(frozen=True)
class SettingsCamera:
    """One thread of a settings file: ``calibration`` as ssl-vision holds it (None when
    the thread has no camera calibrator), ``problem``: why it is not scored ("")."""

    thread: str  # "Thread 2" or "Camera 2"
    calibration: CameraCalibration | None
    line: int
    never_connected: bool = False
    zero_rotation: bool = False
    problem: str = ""


@dataclass
class Settings:
    """What a settings file says: its field (None: it gives no length and width), the
    number of cameras it splits the field for, its threads' cameras, warnings."""

    path: str
    field: Field | None
    cameras_total: int | None
    cameras: list
    warnings: list

    @property
    def raw(self) -> dict:
        """camera id -> CameraCalibration, as a log's geometry scan holds them."""
        return {c.calibration.camera_id: c.calibration for c in self.cameras
                if c.calibration is not None and not c.problem}  # fmt: skip


_THREAD_PREFIXES = ("Thread ", "Camera ")


def _threads(root: _Node) -> list[_Node]:
    return [c for c in root.children
            if c.tag == "Var" and c.kind == "list" and c.name.startswith(_THREAD_PREFIXES)
            and c.name.split(" ", 1)[1].strip().isdigit()]  # fmt: skip


def read_settings(path, *, _followed: bool = False) -> Settings:
    """The field and cameras of ssl-vision's settings file ``path`` (see the module's
    docstring); a FileFormatError (one line, naming the file and the element) for a file
    that is not one."""
    name = os.fspath(path)
    try:
        data = read_limited(name, MAX_SETTINGS_BYTES)
    except ValueError:
        raise FileFormatError(name, f"larger than {MAX_SETTINGS_BYTES // 2**20} MiB: not an "
                              "ssl-vision settings file") from None  # fmt: skip
    except OSError as e:
        raise FileFormatError(name, f"cannot be read ({e.strerror or e})") from None
    root = _parse(name, data)
    if root.tag != "VarXML":
        raise FileFormatError(name, f"line {root.line}: the root element is <{root.tag}>, not "
                              "<VarXML>: not an ssl-vision (VarTypes) settings file")  # fmt: skip
    threads = _threads(root)
    if not threads and not _followed:
        ext = _external(root)
        if ext is not None:
            target = Path(name).parent / ext.attrs["filename"]
            got = read_settings(target, _followed=True)
            got.warnings.insert(0, f"{name}: its cameras are in {target} (line {ext.line}, "
                                   f'<Var name="{ext.name}" type="external">); read from '
                                   "there")  # fmt: skip
            return got
    if not threads:
        raise FileFormatError(name, "no <Var name=\"Thread i\"> (or \"Camera i\") list under "
                              "<VarXML>: no cameras in this settings file")  # fmt: skip
    warnings: list = []
    fld, total = _field(name, root, warnings)
    cams = [_camera(name, t, warnings) for t in threads]
    seen: dict = {}
    for c in cams:
        if c.calibration is None or c.problem:
            continue
        cid = c.calibration.camera_id
        if cid in seen:
            raise FileFormatError(name, f"line {c.line}: {c.thread} and {seen[cid].thread} "
                                  f"(line {seen[cid].line}) both have camera index {cid}: "
                                  "ssl-vision would send both as one camera")  # fmt: skip
        seen[cid] = c
    return Settings(name, fld, total, cams, warnings)


def _external(root: _Node) -> _Node | None:
    """settings.xml's ``<Var type="external" filename="robocup-ssl.xml">`` (depth first)."""
    todo = list(root.children)
    while todo:
        n = todo.pop(0)
        if n.tag == "Var" and n.kind == "external" and n.attrs.get("filename"):
            return n
        todo = n.children + todo
    return None


FIELD_KEYS = {
    "Field Length": "length",
    "Field Width": "width",
    "Goal Width": "goal_width",
    "Goal Depth": "goal_depth",
    "Boundary Width": "margin_touch",
    "Line Thickness": "line_width",
    "Penalty Area Depth": "defense_depth",
    "Penalty Area Width": "defense_width",
    "Center Circle Radius": "center_circle_radius",
    "Goal Height": "goal_height",
}


def _field(path, root: _Node, warnings: list) -> tuple[Field | None, int | None]:
    g = root.child("Global")
    fc = g.child("Field Configuration") if g is not None else None
    if fc is None:
        return None, None
    got: dict = {}
    for key, attr in FIELD_KEYS.items():
        n = fc.child(key)
        if n is not None:
            got[attr] = _number(path, n)
    total = None
    n = fc.child("Total Number of Cameras")
    if n is not None:
        v = _number(path, n)
        total = int(v) if v >= 1 and v == int(v) else None
        if total is None:
            warnings.append(f"{path}: {n.where()}: {n.text!r} cameras; taken from the threads")
    if not (got.get("length", 0) > 0 and got.get("width", 0) > 0):
        return None, total
    margin = got.get("margin_touch", 300.0)
    try:
        fld = Field(
            name="from ssl-vision settings",
            length=got["length"],
            width=got["width"],
            margin_touch=margin,
            margin_goal=margin,
            goal_width=got.get("goal_width", 1000.0),
            goal_depth=got.get("goal_depth", 180.0),
            goal_height=got.get("goal_height", 160.0),
            defense_depth=got.get("defense_depth", 1000.0),
            defense_width=got.get("defense_width", 2000.0),
            defense_rounded=False,
            center_circle_radius=got.get("center_circle_radius", 500.0),
            line_width=got.get("line_width", 10.0),
            robots_per_team=11 if got["length"] > 10000 else 6,
        )
    except CamplanError as e:
        raise FileFormatError(path, f"line {fc.line}, {fc.path()}: {e}") from None
    return fld, total


def _camera(path, thread: _Node, warnings: list) -> SettingsCamera:
    index = int(thread.name.split(" ", 1)[1])
    calib = thread.child("Camera Calibrator")
    if calib is None:
        return SettingsCamera(thread.name, None, thread.line, never_connected=True,
                              problem="no Camera Calibrator in its thread: never set "
                              "up")  # fmt: skip
    params = calib.child("Camera Parameters")
    if params is None:
        raise FileFormatError(path, f'{calib.where()}: no "Camera Parameters" list')
    values = {}
    for key in _PARAMS:
        n = params.child(key)
        if n is None:
            raise FileFormatError(path, f'{params.where()}: no "{key}" value')
        values[key] = _number(path, n)
    cal_params = calib.child("Calibration Parameters")
    cid = index
    image = None
    if cal_params is not None:
        n = cal_params.child("camera index")
        if n is not None:
            v = _number(path, n)
            if not (v >= 0 and v == int(v)):
                raise FileFormatError(path, f"{n.where()}: camera index {n.text!r} is not a "
                                      "whole number from 0")  # fmt: skip
            cid = int(v)
        wn, hn = cal_params.child("Image width"), cal_params.child("Image height")
        if wn is not None and hn is not None:
            w, h = _number(path, wn), _number(path, hn)
            if w >= 1 and h >= 1:
                image = (int(w), int(h))
    q = (values["q0"], values["q1"], values["q2"], values["q3"])
    t = (values["tx"], values["ty"], values["tz"])
    zero = not any(abs(v) > 0 for v in q)
    default_t = all(abs(a - b) <= 1e-3 * max(1.0, abs(b)) for a, b in zip(t, DEFAULT_T))
    if zero and default_t:
        q = DEFAULT_Q  # ssl-vision's defaults, its rotation unset: placed as its defaults are
    cal = CameraCalibration(cid, values["focal length"],
                            (values["principal point x"], values["principal point y"]),
                            values["distortion"], q, t, None, image)  # fmt: skip
    never = image is None and cal.is_default
    problem = ""
    if zero and not default_t:
        problem = ("its rotation q0..q3 is zero (never calibrated, but its translation "
                   "moved): no position; left out")  # fmt: skip
    return SettingsCamera(thread.name, cal, thread.line, never_connected=never,
                          zero_rotation=zero, problem=problem)  # fmt: skip


def field_differences(a: Field, b: Field) -> list:
    """Where field ``a`` (a settings file's) differs from ``b`` (a preset's), in words."""
    out = []
    for attr in ("length", "width", "goal_width", "goal_depth", "margin_touch",
                 "defense_depth", "defense_width", "center_circle_radius"):  # fmt: skip
        x, y = float(getattr(a, attr)), float(getattr(b, attr))
        if abs(x - y) > 0.5:
            out.append(f"{attr} {x:g} mm in the file, {y:g} mm in {b.name}")
    return out
