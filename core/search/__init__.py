"""Searches that know nothing of cameras: a function of a vector, bounds and a stop.

- :mod:`~camplan.core.search.compass`: the compass (pattern) search, used for the
  solver's polish, the replay's search on the lost share and the mounting-grid search.
"""
