"""Coordinator node (the Fig. 2 state machine), process launcher and the cow command line."""
