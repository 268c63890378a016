"""MCAP recorder, replay, info, topic tools, Foxglove bridge and component re-testing."""
