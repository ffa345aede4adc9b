"""The venue as a log describes it: the field geometry and the cameras' calibration
(``derived_camera_world_tx/ty/tz``, focal length, image size), compared with a preset."""

from __future__ import annotations

from dataclasses import dataclass, field

from camplan.core.field import Field
from camplan.core.logs import (
    REFEREE,
    TRACKER,
    LogReader,
    decoded_messages,
)


def field_from_geometry(geo, name: str = "from log") -> Field | None:
    """A Field from an SSL_GeometryFieldSize, or None when it lacks the length or width."""
    if geo is None or not geo.field_length or not geo.field_width:
        return None

    def get(attr, default):
        v = getattr(geo, attr)
        return float(v) if geo.HasField(attr) and v > 0 else default

    boundary = get("boundary_width", 300.0)
    return Field(
        name=name,
        length=float(geo.field_length),
        width=float(geo.field_width),
        margin_touch=boundary,
        margin_goal=get("boundary_width_goal_line", boundary),
        goal_width=get("goal_width", 1000.0),
        goal_depth=get("goal_depth", 180.0),
        goal_height=get("goal_height", 160.0),
        defense_depth=get("penalty_area_depth", 1000.0),
        defense_width=get("penalty_area_width", 2000.0),
        defense_rounded=False,
        center_circle_radius=get("center_circle_radius", 500.0),
        line_width=get("line_thickness", 10.0),
        robots_per_team=11 if geo.field_length > 10000 else 6,
    )


_GEOMETRY_TO_FIELD = {
    "field_length": "length",
    "field_width": "width",
    "boundary_width": "margin_touch",
    "boundary_width_goal_line": "margin_goal",
    "goal_width": "goal_width",
    "goal_depth": "goal_depth",
    "penalty_area_depth": "defense_depth",
    "penalty_area_width": "defense_width",
    "center_circle_radius": "center_circle_radius",
}


def compare_fields(geo, chosen: Field) -> list:
    """Where the field size a log reports (SSL_GeometryFieldSize, or the dict of its
    fields that a log's summary keeps as ``field_geometry``) differs from ``chosen``.

    Only what the log actually states is compared.
    """
    if geo is None:
        return []
    if isinstance(geo, dict):
        stated = {k: v for k, v in geo.items() if isinstance(v, (int, float)) and v > 0}
    else:
        stated = {a: getattr(geo, a) for a in _GEOMETRY_TO_FIELD
                  if geo.HasField(a) and getattr(geo, a) > 0}  # fmt: skip
    out = []
    for attr, name in _GEOMETRY_TO_FIELD.items():
        if attr not in stated:
            continue
        a, b = float(stated[attr]), float(getattr(chosen, name))
        if abs(a - b) > 0.5:
            out.append(f"{attr} {a:g} mm in the log, {name} {b:g} mm in {chosen.name}")
    return out


def geometry_of(geo, calib: dict, intr: dict):
    """Take the camera positions (and intrinsics) of a geometry packet; its field size."""
    for c in geo.calib:
        if c.HasField("derived_camera_world_tx"):
            calib[c.camera_id] = (
                c.derived_camera_world_tx,
                c.derived_camera_world_ty,
                c.derived_camera_world_tz,
            )
            intr[c.camera_id] = (c.focal_length, c.pixel_image_width, c.pixel_image_height)
    return geo.field if geo.HasField("field") else None


@dataclass
class GeometryScan:
    field_size: object | None
    calibrations: dict  # camera id -> (x, y, z) mm
    warnings: list
    intrinsics: dict = field(default_factory=dict)  # camera id -> (focal px, width, height)


def scan_geometry(path, max_messages: int = 200_000) -> GeometryScan:
    """Field size and camera calibrations from the first geometry packets of a log.

    Reads until it has a field size and has seen calibrations for a while (geometry is
    sent periodically), or ``max_messages`` messages.
    """
    field_size = None
    calib: dict = {}
    intr: dict = {}
    with LogReader(path) as reader:
        since = None
        for n, (_, mtype, _, pkt) in enumerate(decoded_messages(reader)):
            if n >= max_messages:
                break
            if mtype in (REFEREE, TRACKER) or not pkt.HasField("geometry"):
                if since is not None and n - since > 2000:
                    break
                continue
            field_size = geometry_of(pkt.geometry, calib, intr) or field_size
            since = n if since is None else since
        warnings = list(reader.warnings)
    return GeometryScan(field_size, calib, warnings, intr)
