"""From a channel's samples to edges: state levels, the hysteresis comparator, edge
detection, channel choice and the edge stream's diagnostics."""
