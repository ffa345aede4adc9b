"""SSL game logs to robot distributions, from the bottom up: :mod:`.reader` (framing and
decoding), :mod:`.referee` and :mod:`.venue` (what a log says of the game and the cameras),
:mod:`.samplecache` (the on-disk cache of read samples), :mod:`.sampling` (the read loop
that turns frames into samples) and :mod:`.occupancy` (samples to a distribution)."""
