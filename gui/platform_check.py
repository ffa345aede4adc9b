"""Before Qt starts: will its platform plugin load? If not, say what to install.

Qt aborts the process (exit 134, a core dump) when its platform plugin cannot be
loaded; its message blames xcb-cursor0 whatever is really missing. camplan checks first:
the plugin the environment asks for must exist, and the libraries it links must be
found (``ldd``); a missing one is named with the Debian/Ubuntu package that provides it,
and the command exits 2. Where ``ldd`` is not there, the plugin is loaded once in a child
process, whose failure is reported the same way.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from camplan.core.errors import CamplanError

#: Libraries Qt's xcb plugin (and its xcb integration library) link, with the Debian and
#: Ubuntu packages that provide them.
DEBIAN_PACKAGES = {
    "libxcb-icccm.so.4": "libxcb-icccm4",
    "libxcb-keysyms.so.1": "libxcb-keysyms1",
    "libxcb-cursor.so.0": "libxcb-cursor0",
    "libxcb-image.so.0": "libxcb-image0",
    "libxcb-render-util.so.0": "libxcb-render-util0",
    "libxcb-randr.so.0": "libxcb-randr0",
    "libxcb-shape.so.0": "libxcb-shape0",
    "libxcb-xinerama.so.0": "libxcb-xinerama0",
    "libxcb-xkb.so.1": "libxcb-xkb1",
    "libxcb-sync.so.1": "libxcb-sync1",
    "libxcb-xfixes.so.0": "libxcb-xfixes0",
    "libxcb-shm.so.0": "libxcb-shm0",
    "libxcb-render.so.0": "libxcb-render0",
    "libxcb-util.so.1": "libxcb-util1",
    "libxcb-xinput.so.0": "libxcb-xinput0",
    "libxcb-glx.so.0": "libxcb-glx0",
    "libxcb.so.1": "libxcb1",
    "libX11-xcb.so.1": "libx11-xcb1",
    "libX11.so.6": "libx11-6",
    "libxkbcommon-x11.so.0": "libxkbcommon-x11-0",
    "libxkbcommon.so.0": "libxkbcommon0",
    "libSM.so.6": "libsm6",
    "libICE.so.6": "libice6",
    "libEGL.so.1": "libegl1",
    "libGL.so.1": "libgl1",
    "libOpenGL.so.0": "libopengl0",
    "libfontconfig.so.1": "libfontconfig1",
    "libfreetype.so.6": "libfreetype6",
    "libdbus-1.so.3": "libdbus-1-3",
    "libglib-2.0.so.0": "libglib2.0-0",
    "libwayland-client.so.0": "libwayland-client0",
    "libwayland-cursor.so.0": "libwayland-cursor0",
}
#: What camplan's window needs on a minimal Debian/Ubuntu system with an X display.
XCB_PACKAGES = ("libxcb-icccm4", "libxcb-keysyms1", "libxcb-cursor0", "libxcb-image0",
                "libxcb-render-util0", "libxcb-randr0", "libxcb-shape0", "libxcb-xinerama0",
                "libxcb-xkb1", "libxkbcommon-x11-0", "libegl1", "libgl1", "libfontconfig1",
                "libdbus-1-3")  # fmt: skip


def plugins_dir() -> Path:
    import PySide6  # no Qt library is loaded by importing the package itself

    return Path(PySide6.__file__).parent / "Qt" / "plugins" / "platforms"


def available_platforms(folder: Path | None = None) -> list[str]:
    folder = plugins_dir() if folder is None else folder
    return sorted(p.name[len("libq") : -len(".so")] for p in folder.glob("libq*.so"))


def wanted_platform() -> str:
    """The platform Qt will try: QT_QPA_PLATFORM's first choice, else what the desktop
    offers (Qt picks xcb on X11 and wayland on a Wayland desktop)."""
    env = os.environ.get("QT_QPA_PLATFORM", "").strip()
    if env:
        return env.split(";")[0].split(":")[0].strip()
    if os.environ.get("WAYLAND_DISPLAY") and not os.environ.get("DISPLAY"):
        return "wayland"
    return "xcb"


def missing_libraries(plugin: Path) -> list[str]:
    """The libraries ``plugin`` links that the dynamic loader does not find (by ldd);
    None when ldd cannot tell."""
    ldd = shutil.which("ldd")
    if ldd is None:
        return None  # type: ignore[return-value]
    try:
        r = subprocess.run([ldd, str(plugin)], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None  # type: ignore[return-value]
    out = []
    for line in r.stdout.splitlines():
        if "not found" in line:
            name = line.split("=>")[0].strip()
            if name and name not in out:
                out.append(name)
    return out


def _probe_child(platform: str) -> str | None:
    """Load the platform plugin in a child process; its error output if it failed."""
    code = "from PySide6.QtGui import QGuiApplication; QGuiApplication(['camplan-probe'])"
    env = dict(os.environ, QT_QPA_PLATFORM=platform)
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=60, env=env)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as e:
        return str(e)
    return None if r.returncode == 0 else (r.stderr.strip() or f"exit status {r.returncode}")


def check_platform() -> None:
    """Raise CamplanError (exit 2) when Qt's platform plugin would not load, naming the
    packages to install. Does nothing off Linux (Qt ships what it needs there)."""
    if not sys.platform.startswith("linux"):
        return
    platform = wanted_platform()
    folder = plugins_dir()
    names = available_platforms(folder)
    if platform not in names:
        raise CamplanError(
            f"QT_QPA_PLATFORM={os.environ.get('QT_QPA_PLATFORM', '')!r}: Qt has no platform "
            f"plugin {platform!r}; available here: {', '.join(names)}"
        )
    if platform in ("offscreen", "minimal", "vnc", "linuxfb"):
        return
    plugin = folder / f"libq{platform}.so"
    missing = missing_libraries(plugin)
    if missing is None:
        problem = _probe_child(platform)
        if problem is None:
            return
        raise CamplanError(
            f"the window cannot start: Qt's {platform} platform plugin does not load "
            f"({problem.splitlines()[-1]}). On Debian/Ubuntu install: sudo apt-get install "
            + " ".join(XCB_PACKAGES if platform == "xcb" else ("libwayland-client0",))
        )
    if missing:
        pkgs = [DEBIAN_PACKAGES.get(m) for m in missing]
        known = sorted({p for p in pkgs if p})
        unknown = [m for m, p in zip(missing, pkgs) if not p]
        hint = f"sudo apt-get install {' '.join(known)}" if known else ""
        if unknown:
            hint += ("; " if hint else "") + "find the package of " + ", ".join(unknown) + (
                " with apt-file search")  # fmt: skip
        raise CamplanError(
            f"the window cannot start: Qt's {platform} platform plugin needs "
            f"{', '.join(missing)}, which this system lacks. On Debian/Ubuntu: {hint} "
            "(or run without a window: camplan gui --screenshot PATH, or the command-line "
            "tools)"
        )


HARMLESS_QT = ("This plugin does not support propagateSizeHints()",
                "This plugin does not support raise()")  # fmt: skip


def quiet_qt() -> None:
    """Qt's own warnings as camplan's one-line warnings, the harmless ones dropped (they
    would otherwise add lines before a command's one-line error)."""
    from PySide6.QtCore import QtMsgType, qInstallMessageHandler

    def handler(kind, context, message):
        if any(m in message for m in HARMLESS_QT):
            return
        if kind in (QtMsgType.QtDebugMsg, QtMsgType.QtInfoMsg):
            return
        sys.stderr.write(f"camplan: warning: Qt: {message.splitlines()[0] if message else ''}\n")

    qInstallMessageHandler(handler)
