# Every contact on the tool at one instant of an episode.
float64 time                   # seconds since the episode started
PointLoad[] loads              # every contact on the tool at this instant (may be empty)
