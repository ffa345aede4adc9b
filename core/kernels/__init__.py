"""The numba kernels, the lowest layer of the core: plain arrays in, plain arrays out; one
module per idea.

- :mod:`~camplan.core.kernels.risk`: E''' on the raster, its gradient and the risk map
  (cameras that see everything, as in the paper);
- :mod:`~camplan.core.kernels.views`: cameras with limited views: the point test through
  the lens, E''' with views and the coverage requirement, the maps of views, coverage
  and pixels;
- :mod:`~camplan.core.kernels.replay`: the exact replay's occlusion test;
- :mod:`~camplan.core.kernels.smooth`: the smoothed lost share and its gradient;
- :mod:`~camplan.core.kernels.labels`: the coverage holes' components;
- :mod:`~camplan.core.kernels.restart`: the lensless solve's restart, compiled whole;
- :mod:`~camplan.core.kernels.framing`: the framing of a log's messages and their wire
  format (a frame's camera and robots, a tracker packet's robots, the referee's repeats);
- :mod:`~camplan.core.kernels.tables`: the cameras' side of sampling a log, in the
  tables the sampler keeps (the frames pending, the latest reports, the samples);
- :mod:`~camplan.core.kernels.flags`: the compiler flags, and numba's cache folder keyed
  on the fingerprint of every kernel's source (so that kernels may call each other
  across modules);
- :mod:`~camplan.core.kernels.convention`: how the layers above pack their inputs.

Nothing is imported here, so reading a log loads only the framing kernel.
"""
