"""The reference a capture's errors are taken against: steady, the track of its own
edges, plateaus, moves and stops, a simulated capture's truth."""
