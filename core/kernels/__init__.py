"""The numba kernels, the lowest layer of the core: plain arrays in, plain arrays out.

- :mod:`~camplan.core.kernels.occlusion`: the raster kernels of E''' and its gradient,
  the limited views (coverage, pixels, holes), the exact replay and its smoothed objective.
  They are one module on purpose: numba's on-disk cache does not see a change in a jitted
  function another module defines, so kernels that call each other live together.
- :mod:`~camplan.core.kernels.framing`: the framing of a log's messages, and the cameras'
  side of sampling them (their robots, the pending frames, the samples).
- :mod:`~camplan.core.kernels.convention`: how the layers above pack their inputs.

Nothing is imported here, so reading a log loads only the framing kernel.
"""
