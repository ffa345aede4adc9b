"""The problem's model: the field, the occlusion model's parameters and raster, the robot
distribution, cameras and lenses, the mounting constraints and the scenario that joins them.

Values only; nothing here runs a kernel except through :mod:`camplan.core.kernels`.
"""
