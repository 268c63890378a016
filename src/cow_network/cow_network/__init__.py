"""Cerebral arterial network model (pure numpy/scipy) and the network node."""
