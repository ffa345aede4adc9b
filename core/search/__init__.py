"""Searches that know nothing of cameras: a function of a vector, bounds and a stop.

- :mod:`~camplan.core.search.descent`: projected Fletcher-Reeves with a strong-Wolfe
  line search, used by the solver and by the replay's descent on the smoothed lost share.
- :mod:`~camplan.core.search.compass`: the compass (pattern) search, used for the
  solver's polish, the replay's search on the lost share and the mounting-grid search.
"""
