# PyInstaller spec: a one-folder app of camplan (window and command line).
# Build with packaging/build.sh, which also smoke-tests the result.
import os

from PyInstaller.utils.hooks import collect_data_files, collect_submodules

here = os.path.dirname(os.path.abspath(SPEC))  # noqa: F821 - PyInstaller provides SPEC
root = os.path.dirname(here)

datas = collect_data_files("camplan.resources", includes=["*.json", "*.proto", "*.png",
                                                          "*.desktop", "templates/*.json"])
hiddenimports = (
    collect_submodules("camplan.core")
    + collect_submodules("camplan.gui")
    + collect_submodules("camplan.resources")
    + collect_submodules("google.protobuf")
    + ["pyqtgraph.graphicsItems.ViewBox.axisCtrlTemplate_pyside6",
       "pyqtgraph.graphicsItems.PlotItem.plotConfigTemplate_pyside6",
       "pyqtgraph.imageview.ImageViewTemplate_pyside6"]
)

a = Analysis(  # noqa: F821
    [os.path.join(here, "camplan_app.py")],
    pathex=[],
    datas=datas,
    hiddenimports=hiddenimports,
    excludes=["tkinter", "PyQt5", "PyQt6", "PySide2", "matplotlib", "IPython", "scipy"],
    # numba caches compiled kernels next to a module's source file, and needs that file to
    # exist: ship camplan.core as .py files (numba's cache itself goes to a user folder).
    module_collection_mode={"camplan.core": "py"},
    noarchive=False,
)
pyz = PYZ(a.pure)  # noqa: F821
exe = EXE(  # noqa: F821
    pyz,
    a.scripts,
    [],
    exclude_binaries=True,
    name="camplan",
    icon=os.path.join(root, "resources", "camplan.png"),
    console=True,
    strip=False,
    upx=False,
)
coll = COLLECT(exe, a.binaries, a.datas, strip=False, upx=False, name="camplan")  # noqa: F821
